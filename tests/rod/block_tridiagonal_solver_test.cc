// Checks the block LDL^T direct solver against a dense solve, its input checks, and that it
// works from a plain sparse matrix.
#include "rod/block_tridiagonal_solver.h"

#include <random>

#include <gtest/gtest.h>

#include "rod/projection_system.h"

namespace rod {
namespace {

constexpr double kDirectAccuracy = 1e-10;  // relative error for a condition number ~1e3
constexpr unsigned kSeed = 11;
// The residual check of the solves (1e-8 relative, what a direct solve reaches here).
const warmstart::StoppingCriteria kDirect{0, 1e-8, 0.0};

// A random SPD block-tridiagonal matrix: B B^T + n I with B block bidiagonal.
warmstart::SparseMatrix RandomBlockTridiagonal(int num_blocks, std::mt19937& random) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd factor = Eigen::MatrixXd::Zero(6 * num_blocks, 6 * num_blocks);
  for (int j = 0; j < num_blocks; ++j) {
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) {
        factor(6 * j + r, 6 * j + c) = normal(random);
        if (j > 0) factor(6 * j + r, 6 * (j - 1) + c) = normal(random);
      }
    }
  }
  Eigen::MatrixXd dense = factor * factor.transpose();
  dense.diagonal().array() += 6.0;
  return dense.sparseView();
}

TEST(BlockTridiagonalSolverTest, AgreesWithADenseSolve) {
  std::mt19937 random(kSeed);
  const warmstart::SparseMatrix matrix = RandomBlockTridiagonal(20, random);
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd rhs = Eigen::VectorXd::Random(matrix.rows());
  const Eigen::VectorXd expected = Eigen::MatrixXd(matrix).ldlt().solve(rhs);
  BlockTridiagonalSolver solver;
  Eigen::VectorXd x = Eigen::VectorXd::Constant(matrix.rows(), 3.0);  // ignored guess
  const warmstart::SolveSummary summary = solver.Solve(op, rhs, kDirect, &x);
  EXPECT_TRUE(summary.IsConverged()) << summary.message;
  EXPECT_EQ(summary.num_iterations, 0);
  EXPECT_LT((x - expected).norm(), kDirectAccuracy * expected.norm());
  EXPECT_NEAR(summary.final_residual_norm, (rhs - matrix * x).norm(), 1e-12 * rhs.norm());
  EXPECT_FALSE(solver.requirements().uses_initial_guess);
  EXPECT_TRUE(solver.requirements().needs_block_tridiagonal);
}

TEST(BlockTridiagonalSolverTest, SolvingInPlaceOfTheRhsIsInvalidInputNotAWrongResult) {
  std::mt19937 random(kSeed);
  const warmstart::SparseMatrix matrix = RandomBlockTridiagonal(4, random);
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(24, 1.0, 2.0);
  const Eigen::VectorXd before = b;
  BlockTridiagonalSolver solver;
  const warmstart::SolveSummary summary = solver.Solve(op, b, kDirect, &b);
  EXPECT_EQ(summary.termination_type, warmstart::TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("alias"), std::string::npos) << summary.message;
  EXPECT_EQ(b, before);
}

TEST(BlockTridiagonalSolverTest, NanInTheMatrixIsInvalidInputNamedAsSuch) {
  std::mt19937 random(kSeed);
  warmstart::SparseMatrix matrix = RandomBlockTridiagonal(3, random);
  matrix.valuePtr()[7] = std::numeric_limits<double>::quiet_NaN();
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(18, 2.0);
  BlockTridiagonalSolver solver;
  const warmstart::SolveSummary summary =
      solver.Solve(op, Eigen::VectorXd::Ones(18), kDirect, &x);
  EXPECT_EQ(summary.termination_type, warmstart::TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("matrix contains NaN"), std::string::npos) << summary.message;
  EXPECT_EQ(x, Eigen::VectorXd::Constant(18, 2.0));
}

TEST(BlockTridiagonalSolverTest, RejectsAMatrixOutsideTheBlockBand) {
  warmstart::SparseMatrix matrix(18, 18);
  matrix.setIdentity();
  matrix.coeffRef(0, 17) = 0.1;
  matrix.coeffRef(17, 0) = 0.1;
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd rhs = Eigen::VectorXd::Ones(18);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(18);
  BlockTridiagonalSolver solver;
  const warmstart::SolveSummary summary = solver.Solve(op, rhs, kDirect, &x);
  EXPECT_EQ(summary.termination_type, warmstart::TerminationType::kInvalidInput);
  EXPECT_EQ(x, Eigen::VectorXd::Zero(18));
}

TEST(BlockTridiagonalSolverTest, RejectsNonFiniteRightHandSideAndLeavesXUntouched) {
  std::mt19937 random(kSeed);
  const warmstart::SparseMatrix matrix = RandomBlockTridiagonal(3, random);
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd rhs = Eigen::VectorXd::Ones(18);
  rhs[4] = std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd x = Eigen::VectorXd::Constant(18, 2.0);
  BlockTridiagonalSolver solver;
  EXPECT_EQ(solver.Solve(op, rhs, kDirect, &x).termination_type,
            warmstart::TerminationType::kInvalidInput);
  EXPECT_EQ(x, Eigen::VectorXd::Constant(18, 2.0));
}

TEST(BlockTridiagonalSolverTest, ReportsAnIndefiniteMatrixAsNumericalFailure) {
  warmstart::SparseMatrix matrix(12, 12);
  matrix.setIdentity();
  matrix.coeffRef(7, 7) = -1.0;
  const warmstart::SparseMatrixOperator op(matrix);
  Eigen::VectorXd rhs = Eigen::VectorXd::Ones(12);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(12);
  BlockTridiagonalSolver solver;
  EXPECT_EQ(solver.Solve(op, rhs, kDirect, &x).termination_type,
            warmstart::TerminationType::kNumericalFailure);
}

}  // namespace
}  // namespace rod
