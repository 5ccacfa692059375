// Jacobi, block-Jacobi and incomplete-Cholesky preconditioners for conjugate gradient.
#include "warmstart/preconditioner.h"

#include "warmstart/enum_names.h"

#include <Eigen/Cholesky>
#include <Eigen/IterativeLinearSolvers>
#include <cmath>
#include <string>

#include "internal/solve_checks.h"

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

const std::vector<PreconditionerType>& AllPreconditionerTypes() {
  static const std::vector<PreconditionerType> types = {
      PreconditionerType::kJacobi, PreconditionerType::kNone, PreconditionerType::kBlockJacobi,
      PreconditionerType::kIncompleteCholesky};
  return types;
}

bool ParsePreconditionerType(const std::string& name, PreconditionerType* type) {
  return ParseEnumName(name,
                       {PreconditionerType::kNone, PreconditionerType::kJacobi,
                        PreconditionerType::kBlockJacobi, PreconditionerType::kIncompleteCholesky},
                       PreconditionerTypeToString, type);
}

namespace {

class IdentityPreconditioner final : public Preconditioner {
 public:
  bool Compute(const LinearOperator&, std::string*) override { return true; }
  void Apply(const Vector& r, Vector* z) const override { *z = r; }
  void Multiply(const Vector& x, Vector* y) const override { *y = x; }
};

class JacobiPreconditioner final : public Preconditioner {
 public:
  bool Compute(const LinearOperator& op, std::string* error) override {
    if (!op.Diagonal(&inverse_diagonal_)) {
      *error = "jacobi preconditioner: the operator does not provide its diagonal";
      return false;
    }
    if (inverse_diagonal_.size() != op.rows()) {
      *error = "jacobi preconditioner: the operator's diagonal has " +
               std::to_string(inverse_diagonal_.size()) + " entries, expected " +
               std::to_string(op.rows());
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
  void Multiply(const Vector& x, Vector* y) const override {
    y->array() = x.array() / inverse_diagonal_.array();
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
    if (!internal::CheckBlockSizes(inverse_blocks_, op.rows(), error)) {
      *error = "block_jacobi preconditioner: " + *error;
      return false;
    }
    blocks_ = inverse_blocks_;
    for (size_t b = 0; b < inverse_blocks_.size(); ++b) {
      if (!internal::InvertSpdBlockInPlace(&inverse_blocks_[b], &llt_)) {
        *error = "block_jacobi preconditioner: diagonal block " + std::to_string(b) +
                 " is not positive definite";
        return false;
      }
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
  void Multiply(const Vector& x, Vector* y) const override {
    y->resize(x.size());
    int begin = 0;
    for (const Matrix& block : blocks_) {
      const int size = static_cast<int>(block.rows());
      y->segment(begin, size).noalias() = block * x.segment(begin, size);
      begin += size;
    }
  }

 private:
  int block_size_;
  std::vector<Matrix> inverse_blocks_;
  std::vector<Matrix> blocks_;  // the blocks themselves, for Multiply
  Eigen::LLT<Matrix> llt_;  // reused: no allocation while block sizes repeat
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
    // The ordering and symbolic pattern are kept while the sparsity pattern repeats.
    if (!pattern_.Matches(*matrix)) {
      factor_.analyzePattern(*matrix);
      pattern_.Store(*matrix);
    }
    factor_.factorize(*matrix);
    if (factor_.info() != Eigen::Success) {
      pattern_.Clear();
      *error = "incomplete_cholesky preconditioner: factorisation failed";
      return false;
    }
    work_.resize(matrix->rows());
    return true;
  }
  // z = P^-1 S L^-T L^-1 S P r, Eigen's IncompleteCholesky::solve written out so that it runs in
  // the preallocated work_ vector (Eigen's solve() allocates temporaries on every call).
  void Apply(const Vector& r, Vector* z) const override {
    const auto& permutation = factor_.permutationP();
    const bool permuted = permutation.size() == r.size();
    if (permuted) {
      work_.noalias() = permutation * r;
    } else {
      work_ = r;
    }
    work_.array() *= factor_.scalingS().array();
    factor_.matrixL().template triangularView<Eigen::Lower>().solveInPlace(work_);
    factor_.matrixL().adjoint().template triangularView<Eigen::Upper>().solveInPlace(work_);
    work_.array() *= factor_.scalingS().array();
    if (permuted) {
      z->noalias() = permutation.inverse() * work_;
    } else {
      *z = work_;
    }
  }
  // y = P^-1 S^-1 L L^T S^-1 P x, the inverse of Apply's steps in reverse order.
  void Multiply(const Vector& x, Vector* y) const override {
    const auto& permutation = factor_.permutationP();
    const bool permuted = permutation.size() == x.size();
    Vector work = permuted ? Vector(permutation * x) : x;
    work.array() /= factor_.scalingS().array();
    work = (factor_.matrixL().adjoint().template triangularView<Eigen::Upper>() * work).eval();
    work = (factor_.matrixL().template triangularView<Eigen::Lower>() * work).eval();
    work.array() /= factor_.scalingS().array();
    *y = permuted ? Vector(permutation.inverse() * work) : work;
  }

 private:
  // Eigen's IC(0) with diagonal shifting when a pivot is not positive, AMD ordering.
  Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>> factor_;
  internal::SparsityPattern pattern_;
  mutable Vector work_;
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
