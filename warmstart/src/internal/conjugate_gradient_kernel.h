// The preconditioned conjugate gradient iteration shared by ConjugateGradientSolver and
// DeflatedConjugateGradientSolver: one kernel, so that the deflated solver is the plain one plus
// the four hooks of a recycled space (Galerkin start, deflated directions, recording, restart),
// and the plain solver pays nothing for them (a null space is never touched).
#pragma once

#include "warmstart/linear_operator.h"
#include "warmstart/linear_solver.h"
#include "warmstart/preconditioner.h"
#include "warmstart/solve_summary.h"

namespace warmstart::internal {

class RecycledSpace;

/// The work vectors of the iteration, kept by the solver object between solves.
struct ConjugateGradientWorkspace {
  Vector r, z, p, q, x_start;
};

/// Runs PCG from the guess in *x (finite, rows() entries) with a computed `preconditioner`, until
/// ||b - A x|| <= summary->tolerance or the budget ends; fills termination, iterations, the initial
/// (of the guess as given) and final (recomputed) residual norms, and the history if asked.
/// With a non-null `space` (prepared for `op`): before the first iteration x is corrected by
/// x += W (W'AW)^-1 W' r (unless the guess already passes or the budget is 0), every search
/// direction is made A-orthogonal to W, each (p, A p) pair is offered to the space, and a restart
/// from the true residual repeats the correction. Returns the residual norm the Krylov iteration
/// started from (after the correction).
double RunConjugateGradient(const LinearOperator& op, const Vector& rhs,
                            const StoppingCriteria& criteria, const Preconditioner& preconditioner,
                            bool record_residual_history, RecycledSpace* space,
                            ConjugateGradientWorkspace* work, Vector* x, SolveSummary* summary);

}  // namespace warmstart::internal
