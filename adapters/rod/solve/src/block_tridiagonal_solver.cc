// Block LDL^T (block Thomas) for the block-tridiagonal rod projection matrix.
#include "rod/block_tridiagonal_solver.h"

#include <cmath>

#include "rod/projection_system.h"
#include "refined_direct_solve.h"

namespace rod {
namespace {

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
  if (max_num_refinements < 0) {
    if (error) *error = "max_num_refinements = " + std::to_string(max_num_refinements) +
                        " must be >= 0";
    return false;
  }
  return true;
}

BlockTridiagonalSolver::BlockTridiagonalSolver(const BlockTridiagonalOptions& options)
    : options_(options) {}

warmstart::SolverRequirements BlockTridiagonalSolver::requirements() const {
  warmstart::SolverRequirements requirements;
  requirements.uses_initial_guess = false;
  requirements.needs_block_tridiagonal = true;
  return requirements;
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
  if (x != &rhs) *x = rhs;
  SolveFactorizedRange(0, static_cast<int>(pivots_.size()), *x);
}

void BlockTridiagonalSolver::SolveFactorizedRange(int first_block, int end_block,
                                                  Eigen::Ref<Eigen::VectorXd> x) const {
  const int n = end_block - first_block;
  for (int i = 1; i < n; ++i) {
    const int j = first_block + i;
    x.segment<6>(6 * i).noalias() -= gains_[j - 1].transpose() * x.segment<6>(6 * (i - 1));
  }
  for (int i = n - 1; i >= 0; --i) {
    const int j = first_block + i;
    Vector6 value = pivots_[j].solve(Vector6(x.segment<6>(6 * i)));
    if (i + 1 < n) value.noalias() -= gains_[j] * x.segment<6>(6 * (i + 1));
    x.segment<6>(6 * i) = value;
  }
}

void BlockTridiagonalSolver::DoSolve(const warmstart::LinearOperator& op,
                                     const warmstart::Vector& rhs,
                                     const warmstart::StoppingCriteria&, const warmstart::Bounds*,
                                     warmstart::Vector* x, warmstart::SolveSummary* summary) {
  using warmstart::TerminationType;
  std::string error;
  if (!options_.IsValid(&error)) {
    return summary->SetTermination(TerminationType::kInvalidInput, "invalid options: " + error, -1);
  }
  if (op.rows() % 6 != 0) {
    return summary->SetTermination(
        TerminationType::kInvalidInput,
        "the matrix is not block tridiagonal with 6x6 blocks: " + std::to_string(op.rows()) +
            " rows is not a multiple of 6",
        -1);
  }
  const std::vector<Matrix6>* diagonal = nullptr;
  const std::vector<Matrix6>* upper = nullptr;
  const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
  if (system != nullptr && system->IsBlockTridiagonal()) {
    diagonal = &system->diagonal_blocks();
    upper = &system->upper_blocks();
  } else if (op.sparse_matrix() != nullptr) {
    if (!ExtractTridiagonalBlocks(*op.sparse_matrix(), &extracted_diagonal_, &extracted_upper_)) {
      return summary->SetTermination(TerminationType::kInvalidInput,
                                     "the matrix is not block tridiagonal with 6x6 blocks", -1);
    }
    diagonal = &extracted_diagonal_;
    upper = &extracted_upper_;
  } else {
    return summary->SetTermination(
        TerminationType::kInvalidInput,
        "needs a block-tridiagonal rod::ProjectionSystem or an operator with a sparse matrix", -1);
  }
  if (!Factorize(*diagonal, *upper)) {
    return summary->SetTermination(TerminationType::kNumericalFailure,
                                   "a pivot block is not positive definite", 0);
  }
  internal::SolveRefineAndReport(
      op, rhs, options_.max_num_refinements, "block LDL^T solve",
      [this](const warmstart::Vector& b, warmstart::Vector* solution) { SolveFactorized(b, solution); },
      x, &residual_, &correction_, summary);
}

}  // namespace rod
