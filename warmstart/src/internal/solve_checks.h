// Boundary checks and small utilities shared by the solvers: option ranges, input sizes and
// finiteness, the wall clock, and the true residual norm.
#pragma once

#include <chrono>
#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/solve_summary.h"

namespace warmstart::internal {

/// Range checks of the common stopping fields; writes a message naming the field and range.
bool CheckStopping(int max_num_iterations, double relative_tolerance, double absolute_tolerance,
                   std::string* error);

/// Checks that op is square, rhs has op.rows() entries and is finite, the matrix (if assembled) is
/// finite, and, when `uses_guess`, that *x is finite with op.rows() entries (an empty x is taken as
/// the zero guess and resized). Fills summary->termination_type/message and returns false on the
/// first problem; x is then untouched.
bool CheckSolveInputs(const LinearOperator& op, const Vector& rhs, Vector* x, bool uses_guess,
                      SolveSummary* summary);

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

}  // namespace warmstart::internal
