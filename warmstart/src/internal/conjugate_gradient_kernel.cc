// The PCG iteration with a true-residual check at convergence and optional deflation hooks (see
// the header and conjugate_gradient.h's design note).
#include "internal/conjugate_gradient_kernel.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "internal/recycled_space.h"
#include "internal/solve_checks.h"

namespace warmstart::internal {
namespace {

// A restart from the true residual that does not bring it below this fraction of the previous
// restart's value means the iteration has stagnated at the attainable accuracy.
constexpr double kStagnationFactor = 0.5;

}  // namespace

double RunConjugateGradient(const LinearOperator& op, const Vector& rhs,
                            const StoppingCriteria& criteria, const Preconditioner& preconditioner,
                            bool record_residual_history, RecycledSpace* space,
                            ConjugateGradientWorkspace* work, Vector* x, SolveSummary* summary_out) {
  SolveSummary& summary = *summary_out;
  auto finish = [&](TerminationType type, std::string message, int iterations) {
    summary.SetTermination(type, std::move(message), iterations);
  };
  Vector& r_ = work->r;
  Vector& z_ = work->z;
  Vector& p_ = work->p;
  Vector& q_ = work->q;
  const int n = op.rows();
  r_.resize(n);
  z_.resize(n);
  p_.resize(n);
  q_.resize(n);
  const double tolerance = summary.tolerance;

  work->x_start = *x;
  op.Apply(*x, q_);
  r_ = rhs - q_;
  double residual_norm = r_.norm();
  summary.initial_residual_norm = residual_norm;
  // The Galerkin start x0 = x_-1 + W (W'AW)^-1 W' r_-1 is part of the iteration, not of the guess:
  // a guess that already passes, or a budget of 0 ("only evaluate the guess"), is left as it is.
  if (space != nullptr && residual_norm > tolerance && criteria.max_num_iterations > 0) {
    space->CorrectIterate(x, &r_);
    residual_norm = r_.norm();
  }
  const double start_norm = residual_norm;
  if (record_residual_history) summary.residual_history.assign(1, residual_norm);

  auto numerical_failure = [&](const std::string& what, int iterations) {
    if (!x->allFinite()) *x = work->x_start;
    summary.final_residual_norm = ResidualNorm(op, rhs, *x, &q_);
    finish(TerminationType::kNumericalFailure, what, iterations);
    return start_norm;
  };

  int iteration = 0;
  bool restart = true;
  double rz = 0.0;
  double last_restart_norm = std::numeric_limits<double>::infinity();
  while (true) {
    if (residual_norm <= tolerance) {
      // Confirm with the true residual; the recurrence drifts on ill-conditioned systems.
      const double true_norm = ResidualNorm(op, rhs, *x, &q_);
      summary.final_residual_norm = true_norm;
      if (true_norm <= tolerance) {
        finish(TerminationType::kConverged, "residual below tolerance", iteration);
        return start_norm;
      }
      // Restarting from the true residual helps once; if restarts stop reducing it, the tolerance
      // is below the accuracy attainable in floating point and more iterations are wasted.
      if (true_norm > kStagnationFactor * last_restart_norm) {
        std::ostringstream out;
        out << "stagnated at |r| = " << true_norm << " above tolerance " << tolerance
            << " (the attainable accuracy); restarts no longer reduce the true residual";
        finish(TerminationType::kMaxIterations, out.str(), iteration);
        return start_norm;
      }
      last_restart_norm = true_norm;
      r_ = q_;  // q_ holds b - A x from ResidualNorm.
      residual_norm = true_norm;
      if (space != nullptr) {
        // The recurrence residual stayed orthogonal to W; the true one need not be.
        space->CorrectIterate(x, &r_);
        residual_norm = r_.norm();
      }
      restart = true;
    }
    if (iteration >= criteria.max_num_iterations) break;
    if (!std::isfinite(residual_norm)) return numerical_failure("residual is not finite", iteration);

    preconditioner.Apply(r_, &z_);
    const double rz_new = r_.dot(z_);
    if (!std::isfinite(rz_new) || rz_new <= 0.0) {
      return numerical_failure("preconditioned residual r'M^-1 r = " + std::to_string(rz_new) +
                                   " is not positive (preconditioner not SPD?)",
                               iteration);
    }
    const double beta = restart ? 0.0 : rz_new / rz;
    if (restart) {
      p_ = z_;
      restart = false;
    } else {
      p_ = z_ + beta * p_;
    }
    // p -= W (W'AW)^-1 (AW)' z: the direction A-orthogonal to W (Saad et al. 2000, Algorithm 3.6).
    if (space != nullptr) space->DeflateDirection(z_, &p_);
    rz = rz_new;
    op.Apply(p_, q_);
    const double curvature = p_.dot(q_);
    if (!std::isfinite(curvature) || curvature <= 0.0) {
      std::ostringstream out;
      out << "p'Ap = " << curvature << " at iteration " << iteration
          << ": the operator is not positive definite or not finite";
      return numerical_failure(out.str(), iteration);
    }
    if (space != nullptr) space->RecordDirection(p_, beta, rz_new, curvature);
    const double alpha = rz / curvature;
    x->noalias() += alpha * p_;
    r_.noalias() -= alpha * q_;
    residual_norm = r_.norm();
    ++iteration;
    if (record_residual_history) summary.residual_history.push_back(residual_norm);
  }

  summary.final_residual_norm = ResidualNorm(op, rhs, *x, &q_);
  if (!std::isfinite(summary.final_residual_norm)) {
    return numerical_failure("final residual is not finite", iteration);
  }
  if (summary.final_residual_norm <= tolerance) {
    // The recurrence was pessimistic: the true residual of the last iterate already passes.
    finish(TerminationType::kConverged, "residual below tolerance", iteration);
    return start_norm;
  }
  std::ostringstream out;
  out << "iteration budget of " << criteria.max_num_iterations << " exhausted, |r| = "
      << summary.final_residual_norm << " > tolerance " << tolerance;
  finish(TerminationType::kMaxIterations, out.str(), iteration);
  return start_norm;
}

}  // namespace warmstart::internal
