// An Eigen-style convenience layer: compute(A), then solveWithGuess(b, x0) or solve(b) with a warm
// start remembered between calls. The options/summary API (linear_solver.h) is the primary one;
// this is for code already written against Eigen's IterativeSolverBase.
#pragma once

#include <memory>

#include "warmstart/linear_solver.h"
#include "warmstart/warm_start.h"

namespace warmstart {

class EigenStyleSolver {
 public:
  /// Takes ownership of both; `warm_start` may be null (zero guess).
  EigenStyleSolver(std::unique_ptr<LinearSolver> solver, std::unique_ptr<WarmStart> warm_start);

  /// Keeps a reference to `matrix`; it must outlive the following solves.
  EigenStyleSolver& compute(const SparseMatrix& matrix);
  /// The relative tolerance of the following solves (Eigen's setTolerance; default 1e-6).
  EigenStyleSolver& setTolerance(double tolerance);
  /// The iteration budget of the following solves (default 1000).
  EigenStyleSolver& setMaxIterations(int max_iterations);
  /// Solves from the explicit guess x0.
  Vector solveWithGuess(const Vector& rhs, const Vector& x0);
  /// Solves from the warm start's prediction (zero without a warm start).
  Vector solve(const Vector& rhs);

  const SolveSummary& summary() const { return summary_; }
  int iterations() const { return summary_.num_iterations; }
  double error() const;  ///< final ||r|| / ||b|| like Eigen's error().

 private:
  std::unique_ptr<LinearSolver> solver_;
  std::unique_ptr<WarmStart> warm_start_;
  std::unique_ptr<SparseMatrixOperator> op_;
  StoppingCriteria criteria_;
  SolveSummary summary_;
};

}  // namespace warmstart
