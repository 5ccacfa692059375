// Boundary checks shared by the solvers (see solve_checks.h).
#include "internal/solve_checks.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace warmstart::internal {

bool CheckStopping(int max_num_iterations, double relative_tolerance, double absolute_tolerance,
                   std::string* error) {
  std::ostringstream out;
  if (max_num_iterations < 0) {
    out << "max_num_iterations = " << max_num_iterations << " must be >= 0";
  } else if (!(relative_tolerance >= 0.0 && relative_tolerance < 1.0)) {
    out << "relative_tolerance = " << relative_tolerance << " must be in [0, 1)";
  } else if (!(absolute_tolerance >= 0.0) || !std::isfinite(absolute_tolerance)) {
    out << "absolute_tolerance = " << absolute_tolerance << " must be finite and >= 0";
  } else {
    return true;
  }
  if (error != nullptr) *error = out.str();
  return false;
}

namespace {
bool Fail(SolveSummary* summary, const std::string& message) {
  summary->termination_type = TerminationType::kInvalidInput;
  summary->message = message;
  return false;
}
}  // namespace

bool CheckSolveInputs(const LinearOperator& op, const Vector& rhs, Vector* x, bool uses_guess,
                      SolveSummary* summary) {
  const int n = op.rows();
  if (op.cols() != n) {
    return Fail(summary, "operator is " + std::to_string(n) + " x " + std::to_string(op.cols()) +
                             ", must be square");
  }
  if (rhs.size() != n) {
    return Fail(summary, "rhs has " + std::to_string(rhs.size()) + " entries, operator has " +
                             std::to_string(n) + " rows");
  }
  if (x == nullptr) return Fail(summary, "solution pointer x is null");
  // Solving in place would overwrite b while the iteration still reads it.
  if (n > 0 && x->data() == rhs.data()) return Fail(summary, "x must not alias rhs");
  if (!rhs.allFinite()) return Fail(summary, "rhs contains NaN or inf");
  if (const SparseMatrix* matrix = op.sparse_matrix();
      matrix != nullptr && !matrix->isCompressed()) {
    return Fail(summary, "matrix is not compressed (call makeCompressed() after insert)");
  }
  if (!op.AllEntriesFinite()) return Fail(summary, "matrix contains NaN or inf");
  if (uses_guess) {
    if (x->size() == 0) {
      x->setZero(n);
    } else if (x->size() != n) {
      return Fail(summary, "initial guess has " + std::to_string(x->size()) +
                               " entries, operator has " + std::to_string(n) + " rows");
    } else if (!x->allFinite()) {
      return Fail(summary, "initial guess contains NaN or inf");
    }
  }
  return true;
}

bool SparsityPattern::Matches(const SparseMatrix& matrix) const {
  const size_t n = static_cast<size_t>(matrix.outerSize());
  const size_t nnz = static_cast<size_t>(matrix.nonZeros());
  return outer_.size() == n + 1 && inner_.size() == nnz &&
         std::equal(outer_.begin(), outer_.end(), matrix.outerIndexPtr()) &&
         std::equal(inner_.begin(), inner_.end(), matrix.innerIndexPtr());
}

void SparsityPattern::Store(const SparseMatrix& matrix) {
  outer_.assign(matrix.outerIndexPtr(), matrix.outerIndexPtr() + matrix.outerSize() + 1);
  inner_.assign(matrix.innerIndexPtr(), matrix.innerIndexPtr() + matrix.nonZeros());
}

bool CheckBlockSizes(const std::vector<Matrix>& blocks, int n, std::string* error) {
  int total = 0;
  for (size_t b = 0; b < blocks.size(); ++b) {
    if (blocks[b].rows() != blocks[b].cols()) {
      *error = "diagonal block " + std::to_string(b) + " is " + std::to_string(blocks[b].rows()) +
               " x " + std::to_string(blocks[b].cols()) + ", not square";
      return false;
    }
    total += static_cast<int>(blocks[b].rows());
  }
  if (total != n) {
    *error = "diagonal blocks cover " + std::to_string(total) + " rows, expected " +
             std::to_string(n);
    return false;
  }
  return true;
}

bool InvertSpdBlockInPlace(Matrix* block, Eigen::LLT<Matrix>* llt) {
  llt->compute(*block);
  if (llt->info() != Eigen::Success) return false;
  block->setIdentity();
  llt->solveInPlace(*block);
  return true;
}

double ResidualNorm(const LinearOperator& op, const Vector& rhs, const Vector& x, Vector* work) {
  work->resize(rhs.size());
  op.Apply(x, *work);
  *work = rhs - *work;
  return work->norm();
}

}  // namespace warmstart::internal
