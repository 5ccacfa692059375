// Preconditioned conjugate gradient with a true-residual check at convergence (see the header).
#include "warmstart/conjugate_gradient.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "internal/solve_checks.h"

namespace warmstart {
namespace {

// A restart from the true residual that does not bring it below this fraction of the previous
// restart's value means the iteration has stagnated at the attainable accuracy.
constexpr double kStagnationFactor = 0.5;

}  // namespace

bool ConjugateGradientOptions::IsValid(std::string* error) const {
  if (block_size < 1) {
    if (error != nullptr) *error = "block_size = " + std::to_string(block_size) + " must be >= 1";
    return false;
  }
  return true;
}

ConjugateGradientSolver::ConjugateGradientSolver(const ConjugateGradientOptions& options)
    : options_(options),
      preconditioner_(CreatePreconditioner(options.preconditioner, options.block_size)) {}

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
                                      SolveSummary* summary_out) {
  SolveSummary& summary = *summary_out;
  auto finish = [&](TerminationType type, std::string message, int iterations) {
    summary.SetTermination(type, std::move(message), iterations);
  };
  std::string error;
  if (!options_.IsValid(&error)) {
    return finish(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  if (!preconditioner_->Compute(op, &error)) {
    return finish(TerminationType::kInvalidInput, error, -1);
  }

  const int n = op.rows();
  r_.resize(n);
  z_.resize(n);
  p_.resize(n);
  q_.resize(n);
  const double tolerance = summary.tolerance;

  x_start_ = *x;
  op.Apply(*x, q_);
  r_ = rhs - q_;
  double residual_norm = r_.norm();
  summary.initial_residual_norm = residual_norm;
  if (options_.record_residual_history) summary.residual_history.assign(1, residual_norm);

  auto numerical_failure = [&](const std::string& what, int iterations) {
    if (!x->allFinite()) *x = x_start_;
    summary.final_residual_norm = internal::ResidualNorm(op, rhs, *x, &q_);
    return finish(TerminationType::kNumericalFailure, what, iterations);
  };

  int iteration = 0;
  bool restart = true;
  double rz = 0.0;
  double last_restart_norm = std::numeric_limits<double>::infinity();
  while (true) {
    if (residual_norm <= tolerance) {
      // Confirm with the true residual; the recurrence drifts on ill-conditioned systems.
      const double true_norm = internal::ResidualNorm(op, rhs, *x, &q_);
      summary.final_residual_norm = true_norm;
      if (true_norm <= tolerance) {
        return finish(TerminationType::kConverged, "residual below tolerance", iteration);
      }
      // Restarting from the true residual helps once; if restarts stop reducing it, the tolerance
      // is below the accuracy attainable in floating point and more iterations are wasted.
      if (true_norm > kStagnationFactor * last_restart_norm) {
        std::ostringstream out;
        out << "stagnated at |r| = " << true_norm << " above tolerance " << tolerance
            << " (the attainable accuracy); restarts no longer reduce the true residual";
        return finish(TerminationType::kMaxIterations, out.str(), iteration);
      }
      last_restart_norm = true_norm;
      r_ = q_;  // q_ holds b - A x from ResidualNorm.
      residual_norm = true_norm;
      restart = true;
    }
    if (iteration >= criteria.max_num_iterations) break;
    if (!std::isfinite(residual_norm)) return numerical_failure("residual is not finite", iteration);

    preconditioner_->Apply(r_, &z_);
    const double rz_new = r_.dot(z_);
    if (!std::isfinite(rz_new) || rz_new <= 0.0) {
      return numerical_failure("preconditioned residual r'M^-1 r = " + std::to_string(rz_new) +
                                   " is not positive (preconditioner not SPD?)",
                               iteration);
    }
    if (restart) {
      p_ = z_;
      restart = false;
    } else {
      p_ = z_ + (rz_new / rz) * p_;
    }
    rz = rz_new;
    op.Apply(p_, q_);
    const double curvature = p_.dot(q_);
    if (!std::isfinite(curvature) || curvature <= 0.0) {
      std::ostringstream out;
      out << "p'Ap = " << curvature << " at iteration " << iteration
          << ": the operator is not positive definite or not finite";
      return numerical_failure(out.str(), iteration);
    }
    const double alpha = rz / curvature;
    x->noalias() += alpha * p_;
    r_.noalias() -= alpha * q_;
    residual_norm = r_.norm();
    ++iteration;
    if (options_.record_residual_history) summary.residual_history.push_back(residual_norm);
  }

  summary.final_residual_norm = internal::ResidualNorm(op, rhs, *x, &q_);
  if (!std::isfinite(summary.final_residual_norm)) {
    return numerical_failure("final residual is not finite", iteration);
  }
  if (summary.final_residual_norm <= tolerance) {
    // The recurrence was pessimistic: the true residual of the last iterate already passes.
    return finish(TerminationType::kConverged, "residual below tolerance", iteration);
  }
  std::ostringstream out;
  out << "iteration budget of " << criteria.max_num_iterations << " exhausted, |r| = "
      << summary.final_residual_norm << " > tolerance " << tolerance;
  return finish(TerminationType::kMaxIterations, out.str(), iteration);
}

SolveSummary SolveConjugateGradient(const ConjugateGradientOptions& options,
                                    const StoppingCriteria& criteria, const LinearOperator& op,
                                    const Vector& rhs, Vector* x) {
  ConjugateGradientSolver solver(options);
  return solver.Solve(op, rhs, criteria, x);
}

}  // namespace warmstart
