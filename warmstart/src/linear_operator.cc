// Sparse-matrix and function-backed linear operators, and helpers to read diagonals out of them.
#include "warmstart/linear_operator.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace warmstart {

bool LinearOperator::Diagonal(Vector*) const { return false; }

bool LinearOperator::BlockDiagonal(int, std::vector<Matrix>*) const { return false; }

bool LinearOperator::AllEntriesFinite() const {
  const SparseMatrix* matrix = sparse_matrix();
  return matrix == nullptr || AllFinite(*matrix);
}

void SparseMatrixOperator::Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const {
  y.noalias() = matrix_ * x;
}

bool SparseMatrixOperator::Diagonal(Vector* diagonal) const {
  *diagonal = matrix_.diagonal();
  return true;
}

bool SparseMatrixOperator::BlockDiagonal(int block_size, std::vector<Matrix>* blocks) const {
  ExtractBlockDiagonal(matrix_, block_size, blocks);
  return true;
}

FunctionOperator::FunctionOperator(int size, ApplyFunction apply, DiagonalFunction diagonal,
                                   BlockDiagonalFunction block_diagonal,
                                   MatrixStructure structure)
    : size_(size),
      apply_(std::move(apply)),
      diagonal_(std::move(diagonal)),
      block_diagonal_(std::move(block_diagonal)),
      structure_(structure) {}

bool FunctionOperator::Diagonal(Vector* diagonal) const {
  if (!diagonal_) return false;
  diagonal_(diagonal);
  return true;
}

bool FunctionOperator::BlockDiagonal(int block_size, std::vector<Matrix>* blocks) const {
  if (!block_diagonal_) return false;
  return block_diagonal_(block_size, blocks);
}

bool AllFinite(const SparseMatrix& matrix) {
  // InnerIterator visits only stored entries, also in uncompressed mode (unused slots skipped).
  for (Eigen::Index row = 0; row < matrix.outerSize(); ++row) {
    for (SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
      if (!std::isfinite(it.value())) return false;
    }
  }
  return true;
}

void ExtractBlockDiagonal(const SparseMatrix& matrix, int block_size,
                          std::vector<Matrix>* blocks) {
  const int n = static_cast<int>(matrix.rows());
  const int num_blocks = (n + block_size - 1) / block_size;
  blocks->resize(num_blocks);
  for (int b = 0; b < num_blocks; ++b) {
    const int begin = b * block_size;
    const int size = std::min(block_size, n - begin);
    Matrix& block = (*blocks)[b];
    block.setZero(size, size);
    for (int row = begin; row < begin + size; ++row) {
      for (SparseMatrix::InnerIterator it(matrix, row); it; ++it) {
        const int col = static_cast<int>(it.col());
        if (col >= begin && col < begin + size) block(row - begin, col - begin) = it.value();
      }
    }
  }
}

}  // namespace warmstart
