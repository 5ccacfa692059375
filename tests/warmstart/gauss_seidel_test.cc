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
  Vector x = Vector::Zero(60);
  const SolveSummary summary =
      SolveGaussSeidel(options, {1000, 1e-12, 0.0}, op, Vector::Ones(60), &x);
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
  const StoppingCriteria criteria{100000, 1e-8, 0.0};
  Vector x = Vector::Zero(kSize);
  const SolveSummary gauss_seidel = SolveGaussSeidel(options, criteria, op, rhs, &x);
  options.relaxation = 2.0 / (1.0 + std::sin(M_PI / (kSize + 1)));
  x.setZero();
  const SolveSummary sor = SolveGaussSeidel(options, criteria, op, rhs, &x);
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
  options.record_residual_history = true;
  Vector x = Vector::Zero(30);
  const SolveSummary summary =
      SolveGaussSeidel(options, {100000, 1e-8, 0.0}, op, Vector::Ones(30), &x);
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
  Vector x(2);
  x << 0.25, -0.5;
  const Vector guess = x;
  const SolveSummary summary =
      SolveGaussSeidel(options, {1000, 1e-6, 0.0}, op, Vector::Ones(2), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("diverge"), std::string::npos) << summary.message;
  EXPECT_EQ(x, guess);
}

TEST(GaussSeidelTest, ResidualIsTestedAtTheRequestedInterval) {
  const SparseMatrix matrix = Poisson1d(20);
  SparseMatrixOperator op(matrix);
  GaussSeidelOptions options;
  options.residual_check_interval = 7;
  Vector x = Vector::Zero(20);
  const SolveSummary summary =
      SolveGaussSeidel(options, {100000, 1e-6, 0.0}, op, Vector::Ones(20), &x);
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
  Vector x = Vector::Zero(6);
  const SolveSummary summary =
      SolveGaussSeidel(options, {1000, 1e-12, 0.0}, op, Vector::Ones(6), &x);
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

// The bounded problem min 1/2 x'Ax - b'x subject to x >= 0 for the 1D Poisson matrix with a
// right-hand side that pushes part of x below zero: the solution of this LCP has x_i = 0 with
// (Ax - b)_i >= 0 where the constraint is active, (Ax - b)_i = 0 elsewhere.
TEST(GaussSeidelTest, ProjectedSweepsSolveTheBoxConstrainedProblem) {
  constexpr int kSize = 40;
  const SparseMatrix matrix = Poisson1d(kSize);
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(kSize, -1.0, 1.0);  // the left half pulls x negative
  Bounds bounds;
  bounds.lower = Vector::Zero(kSize);
  Vector x = Vector::Constant(kSize, -3.0);  // infeasible guess: projected first
  GaussSeidelSolver solver;
  const SolveSummary summary = solver.Solve(op, rhs, {100000, 1e-10, 0.0}, &x, &bounds);
  ASSERT_TRUE(summary.IsConverged()) << summary.BriefReport();
  EXPECT_GE(x.minCoeff(), 0.0);
  const Vector gradient = matrix * x - rhs;
  // Complementarity to the solve's accuracy (1e-10 relative, the stopping rule): the projected
  // residual is what the solve drove below tolerance.
  const double tolerance = 1e-9 * rhs.norm();
  int num_active = 0;
  for (int i = 0; i < kSize; ++i) {
    if (x[i] == 0.0) {
      ++num_active;
      EXPECT_GE(gradient[i], -tolerance) << "row " << i;
    } else {
      EXPECT_NEAR(gradient[i], 0.0, tolerance) << "row " << i;
    }
  }
  EXPECT_GT(num_active, 0) << "the test must have active bounds";
  EXPECT_LT(num_active, kSize);
  Vector work;
  EXPECT_NEAR(summary.final_residual_norm, ProjectedResidualNorm(op, rhs, bounds, x, &work),
              1e-12 * rhs.norm());
}

TEST(GaussSeidelTest, BoundsAreRefusedByBlockSweepsAndCheckedForSize) {
  const SparseMatrix matrix = Poisson1d(12);
  SparseMatrixOperator op(matrix);
  Bounds bounds;
  bounds.lower = Vector::Zero(12);
  GaussSeidelOptions block;
  block.block_size = 6;
  Vector x = Vector::Ones(12);
  SolveSummary summary =
      GaussSeidelSolver(block).Solve(op, Vector::Ones(12), {100, 1e-8, 0.0}, &x, &bounds);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("does not honour bounds"), std::string::npos) << summary.message;
  bounds.lower = Vector::Zero(5);
  summary = GaussSeidelSolver().Solve(op, Vector::Ones(12), {100, 1e-8, 0.0}, &x, &bounds);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("bounds.lower has 5 entries"), std::string::npos)
      << summary.message;
  EXPECT_EQ(x, Vector::Ones(12));
}

}  // namespace
}  // namespace warmstart
