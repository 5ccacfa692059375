// Unit tests of point and block Gauss-Seidel / SOR beyond the conformance suite.
#include "warmstart/gauss_seidel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

SparseMatrix Poisson1d(int n) {
  std::vector<Eigen::Triplet<double>> triplets;
  for (int i = 0; i < n; ++i) {
    triplets.emplace_back(i, i, 2.0);
    if (i + 1 < n) {
      triplets.emplace_back(i, i + 1, -1.0);
      triplets.emplace_back(i + 1, i, -1.0);
    }
  }
  SparseMatrix matrix(n, n);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  return matrix;
}

TEST(GaussSeidelTest, BlockSweepSolvesABlockDiagonalSystemExactlyInOneSweep) {
  SparseMatrix chain = testing::MakeRigidBodyChainSystem({.num_joints = 10});
  // Keep only the 6x6 diagonal blocks.
  chain.prune([](int row, int col, double) { return row / 6 == col / 6; });
  SparseMatrixOperator op(chain);
  GaussSeidelOptions options;
  options.block_size = 6;
  options.relative_tolerance = 1e-12;
  Vector x = Vector::Zero(60);
  const SolveSummary summary = SolveGaussSeidel(options, op, Vector::Ones(60), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(summary.num_iterations, 1);
}

TEST(GaussSeidelTest, OptimalSorBeatsGaussSeidelOnPoisson) {
  // For the 1D Poisson matrix, omega_opt = 2 / (1 + sin(pi h)) turns O(n^2) sweeps into O(n).
  constexpr int kSize = 50;
  const SparseMatrix matrix = Poisson1d(kSize);
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(kSize);
  GaussSeidelOptions options;
  options.relative_tolerance = 1e-8;
  options.max_num_iterations = 100000;
  Vector x = Vector::Zero(kSize);
  const SolveSummary gauss_seidel = SolveGaussSeidel(options, op, rhs, &x);
  options.relaxation = 2.0 / (1.0 + std::sin(M_PI / (kSize + 1)));
  x.setZero();
  const SolveSummary sor = SolveGaussSeidel(options, op, rhs, &x);
  ASSERT_TRUE(gauss_seidel.IsConverged());
  ASSERT_TRUE(sor.IsConverged());
  // Spectral radii: GS cos^2(pi h) ~ 0.9962, SOR(opt) omega - 1 ~ 0.88: ~10x fewer sweeps in
  // theory; 4x is the margin asserted.
  EXPECT_LT(4 * sor.num_iterations, gauss_seidel.num_iterations);
}

TEST(GaussSeidelTest, SymmetricSweepsCountAsOneIterationAndConverge) {
  const SparseMatrix matrix = Poisson1d(30);
  SparseMatrixOperator op(matrix);
  GaussSeidelOptions options;
  options.sweep = SweepType::kSymmetric;
  options.relative_tolerance = 1e-8;
  options.max_num_iterations = 100000;
  options.record_residual_history = true;
  Vector x = Vector::Zero(30);
  const SolveSummary summary = SolveGaussSeidel(options, op, Vector::Ones(30), &x);
  EXPECT_TRUE(summary.IsConverged());
  EXPECT_EQ(static_cast<int>(summary.residual_history.size()), summary.num_iterations + 1);
  // For SPD A, symmetric Gauss-Seidel decreases the A-norm error monotonically; the residual
  // norm is not monotone in general, so only the overall decrease is checked.
  EXPECT_LT(summary.residual_history.back(), summary.residual_history.front());
}

TEST(GaussSeidelTest, DivergingSweepsAreReportedAndTheGuessRestored) {
  // [[1, 3], [3, 1]] is symmetric indefinite; the Gauss-Seidel iteration matrix has spectral
  // radius 9, so the sweeps diverge geometrically.
  SparseMatrix matrix(2, 2);
  matrix.insert(0, 0) = 1;
  matrix.insert(0, 1) = 3;
  matrix.insert(1, 0) = 3;
  matrix.insert(1, 1) = 1;
  matrix.makeCompressed();
  SparseMatrixOperator op(matrix, MatrixStructure::kGeneral);
  GaussSeidelOptions options;
  options.max_num_iterations = 1000;
  Vector x(2);
  x << 0.25, -0.5;
  const Vector guess = x;
  const SolveSummary summary = SolveGaussSeidel(options, op, Vector::Ones(2), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("diverge"), std::string::npos) << summary.message;
  EXPECT_EQ(x, guess);
}

TEST(GaussSeidelTest, ResidualIsTestedAtTheRequestedInterval) {
  const SparseMatrix matrix = Poisson1d(20);
  SparseMatrixOperator op(matrix);
  GaussSeidelOptions options;
  options.residual_check_interval = 7;
  options.max_num_iterations = 100000;
  Vector x = Vector::Zero(20);
  const SolveSummary summary = SolveGaussSeidel(options, op, Vector::Ones(20), &x);
  EXPECT_TRUE(summary.IsConverged());
  EXPECT_EQ(summary.num_iterations % 7, 0);
}

TEST(GaussSeidelTest, NonSymmetricBlocksAreInvertedExactly) {
  // Block diagonal with non-symmetric 2x2 blocks [[4, -20], [1, 4]]: block Gauss-Seidel is exact
  // in one sweep if (and only if) each block is inverted as it is, not through one triangle.
  std::vector<Eigen::Triplet<double>> triplets;
  for (int b = 0; b < 3; ++b) {
    triplets.emplace_back(2 * b, 2 * b, 4.0);
    triplets.emplace_back(2 * b, 2 * b + 1, -20.0);
    triplets.emplace_back(2 * b + 1, 2 * b, 1.0);
    triplets.emplace_back(2 * b + 1, 2 * b + 1, 4.0);
  }
  SparseMatrix matrix(6, 6);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  SparseMatrixOperator op(matrix, MatrixStructure::kGeneral);
  GaussSeidelOptions options;
  options.block_size = 2;
  options.relative_tolerance = 1e-12;
  Vector x = Vector::Zero(6);
  const SolveSummary summary = SolveGaussSeidel(options, op, Vector::Ones(6), &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_EQ(summary.num_iterations, 1);
}

TEST(GaussSeidelTest, InvalidOptionsAreRejectedWithTheFieldName) {
  GaussSeidelOptions options;
  std::string error;
  options.relaxation = 2.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("relaxation"), std::string::npos);
  options = {};
  options.residual_check_interval = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("residual_check_interval"), std::string::npos);
}

}  // namespace
}  // namespace warmstart
