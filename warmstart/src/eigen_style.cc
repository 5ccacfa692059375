// The Eigen-style convenience layer over LinearSolver and WarmStart.
#include "warmstart/eigen_style.h"

#include "warmstart/classical_warm_starts.h"
#include "warmstart/solve_with_warm_start.h"

namespace warmstart {

EigenStyleSolver::EigenStyleSolver(std::unique_ptr<LinearSolver> solver,
                                   std::unique_ptr<WarmStart> warm_start)
    : solver_(std::move(solver)), warm_start_(std::move(warm_start)) {
  if (!warm_start_) warm_start_ = std::make_unique<ZeroWarmStart>();
}

EigenStyleSolver& EigenStyleSolver::compute(const SparseMatrix& matrix) {
  op_ = std::make_unique<SparseMatrixOperator>(matrix);
  return *this;
}

EigenStyleSolver& EigenStyleSolver::setTolerance(double tolerance) {
  criteria_.relative_tolerance = tolerance;
  return *this;
}

EigenStyleSolver& EigenStyleSolver::setMaxIterations(int max_iterations) {
  criteria_.max_num_iterations = max_iterations;
  return *this;
}

Vector EigenStyleSolver::solveWithGuess(const Vector& rhs, const Vector& x0) {
  Vector x = x0;
  if (!op_) {
    summary_ = SolveSummary{};
    summary_.message = "compute(matrix) was not called";
    return x;
  }
  summary_ = solver_->Solve(*op_, rhs, criteria_, &x);
  if (summary_.IsSolutionUsable()) warm_start_->ObserveSolution(*op_, rhs, x);
  return x;
}

Vector EigenStyleSolver::solve(const Vector& rhs) {
  Vector x;
  if (!op_) {
    summary_ = SolveSummary{};
    summary_.message = "compute(matrix) was not called";
    return x;
  }
  summary_ = SolveWithWarmStart(*solver_, *warm_start_, *op_, rhs, criteria_, &x);
  return x;
}

double EigenStyleSolver::error() const {
  if (summary_.rhs_norm <= 0.0) return summary_.final_residual_norm;
  return summary_.final_residual_norm / summary_.rhs_norm;
}

}  // namespace warmstart
