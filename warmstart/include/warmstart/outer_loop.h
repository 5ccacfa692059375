// The generic outer loop of a Newton-like nonlinear solve: linearise, predict a guess, solve the
// linear system to the inner stopping policy's target, apply the correction, until the
// nonlinear residual is below a tolerance or the outer iterations run out. Any adapter whose step
// is such a loop (an XPBD constraint projection, an implicit Euler step with Newton iterations)
// implements LinearizedProblem and gets the solvers, warm starts and stopping policies of the
// library, measured the same way.
//
// Design note. One outer iteration j runs:
//   problem.Linearize(j)             the system A_j and b_j at the current iterate (timed as
//                                    "linearize");
//   problem.Violation() < tol?       stop before solving (only with a tolerance > 0);
//   stopping.Next(j, ||b_j||)        the criteria of this solve;
//   warm_start.BeginOuterIteration(j), predict (timed as "guess"), solve, observe
//                                    (SolveWithWarmStart);
//   problem.ApplyCorrection(x_j)     unless the solve gave no usable x (counted as failed);
//   problem.AfterCorrection(j)       e.g. a separate contact pass (timed by the adapter).
// A solve that does not converge still applies its (finite) result and is counted; nothing is
// hidden: the summary lists every solve's iterations and right-hand side norm.
#pragma once

#include <string>
#include <vector>

#include "warmstart/inner_stopping.h"
#include "warmstart/linear_solver.h"
#include "warmstart/option_schema.h"
#include "warmstart/warm_start.h"

namespace warmstart {

/// The adapter's side of the outer loop.
class LinearizedProblem {
 public:
  virtual ~LinearizedProblem() = default;
  /// Linearises at the current iterate: afterwards system() and rhs() are the linear system of
  /// outer iteration `outer_iteration` (0 is the first of the nonlinear solve).
  virtual void Linearize(int outer_iteration) = 0;
  virtual const LinearOperator& system() const = 0;
  virtual const Vector& rhs() const = 0;
  /// The nonlinear residual at the point of the last Linearize, in the units of the outer
  /// tolerance (e.g. max |C + alpha_tilde lambda|).
  virtual double Violation() const = 0;
  /// Applies the solution of the last system to the iterate.
  virtual void ApplyCorrection(const Vector& correction) = 0;
  /// Bounds on the correction (e.g. contact multipliers that must stay >= 0), or nullptr.
  virtual const Bounds* CorrectionBounds() const { return nullptr; }
  /// Runs after the correction of outer iteration `outer_iteration` (default: nothing).
  virtual void AfterCorrection(int /*outer_iteration*/) {}
};

struct OuterLoopOptions {
  int max_num_outer_iterations = 4;  ///< in [1, 1000].
  /// > 0: stop once Violation() is below it (tested after each Linearize); 0: run every outer
  /// iteration.
  double violation_tolerance = 0.0;
  /// OuterLoopSchema().Validate with no key prefix.
  bool IsValid(std::string* error) const;
};

/// The declared fields: "outer_iterations", "constraint_tolerance" (the names scenes use; the
/// tolerance is on the nonlinear residual, the constraint violation of a projection).
const OptionSchema<OuterLoopOptions>& OuterLoopSchema();

struct OuterLoopSummary {
  int num_outer_iterations = 0;  ///< Linear solves run.
  int num_inner_iterations = 0;  ///< Summed over the solves.
  std::vector<int> inner_iterations_per_outer;
  std::vector<double> rhs_norms;  ///< ||b_j|| of each solve.
  int num_failed_solves = 0;      ///< No usable x (nothing applied).
  int num_unconverged_solves = 0;
  /// True if the loop stopped because Violation() fell below the tolerance.
  bool reached_violation_tolerance = false;
  double linearize_seconds = 0;
  double guess_seconds = 0;
  /// Solver time (guess excluded) plus ApplyCorrection.
  double solve_seconds = 0;
  SolveSummary last_solve;
};

/// Runs the loop; keeps the correction vector between calls (no allocation once sizes repeat).
class OuterLoop {
 public:
  /// Calls stopping.Begin() first. Options must be valid (checked by the caller's IsValid).
  OuterLoopSummary Run(LinearizedProblem& problem, LinearSolver& solver, WarmStart& warm_start,
                       InnerStopping& stopping, const OuterLoopOptions& options);
  /// The correction of the last solve.
  const Vector& last_correction() const { return correction_; }

 private:
  Vector correction_;
};

}  // namespace warmstart
