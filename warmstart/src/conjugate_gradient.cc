// Preconditioned conjugate gradient with a true-residual check at convergence (see the header).
#include "warmstart/conjugate_gradient.h"

#include "internal/conjugate_gradient_kernel.h"

namespace warmstart {

bool ConjugateGradientOptions::IsValid(std::string* error) const {
  if (block_size < 1) {
    if (error != nullptr) *error = "block_size = " + std::to_string(block_size) + " must be >= 1";
    return false;
  }
  return true;
}

ConjugateGradientSolver::ConjugateGradientSolver(const ConjugateGradientOptions& options)
    : options_(options),
      preconditioner_(CreatePreconditioner(options.preconditioner, options.block_size)),
      work_(std::make_unique<internal::ConjugateGradientWorkspace>()) {}

ConjugateGradientSolver::~ConjugateGradientSolver() = default;

std::string ConjugateGradientSolver::Name() const {
  std::string name = "conjugate_gradient(";
  name += PreconditionerTypeToString(options_.preconditioner);
  if (options_.preconditioner == PreconditionerType::kBlockJacobi) {
    name += "," + std::to_string(options_.block_size);
  }
  return name + ")";
}

SolverRequirements ConjugateGradientSolver::requirements() const {
  SolverRequirements requirements;
  requirements.needs_matrix_entries =
      options_.preconditioner == PreconditionerType::kIncompleteCholesky;
  return requirements;
}

void ConjugateGradientSolver::DoSolve(const LinearOperator& op, const Vector& rhs,
                                      const StoppingCriteria& criteria, const Bounds*, Vector* x,
                                      SolveSummary* summary) {
  std::string error;
  if (!options_.IsValid(&error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  if (!preconditioner_->Compute(op, &error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, error, -1);
  }
  internal::RunConjugateGradient(op, rhs, criteria, *preconditioner_,
                                 options_.record_residual_history, /*space=*/nullptr, work_.get(), x,
                                 summary);
}

SolveSummary SolveConjugateGradient(const ConjugateGradientOptions& options,
                                    const StoppingCriteria& criteria, const LinearOperator& op,
                                    const Vector& rhs, Vector* x) {
  ConjugateGradientSolver solver(options);
  return solver.Solve(op, rhs, criteria, x);
}

}  // namespace warmstart
