// Preconditioned conjugate gradient for symmetric positive definite systems.
//
// Design note. The kernel follows the textbook PCG recurrence with two safeguards a production
// solver needs: (1) when the recurrence residual passes the test, the true residual b - A x is
// recomputed and the iteration continues from it if drift made the recurrence lie, so the summary's
// final residual is always a real one; a restart that no longer reduces the true residual ends the
// solve as kMaxIterations with a "stagnated" message (tolerance below attainable accuracy);
// (2) p'Ap <= 0 or a non-finite scalar stops the solve with kNumericalFailure; x is then the last
// iterate if it is finite, the initial guess otherwise. All work vectors live in the solver
// object and are sized on the first solve of a given size: the iteration loop never allocates,
// also for matrix-free operators.
#pragma once

#include <memory>
#include <string>

#include "warmstart/linear_solver.h"
#include "warmstart/preconditioner.h"

namespace warmstart::internal {
struct ConjugateGradientWorkspace;
}  // namespace warmstart::internal

namespace warmstart {

/// The solver's configuration; the stopping rule is the StoppingCriteria of each Solve.
struct ConjugateGradientOptions {
  PreconditionerType preconditioner = PreconditionerType::kJacobi;
  int block_size = 6;                ///< For kBlockJacobi; >= 1 (6 for rods' joints).
  bool record_residual_history = false;  ///< Off by default; no cost when off.
  bool IsValid(std::string* error) const;
};

class ConjugateGradientSolver final : public LinearSolver {
 public:
  explicit ConjugateGradientSolver(const ConjugateGradientOptions& options = {});
  ~ConjugateGradientSolver() override;

  std::string Name() const override;
  /// SPD; the entries only with incomplete Cholesky; no bounds.
  SolverRequirements requirements() const override;

  const ConjugateGradientOptions& options() const { return options_; }

 protected:
  void DoSolve(const LinearOperator& op, const Vector& rhs, const StoppingCriteria& criteria,
               const Bounds* bounds, Vector* x, SolveSummary* summary) override;

 private:
  ConjugateGradientOptions options_;
  std::unique_ptr<Preconditioner> preconditioner_;
  std::unique_ptr<internal::ConjugateGradientWorkspace> work_;
};

/// Function form of the solver above (allocates its workspace on each call).
SolveSummary SolveConjugateGradient(const ConjugateGradientOptions& options,
                                    const StoppingCriteria& criteria, const LinearOperator& op,
                                    const Vector& rhs, Vector* x);

}  // namespace warmstart
