// The checked entry point of every solver (see the design note of linear_solver.h) and the
// stopping rule shared by all of them.
#include "warmstart/linear_solver.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/solve_checks.h"

namespace warmstart {
namespace {

// Why the bounds are unusable, or empty if they are fine.
std::string CheckBounds(const Bounds& bounds, int n) {
  for (const auto& [name, side] : {std::pair<const char*, const Vector*>{"lower", &bounds.lower},
                                   {"upper", &bounds.upper}}) {
    if (side->size() != 0 && side->size() != n) {
      return std::string("bounds.") + name + " has " + std::to_string(side->size()) +
             " entries, the operator " + std::to_string(n) + " rows (or give none)";
    }
    for (Eigen::Index i = 0; i < side->size(); ++i) {
      if (std::isnan((*side)[i])) return std::string("bounds.") + name + " contains NaN";
    }
  }
  if (bounds.lower.size() == n && bounds.upper.size() == n) {
    for (int i = 0; i < n; ++i) {
      if (bounds.lower[i] > bounds.upper[i]) {
        return "bounds: lower[" + std::to_string(i) + "] > upper[" + std::to_string(i) + "]";
      }
    }
  }
  return {};
}

bool ZeroIsFeasible(const Bounds* bounds) {
  if (bounds == nullptr) return true;
  return (bounds->lower.size() == 0 || (bounds->lower.array() <= 0.0).all()) &&
         (bounds->upper.size() == 0 || (bounds->upper.array() >= 0.0).all());
}

}  // namespace

bool StoppingCriteria::IsValid(std::string* error) const {
  return internal::CheckStopping(max_num_iterations, relative_tolerance, absolute_tolerance,
                                 error);
}

double StoppingCriteria::Threshold(double rhs_norm) const {
  return std::max(relative_tolerance * rhs_norm, absolute_tolerance);
}

SolveSummary LinearSolver::Solve(const LinearOperator& op, const Vector& rhs,
                                 const StoppingCriteria& criteria, Vector* x,
                                 const Bounds* bounds) {
  internal::SolveRecord record(Name());
  SolveSummary& summary = record.summary();
  const SolverRequirements required = requirements();
  std::string error;
  if (!criteria.IsValid(&error)) return record.Reject("invalid stopping criteria: " + error);
  if (required.needs_matrix_entries && op.sparse_matrix() == nullptr) {
    return record.Reject(Name() + " needs the matrix entries; the operator is matrix-free");
  }
  if (required.needs_symmetric_positive_definite &&
      op.structure() != MatrixStructure::kSymmetricPositiveDefinite) {
    return record.Reject(Name() + " needs a symmetric positive definite operator");
  }
  if (!internal::CheckSolveInputs(op, rhs, x, required.uses_initial_guess, &summary)) {
    return summary;
  }
  const int n = op.rows();
  if (bounds != nullptr) {
    if (!required.honours_bounds) return record.Reject(Name() + " does not honour bounds");
    if (const std::string problem = CheckBounds(*bounds, n); !problem.empty()) {
      return record.Reject(problem);
    }
  }
  guess_ = *x;  // restored if DoSolve rejects the input or leaves x non-finite
  summary.rhs_norm = rhs.norm();
  summary.tolerance = criteria.Threshold(summary.rhs_norm);
  if (n == 0) {
    x->resize(0);
    summary.initial_residual_norm = summary.final_residual_norm = 0.0;
    return record.Finish(TerminationType::kConverged, "empty system", 0);
  }
  // b = 0 has the exact solution 0 for any non-singular A (and any box that contains 0).
  if (summary.rhs_norm == 0.0 && ZeroIsFeasible(bounds)) {
    if (required.uses_initial_guess) {
      Vector product(n);
      op.Apply(*x, product);
      summary.initial_residual_norm = product.norm();
    }
    x->setZero(n);
    summary.final_residual_norm = 0.0;
    return record.Finish(TerminationType::kConverged, "zero right-hand side: x = 0", 0);
  }

  DoSolve(op, rhs, criteria, bounds, x, &summary);

  if (summary.termination_type == TerminationType::kInvalidInput) {
    *x = guess_;
  } else if (!x->allFinite()) {
    // A solver must never hand back NaN or inf, whatever it reported.
    if (required.uses_initial_guess) {
      *x = guess_;
    } else {
      x->setZero(n);
    }
    summary.termination_type = TerminationType::kNumericalFailure;
    summary.message += summary.message.empty() ? "" : "; ";
    summary.message += "the solution was not finite: x reset to the guess";
    Vector work;
    summary.final_residual_norm = internal::ResidualNorm(op, rhs, *x, &work);
  }
  summary.time_in_seconds = record.ElapsedSeconds();
  return summary;
}

double ProjectedResidualNorm(const LinearOperator& op, const Vector& rhs, const Bounds& bounds,
                             const Vector& x, Vector* work) {
  work->resize(rhs.size());
  op.Apply(x, *work);
  *work = rhs - *work;
  for (Eigen::Index i = 0; i < work->size(); ++i) {
    const bool at_lower = bounds.lower.size() != 0 && x[i] <= bounds.lower[i];
    const bool at_upper = bounds.upper.size() != 0 && x[i] >= bounds.upper[i];
    double& r = (*work)[i];
    if (at_lower && at_upper) {
      r = 0.0;  // a fixed row: lower == upper
    } else if (at_lower) {
      r = std::max(r, 0.0);
    } else if (at_upper) {
      r = std::min(r, 0.0);
    }
  }
  return work->norm();
}

}  // namespace warmstart
