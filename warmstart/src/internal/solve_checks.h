// Boundary checks and small utilities shared by the solvers: option ranges, input sizes and
// finiteness, the wall clock, and the true residual norm.
#pragma once

#include <Eigen/Cholesky>
#include <chrono>
#include <string>
#include <vector>

#include "warmstart/linear_operator.h"
#include "warmstart/linear_solver.h"
#include "warmstart/solve_summary.h"

namespace warmstart::internal {

/// Range checks of the common stopping fields; writes a message naming the field and range.
bool CheckStopping(int max_num_iterations, double relative_tolerance, double absolute_tolerance,
                   std::string* error);

/// Checks that op is square, rhs has op.rows() entries and is finite, x is not the rhs itself, the
/// matrix (if assembled) is compressed, the operator's entries are finite
/// (LinearOperator::AllEntriesFinite), and, when `uses_guess`, that *x is finite with op.rows()
/// entries (an empty x is taken as the zero guess and resized). Fills
/// summary->termination_type/message and returns false on the first problem; x is then untouched.
bool CheckSolveInputs(const LinearOperator& op, const Vector& rhs, Vector* x, bool uses_guess,
                      SolveSummary* summary);

/// Remembers a sparsity pattern, to reuse symbolic analyses (CHOLMOD, incomplete Cholesky) while
/// a sequence of matrices keeps the same pattern.
class SparsityPattern {
 public:
  bool Matches(const SparseMatrix& matrix) const;
  void Store(const SparseMatrix& matrix);
  void Clear() { outer_.clear(), inner_.clear(); }

 private:
  std::vector<int> outer_, inner_;
};

/// Checks that `blocks` are square and their sizes add up to n (for operator-supplied blocks).
bool CheckBlockSizes(const std::vector<Matrix>& blocks, int n, std::string* error);

/// Replaces an SPD block by its inverse (Cholesky), using `llt` as reusable workspace; false if the
/// block is not positive definite. Does not allocate while block sizes repeat.
bool InvertSpdBlockInPlace(Matrix* block, Eigen::LLT<Matrix>* llt);

/// ||b - A x||, using `work` (op.rows() entries, resized if needed) as scratch.
double ResidualNorm(const LinearOperator& op, const Vector& rhs, const Vector& x, Vector* work);

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// One solve in progress: the summary being filled and the clock started on construction.
class SolveRecord {
 public:
  explicit SolveRecord(std::string solver_name) { summary_.solver = std::move(solver_name); }
  SolveSummary& summary() { return summary_; }
  /// Ends the solve: sets termination, message, iterations and time; returns the summary.
  SolveSummary Finish(TerminationType type, std::string message, int num_iterations) {
    summary_.termination_type = type;
    summary_.message = std::move(message);
    summary_.num_iterations = num_iterations;
    summary_.time_in_seconds = stopwatch_.ElapsedSeconds();
    return summary_;
  }
  double ElapsedSeconds() const { return stopwatch_.ElapsedSeconds(); }
  /// Ends with kInvalidInput before any work (iterations and time stay -1).
  SolveSummary Reject(std::string message) {
    summary_.termination_type = TerminationType::kInvalidInput;
    summary_.message = std::move(message);
    return summary_;
  }

 private:
  Stopwatch stopwatch_;
  SolveSummary summary_;
};

}  // namespace warmstart::internal
