// The linear operator a solver works on: an assembled sparse matrix or a matrix-free apply.
//
// Design note. Solvers need different things from the system matrix: conjugate gradient needs
// only y = A x (plus a diagonal or block diagonal for its preconditioner), Gauss-Seidel and
// incomplete Cholesky need the entries, CHOLMOD needs the entries and their pattern. A
// LinearOperator therefore always applies itself and may, in addition, expose its diagonal, its
// block diagonal, or the whole sparse matrix. A solver that needs more than the operator exposes
// reports kInvalidInput with a message saying what is missing; it never guesses.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "warmstart/types.h"
#include "warmstart/unknown_layout.h"

namespace warmstart {

/// Whether the operator is known to be symmetric positive definite. CG and CHOLMOD require it;
/// Gauss-Seidel converges for SPD and for strictly diagonally dominant matrices.
enum class MatrixStructure { kSymmetricPositiveDefinite, kGeneral };

class LinearOperator {
 public:
  virtual ~LinearOperator() = default;

  virtual int rows() const = 0;
  virtual int cols() const = 0;
  virtual MatrixStructure structure() const { return MatrixStructure::kSymmetricPositiveDefinite; }

  /// y = A x. `y` has rows() entries and must not alias `x`. Must not allocate.
  virtual void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const = 0;

  /// The diagonal of A (rows() entries). Returns false if the operator cannot provide it.
  virtual bool Diagonal(Vector* diagonal) const;

  /// The diagonal blocks of A, block_size x block_size each (the last block is smaller when
  /// block_size does not divide rows()). Returns false if the operator cannot provide them.
  virtual bool BlockDiagonal(int block_size, std::vector<Matrix>* blocks) const;

  /// The assembled matrix, or nullptr for a matrix-free operator. The pointer stays valid as long
  /// as the operator lives and is not modified.
  virtual const SparseMatrix* sparse_matrix() const { return nullptr; }

  /// False if an entry the operator stores is NaN or inf (checked by every solver before it
  /// starts). Default: the assembled matrix's values, or true for an operator that stores none.
  virtual bool AllEntriesFinite() const;

  /// How the unknowns group into keyed blocks (for warm starts that carry values across systems
  /// whose rows appear and vanish), or nullptr if the operator does not say.
  virtual const UnknownLayout* layout() const { return nullptr; }
};

/// An operator over an assembled sparse matrix, which it references (does not copy).
class SparseMatrixOperator final : public LinearOperator {
 public:
  explicit SparseMatrixOperator(const SparseMatrix& matrix,
                                MatrixStructure structure =
                                    MatrixStructure::kSymmetricPositiveDefinite)
      : matrix_(matrix), structure_(structure) {}

  int rows() const override { return static_cast<int>(matrix_.rows()); }
  int cols() const override { return static_cast<int>(matrix_.cols()); }
  MatrixStructure structure() const override { return structure_; }
  void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const override;
  bool Diagonal(Vector* diagonal) const override;
  bool BlockDiagonal(int block_size, std::vector<Matrix>* blocks) const override;
  const SparseMatrix* sparse_matrix() const override { return &matrix_; }

 private:
  const SparseMatrix& matrix_;
  MatrixStructure structure_;
};

/// A matrix-free operator from callables. `apply` is required; `diagonal` is optional (it enables
/// the Jacobi preconditioner) and so is `block_diagonal`.
class FunctionOperator final : public LinearOperator {
 public:
  using ApplyFunction = std::function<void(const Eigen::Ref<const Vector>&, Eigen::Ref<Vector>)>;
  using DiagonalFunction = std::function<void(Vector*)>;
  using BlockDiagonalFunction = std::function<bool(int, std::vector<Matrix>*)>;

  FunctionOperator(int size, ApplyFunction apply, DiagonalFunction diagonal = nullptr,
                   BlockDiagonalFunction block_diagonal = nullptr,
                   MatrixStructure structure = MatrixStructure::kSymmetricPositiveDefinite);

  int rows() const override { return size_; }
  int cols() const override { return size_; }
  MatrixStructure structure() const override { return structure_; }
  void Apply(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> y) const override {
    apply_(x, y);
  }
  bool Diagonal(Vector* diagonal) const override;
  bool BlockDiagonal(int block_size, std::vector<Matrix>* blocks) const override;

 private:
  int size_;
  ApplyFunction apply_;
  DiagonalFunction diagonal_;
  BlockDiagonalFunction block_diagonal_;
  MatrixStructure structure_;
};

/// Returns true if every stored value of the matrix is finite.
bool AllFinite(const SparseMatrix& matrix);

/// Extracts the diagonal blocks of a sparse matrix (see LinearOperator::BlockDiagonal).
void ExtractBlockDiagonal(const SparseMatrix& matrix, int block_size, std::vector<Matrix>* blocks);

}  // namespace warmstart
