// The end of every exact rod solve (chain and tree LDL^T): solve with the factors, recompute the
// residual, take up to max_num_refinements steps of iterative refinement while it is above the
// solve's tolerance, and report the outcome (0 iterations; a finite solution above the tolerance
// is kept and reported as kNumericalFailure, a non-finite one is zeroed).
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/solve_summary.h"
#include "warmstart/types.h"

namespace rod::internal {

/// `solve(rhs, x)` applies the factorisation's inverse (rhs and x may not alias).
template <typename Solve>
void SolveRefineAndReport(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                          int max_num_refinements, const std::string& success_message,
                          const Solve& solve, warmstart::Vector* x, warmstart::Vector* residual,
                          warmstart::Vector* correction, warmstart::SolveSummary* summary) {
  using warmstart::TerminationType;
  residual->resize(rhs.size());
  solve(rhs, x);
  op.Apply(*x, *residual);
  *residual = rhs - *residual;
  double residual_norm = residual->norm();
  int num_refinements = 0;
  while (residual_norm > summary->tolerance && num_refinements < max_num_refinements &&
         std::isfinite(residual_norm)) {
    solve(*residual, correction);
    *x += *correction;
    op.Apply(*x, *residual);
    *residual = rhs - *residual;
    residual_norm = residual->norm();
    ++num_refinements;
  }
  summary->final_residual_norm = residual_norm;
  std::ostringstream message;
  TerminationType outcome;
  if (!x->allFinite() || !std::isfinite(residual_norm)) {
    x->setZero();
    outcome = TerminationType::kNumericalFailure;
    message << "the solution is not finite; x set to zero";
  } else if (residual_norm <= summary->tolerance) {
    outcome = TerminationType::kConverged;
    message << success_message;
  } else {
    outcome = TerminationType::kNumericalFailure;
    message << "residual " << residual_norm << " above the tolerance " << summary->tolerance
            << " (ill-conditioned); the finite solution is kept";
  }
  if (num_refinements > 0) message << ", " << num_refinements << " refinement step(s)";
  summary->SetTermination(outcome, message.str(), 0);
}

}  // namespace rod::internal
