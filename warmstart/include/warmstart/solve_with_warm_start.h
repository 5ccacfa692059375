// Glue between a warm start and a solver: predict (timed), safeguard, solve, observe.
#pragma once

#include "warmstart/linear_solver.h"
#include "warmstart/warm_start.h"

namespace warmstart {

/// Forms x0 with `warm_start` (skipped for solvers that ignore guesses), solves with `solver`
/// starting from it, and lets the warm start observe the solution when it is usable. The summary's
/// guess fields say which guess was used, whether the safeguard intervened and how long the guess
/// took; time_in_seconds stays the solver's time, so total cost = guess + solve time.
SolveSummary SolveWithWarmStart(LinearSolver& solver, WarmStart& warm_start,
                                const LinearOperator& op, const Vector& rhs,
                                const StoppingCriteria& criteria, Vector* x,
                                const Bounds* bounds = nullptr);

}  // namespace warmstart
