// Jacobi, block-Jacobi and incomplete-Cholesky preconditioners for conjugate gradient.
#include "warmstart/preconditioner.h"

#include <Eigen/Cholesky>
#include <Eigen/IterativeLinearSolvers>
#include <cmath>
#include <string>

namespace warmstart {

const char* PreconditionerTypeToString(PreconditionerType type) {
  switch (type) {
    case PreconditionerType::kNone: return "none";
    case PreconditionerType::kJacobi: return "jacobi";
    case PreconditionerType::kBlockJacobi: return "block_jacobi";
    case PreconditionerType::kIncompleteCholesky: return "incomplete_cholesky";
  }
  return "unknown";
}

bool ParsePreconditionerType(const std::string& name, PreconditionerType* type) {
  for (PreconditionerType t : {PreconditionerType::kNone, PreconditionerType::kJacobi,
                               PreconditionerType::kBlockJacobi,
                               PreconditionerType::kIncompleteCholesky}) {
    if (name == PreconditionerTypeToString(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

namespace {

class IdentityPreconditioner final : public Preconditioner {
 public:
  bool Compute(const LinearOperator&, std::string*) override { return true; }
  void Apply(const Vector& r, Vector* z) const override { *z = r; }
};

class JacobiPreconditioner final : public Preconditioner {
 public:
  bool Compute(const LinearOperator& op, std::string* error) override {
    if (!op.Diagonal(&inverse_diagonal_)) {
      *error = "jacobi preconditioner: the operator does not provide its diagonal";
      return false;
    }
    for (Eigen::Index i = 0; i < inverse_diagonal_.size(); ++i) {
      const double d = inverse_diagonal_[i];
      if (!(d > 0.0) || !std::isfinite(d)) {
        *error = "jacobi preconditioner: diagonal entry " + std::to_string(i) + " = " +
                 std::to_string(d) + " is not positive";
        return false;
      }
      inverse_diagonal_[i] = 1.0 / d;
    }
    return true;
  }
  void Apply(const Vector& r, Vector* z) const override {
    z->array() = inverse_diagonal_.array() * r.array();
  }

 private:
  Vector inverse_diagonal_;
};

class BlockJacobiPreconditioner final : public Preconditioner {
 public:
  explicit BlockJacobiPreconditioner(int block_size) : block_size_(block_size) {}
  bool Compute(const LinearOperator& op, std::string* error) override {
    if (!op.BlockDiagonal(block_size_, &inverse_blocks_)) {
      *error = "block_jacobi preconditioner: the operator does not provide its diagonal blocks";
      return false;
    }
    for (size_t b = 0; b < inverse_blocks_.size(); ++b) {
      Eigen::LLT<Matrix> llt(inverse_blocks_[b]);
      if (llt.info() != Eigen::Success) {
        *error = "block_jacobi preconditioner: diagonal block " + std::to_string(b) +
                 " is not positive definite";
        return false;
      }
      inverse_blocks_[b] = llt.solve(Matrix::Identity(llt.rows(), llt.cols()));
    }
    return true;
  }
  void Apply(const Vector& r, Vector* z) const override {
    int begin = 0;
    for (const Matrix& inverse : inverse_blocks_) {
      const int size = static_cast<int>(inverse.rows());
      z->segment(begin, size).noalias() = inverse * r.segment(begin, size);
      begin += size;
    }
  }

 private:
  int block_size_;
  std::vector<Matrix> inverse_blocks_;
};

class IncompleteCholeskyPreconditioner final : public Preconditioner {
 public:
  bool Compute(const LinearOperator& op, std::string* error) override {
    const SparseMatrix* matrix = op.sparse_matrix();
    if (matrix == nullptr) {
      *error = "incomplete_cholesky preconditioner needs an assembled matrix; the operator is "
               "matrix-free";
      return false;
    }
    factor_.compute(*matrix);
    if (factor_.info() != Eigen::Success) {
      *error = "incomplete_cholesky preconditioner: factorisation failed";
      return false;
    }
    return true;
  }
  void Apply(const Vector& r, Vector* z) const override { *z = factor_.solve(r); }

 private:
  // Eigen's IC(0) with diagonal shifting when a pivot is not positive, AMD ordering.
  Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>> factor_;
};

}  // namespace

std::unique_ptr<Preconditioner> CreatePreconditioner(PreconditionerType type, int block_size) {
  switch (type) {
    case PreconditionerType::kNone: return std::make_unique<IdentityPreconditioner>();
    case PreconditionerType::kJacobi: return std::make_unique<JacobiPreconditioner>();
    case PreconditionerType::kBlockJacobi:
      return std::make_unique<BlockJacobiPreconditioner>(block_size);
    case PreconditionerType::kIncompleteCholesky:
      return std::make_unique<IncompleteCholeskyPreconditioner>();
  }
  return nullptr;
}

}  // namespace warmstart
