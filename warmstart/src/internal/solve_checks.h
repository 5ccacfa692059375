// Boundary checks and small utilities shared by the solvers: option ranges, input sizes and
// finiteness, the wall clock, the true residual norm, and the refinement of direct solves.
#pragma once

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <sstream>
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

/// The end of a direct solve with a factorisation (CHOLMOD, the block Cholesky): solve, then up to
/// `max_refinements` steps of iterative refinement while ||b - A x|| is above summary->tolerance,
/// and the termination: converged; or a numerical failure for a non-finite solution (x unchanged)
/// or one above the tolerance (x kept: finite, reported). `solve(rhs, out)` applies the factor's
/// inverse and returns false if it could not (`solve_failed` is then the message, x unchanged).
template <typename Solve>
void RefineAndFinish(const LinearOperator& op, const Vector& rhs, int max_refinements,
                     const Solve& solve, const char* solve_failed, Vector* solution,
                     Vector* residual, Vector* correction, Vector* x, SolveSummary* summary) {
  if (!solve(rhs, solution)) {
    summary->SetTermination(TerminationType::kNumericalFailure, solve_failed, 0);
    return;
  }
  double residual_norm = ResidualNorm(op, rhs, *solution, residual);
  int refinements = 0;
  correction->resize(rhs.size());
  while (residual_norm > summary->tolerance && refinements < max_refinements &&
         std::isfinite(residual_norm)) {
    if (!solve(*residual, correction)) break;
    *solution += *correction;
    residual_norm = ResidualNorm(op, rhs, *solution, residual);
    ++refinements;
  }
  summary->final_residual_norm = residual_norm;
  if (!solution->allFinite() || !std::isfinite(residual_norm)) {
    summary->SetTermination(TerminationType::kNumericalFailure,
                            "solution is not finite; x unchanged", refinements);
    return;
  }
  *x = *solution;
  if (residual_norm > summary->tolerance) {
    std::ostringstream out;
    out << "residual " << residual_norm << " exceeds tolerance " << summary->tolerance << " after "
        << refinements << " refinement steps (ill-conditioned matrix)";
    summary->SetTermination(TerminationType::kNumericalFailure, out.str(), refinements);
    return;
  }
  summary->SetTermination(TerminationType::kConverged,
                          refinements == 0 ? "direct solve" : "direct solve with iterative refinement",
                          refinements);
}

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
