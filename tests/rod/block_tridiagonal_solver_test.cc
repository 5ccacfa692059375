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

TEST(BlockTridiagonalSolverTest, ARangeSolveOfOneIndependentChainIsTheFullSolveThere) {
  // Three chains of 7, 5 and 8 blocks in one system, the upper blocks between them zero (rods
  // of a model without junctions): a solve restricted to the middle chain is the full solve of a
  // right-hand side that is zero outside it, and a solve over a range that cuts a chain is not
  // (the check that the restriction is not trivially right).
  std::mt19937 random(kSeed);
  const int sizes[3] = {7, 5, 8};
  std::vector<Matrix6> diagonal, upper;
  for (int chain = 0; chain < 3; ++chain) {
    const warmstart::SparseMatrix part = RandomBlockTridiagonal(sizes[chain], random);
    const Eigen::MatrixXd dense(part);
    for (int j = 0; j < sizes[chain]; ++j) {
      diagonal.push_back(dense.block<6, 6>(6 * j, 6 * j));
      if (j + 1 < sizes[chain]) upper.push_back(dense.block<6, 6>(6 * j, 6 * (j + 1)));
    }
    if (chain < 2) upper.push_back(Matrix6::Zero());
  }
  BlockTridiagonalSolver solver;
  ASSERT_TRUE(solver.Factorize(diagonal, upper));
  const int first = sizes[0], end = sizes[0] + sizes[1];
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(6 * static_cast<int>(diagonal.size()));
  rhs.segment(6 * first, 6 * sizes[1]).setRandom();
  Eigen::VectorXd full;
  solver.SolveFactorized(rhs, &full);
  Eigen::VectorXd restricted = rhs.segment(6 * first, 6 * sizes[1]);
  solver.SolveFactorizedRange(first, end, restricted);
  EXPECT_LT((restricted - full.segment(6 * first, 6 * sizes[1])).norm(),
            kDirectAccuracy * full.norm());
  EXPECT_LT(full.head(6 * first).norm() + full.tail(6 * sizes[2]).norm(),
            kDirectAccuracy * full.norm());
  // A range that cuts the first chain misses its coupling to the blocks left out.
  Eigen::VectorXd head_rhs = Eigen::VectorXd::Zero(rhs.size());
  head_rhs.head(6 * first).setRandom();
  solver.SolveFactorized(head_rhs, &full);
  Eigen::VectorXd cut = head_rhs.head(6 * (first - 2));
  solver.SolveFactorizedRange(0, first - 2, cut);
  EXPECT_GT((cut - full.head(6 * (first - 2))).norm(), 1e-6 * full.norm());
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
