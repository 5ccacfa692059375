// Block LDL^T (block Thomas) for the block-tridiagonal rod projection matrix.
#include "rod/block_tridiagonal_solver.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "rod/projection_system.h"

namespace rod {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Extracts the tridiagonal 6x6 blocks of a CSR matrix; false if an entry lies outside the band.
bool ExtractTridiagonalBlocks(const warmstart::SparseMatrix& matrix, std::vector<Matrix6>* diagonal,
                              std::vector<Matrix6>* upper) {
  const int n = static_cast<int>(matrix.rows()) / 6;
  diagonal->assign(n, Matrix6::Zero());
  upper->assign(n > 0 ? n - 1 : 0, Matrix6::Zero());
  for (int row = 0; row < matrix.outerSize(); ++row) {
    const int jr = row / 6;
    for (warmstart::SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
      const int jc = static_cast<int>(it.col()) / 6;
      if (jc == jr) {
        (*diagonal)[jr](row % 6, it.col() % 6) = it.value();
      } else if (jc == jr + 1) {
        (*upper)[jr](row % 6, it.col() % 6) = it.value();
      } else if (jc + 1 != jr) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

bool BlockTridiagonalOptions::IsValid(std::string* error) const {
  if (!(relative_tolerance >= 0 && relative_tolerance < 1)) {
    if (error) *error = "relative_tolerance must be in [0, 1)";
    return false;
  }
  if (!(absolute_tolerance >= 0) || !std::isfinite(absolute_tolerance)) {
    if (error) *error = "absolute_tolerance must be >= 0";
    return false;
  }
  if (max_num_refinements < 0) {
    if (error) *error = "max_num_refinements must be >= 0";
    return false;
  }
  return true;
}

BlockTridiagonalSolver::BlockTridiagonalSolver(const BlockTridiagonalOptions& options)
    : options_(options), options_valid_(options.IsValid(nullptr)) {}

warmstart::StoppingCriteria BlockTridiagonalSolver::stopping_criteria() const {
  warmstart::StoppingCriteria criteria;
  criteria.max_num_iterations = 0;
  criteria.relative_tolerance = options_.relative_tolerance;
  criteria.absolute_tolerance = options_.absolute_tolerance;
  return criteria;
}

void BlockTridiagonalSolver::SetStoppingCriteria(const warmstart::StoppingCriteria& criteria) {
  // A direct solve has no iteration budget; only the residual check uses the tolerances.
  options_.relative_tolerance = criteria.relative_tolerance;
  options_.absolute_tolerance = criteria.absolute_tolerance;
  options_valid_ = options_.IsValid(nullptr);
}

bool BlockTridiagonalSolver::Factorize(const std::vector<Matrix6>& diagonal,
                                       const std::vector<Matrix6>& upper) {
  const int n = static_cast<int>(diagonal.size());
  pivots_.resize(n);
  gains_.resize(n > 0 ? n - 1 : 0);
  Matrix6 pivot;
  for (int j = 0; j < n; ++j) {
    pivot = diagonal[j];
    if (j > 0) pivot.noalias() -= upper[j - 1].transpose() * gains_[j - 1];
    if (!pivot.allFinite()) return false;
    pivots_[j].compute(pivot);
    if (pivots_[j].info() != Eigen::Success) return false;
    if (j + 1 < n) gains_[j] = pivots_[j].solve(upper[j]);
  }
  return true;
}

void BlockTridiagonalSolver::SolveFactorized(const warmstart::Vector& rhs,
                                             warmstart::Vector* x) const {
  const int n = static_cast<int>(pivots_.size());
  if (x != &rhs) *x = rhs;
  warmstart::Vector& z = *x;
  for (int j = 1; j < n; ++j) {
    z.segment<6>(6 * j).noalias() -= gains_[j - 1].transpose() * z.segment<6>(6 * (j - 1));
  }
  for (int j = n - 1; j >= 0; --j) {
    Vector6 value = pivots_[j].solve(Vector6(z.segment<6>(6 * j)));
    if (j + 1 < n) value.noalias() -= gains_[j] * z.segment<6>(6 * (j + 1));
    z.segment<6>(6 * j) = value;
  }
}

warmstart::SolveSummary BlockTridiagonalSolver::Solve(const warmstart::LinearOperator& op,
                                                      const warmstart::Vector& rhs,
                                                      warmstart::Vector* x) {
  const Clock::time_point start = Clock::now();
  warmstart::SolveSummary summary;
  summary.solver = Name();
  auto invalid = [&](const std::string& message) {
    summary.termination_type = warmstart::TerminationType::kInvalidInput;
    summary.message = message;
    summary.time_in_seconds = SecondsSince(start);
    return summary;
  };
  if (!options_valid_) return invalid("invalid options or stopping criteria");
  if (x == nullptr) return invalid("x is null");
  if (op.rows() != op.cols() || op.rows() % 6 != 0) {
    return invalid("the operator must be square with a multiple of 6 rows, got " +
                   std::to_string(op.rows()) + " x " + std::to_string(op.cols()));
  }
  if (rhs.size() != op.rows()) {
    return invalid("rhs has " + std::to_string(rhs.size()) + " entries, the operator " +
                   std::to_string(op.rows()) + " rows");
  }
  if (!rhs.allFinite()) return invalid("rhs is not finite");
  const std::vector<Matrix6>* diagonal = nullptr;
  const std::vector<Matrix6>* upper = nullptr;
  if (const auto* system = dynamic_cast<const ProjectionSystem*>(&op)) {
    diagonal = &system->diagonal_blocks();
    upper = &system->upper_blocks();
  } else if (op.sparse_matrix() != nullptr) {
    if (!ExtractTridiagonalBlocks(*op.sparse_matrix(), &extracted_diagonal_, &extracted_upper_)) {
      return invalid("the matrix is not block tridiagonal with 6x6 blocks");
    }
    diagonal = &extracted_diagonal_;
    upper = &extracted_upper_;
  } else {
    return invalid("needs a rod::ProjectionSystem or an operator with a sparse matrix");
  }
  summary.num_iterations = 0;
  summary.rhs_norm = rhs.norm();
  summary.tolerance = std::max(options_.relative_tolerance * summary.rhs_norm,
                               options_.absolute_tolerance);
  if (!Factorize(*diagonal, *upper)) {
    summary.termination_type = warmstart::TerminationType::kNumericalFailure;
    summary.message = "a pivot block is not positive definite (or not finite)";
    summary.time_in_seconds = SecondsSince(start);
    return summary;
  }
  residual_.resize(rhs.size());
  SolveFactorized(rhs, x);
  op.Apply(*x, residual_);
  residual_ = rhs - residual_;
  double residual_norm = residual_.norm();
  int num_refinements = 0;
  while (residual_norm > summary.tolerance && num_refinements < options_.max_num_refinements &&
         std::isfinite(residual_norm)) {
    SolveFactorized(residual_, &correction_);
    *x += correction_;
    op.Apply(*x, residual_);
    residual_ = rhs - residual_;
    residual_norm = residual_.norm();
    ++num_refinements;
  }
  summary.final_residual_norm = residual_norm;
  std::ostringstream message;
  if (!x->allFinite() || !std::isfinite(residual_norm)) {
    x->setZero();
    summary.termination_type = warmstart::TerminationType::kNumericalFailure;
    message << "the solution is not finite; x set to zero";
  } else if (residual_norm <= summary.tolerance) {
    summary.termination_type = warmstart::TerminationType::kConverged;
    message << "block LDL^T solve";
  } else {
    summary.termination_type = warmstart::TerminationType::kNumericalFailure;
    message << "residual " << residual_norm << " above the tolerance " << summary.tolerance
            << " (ill-conditioned); the finite solution is kept";
  }
  if (num_refinements > 0) message << ", " << num_refinements << " refinement step(s)";
  summary.message = message.str();
  summary.time_in_seconds = SecondsSince(start);
  return summary;
}

}  // namespace rod
