// Predict, safeguard, solve, observe: the pipeline every simulator step runs per system.
#include "warmstart/solve_with_warm_start.h"

#include "internal/solve_checks.h"

namespace warmstart {

SolveSummary SolveWithWarmStart(LinearSolver& solver, WarmStart& warm_start,
                                const LinearOperator& op, const Vector& rhs,
                                const StoppingCriteria& criteria, Vector* x,
                                const Bounds* bounds) {
  GuessReport report;
  double guess_seconds = 0.0;
  // Invalid input must leave x as it was; the guess is written into x before the solver checks
  // its inputs, so x is kept and restored in that case. The copy goes to a per-thread workspace
  // so that a sequence of solves of one size does not allocate.
  thread_local Vector original;
  original = *x;
  if (solver.requirements().uses_initial_guess) {
    internal::Stopwatch stopwatch;
    report = warm_start.PredictGuess(op, rhs, x);
    guess_seconds = stopwatch.ElapsedSeconds();
  }
  SolveSummary summary = solver.Solve(op, rhs, criteria, x, bounds);
  if (summary.termination_type == TerminationType::kInvalidInput) *x = original;
  summary.warm_start = warm_start.Name();
  summary.guess_status = report.status;
  summary.guess_scale = report.scale;
  summary.guess_time_in_seconds = guess_seconds;
  if (summary.IsSolutionUsable()) warm_start.ObserveSolution(op, rhs, *x);
  return summary;
}

}  // namespace warmstart
