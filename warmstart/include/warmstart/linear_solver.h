// The interface every linear solver of the library implements, so that simulators can take any of
// them (conjugate gradient, Gauss-Seidel, CHOLMOD, an adapter's own direct solver) at run time.
//
// Design note. A solver is an options struct plus a Solve(op, rhs, x) call in which `x` is the
// initial guess on entry and the solution on exit, as in Ceres and Eigen. Every solver applies the
// same stopping rule, ||b - A x|| <= max(rtol ||b||, atol), relative to ||b|| and not to the
// initial residual, so a good guess is never penalised with a tighter target. Every exit fills a
// SolveSummary with a message; Solve never throws. Inputs are checked before any work: a size
// mismatch, a non-finite rhs or guess, or a non-finite matrix gives kInvalidInput and leaves x
// untouched.
#pragma once

#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/solve_summary.h"
#include "warmstart/types.h"

namespace warmstart {

/// The per-call stopping rule. Simulators change it between solves (for example an absolute
/// target taken from the first system of a time step); see LinearSolver::SetStoppingCriteria.
struct StoppingCriteria {
  int max_num_iterations = 1000;    ///< >= 0; 0 only evaluates the guess.
  double relative_tolerance = 1e-6; ///< rtol, in [0, 1).
  double absolute_tolerance = 0.0;  ///< atol, >= 0, in the units of b.
  bool IsValid(std::string* error) const;
  /// max(rtol * rhs_norm, atol).
  double Threshold(double rhs_norm) const;
};

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;

  /// Solves A x = b. `x` holds the initial guess (any finite vector of size rows(); iterative
  /// solvers start from it, direct solvers ignore it) and receives the solution.
  virtual SolveSummary Solve(const LinearOperator& op, const Vector& rhs, Vector* x) = 0;

  /// Short name with the essential options, e.g. "conjugate_gradient(jacobi)".
  virtual std::string Name() const = 0;
  /// Whether Solve starts from the value of x (false for direct solvers).
  virtual bool UsesInitialGuess() const = 0;

  virtual StoppingCriteria stopping_criteria() const = 0;
  /// Replaces the stopping rule for the following solves. Invalid criteria are ignored and make
  /// the next Solve report kInvalidInput.
  virtual void SetStoppingCriteria(const StoppingCriteria& criteria) = 0;
};

}  // namespace warmstart
