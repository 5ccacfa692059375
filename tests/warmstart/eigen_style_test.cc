// Unit tests of the Eigen-style convenience layer.
#include "warmstart/eigen_style.h"

#include <gtest/gtest.h>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

TEST(EigenStyleSolverTest, SolveWithGuessMatchesTheOptionsApi) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 15});
  const Vector rhs = Vector::Ones(matrix.rows());
  EigenStyleSolver solver(std::make_unique<ConjugateGradientSolver>(), nullptr);
  const Vector x = solver.compute(matrix).solveWithGuess(rhs, Vector::Zero(matrix.rows()));
  SparseMatrixOperator op(matrix);
  Vector y = Vector::Zero(matrix.rows());
  const SolveSummary summary = SolveConjugateGradient({}, {}, op, rhs, &y);
  EXPECT_EQ(x, y);
  EXPECT_EQ(solver.iterations(), summary.num_iterations);
  EXPECT_LE(solver.error(), 1e-6);
}

TEST(EigenStyleSolverTest, ToleranceAndBudgetApplyToTheFollowingSolves) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 15});
  const Vector rhs = Vector::Ones(matrix.rows());
  EigenStyleSolver solver(std::make_unique<ConjugateGradientSolver>(), nullptr);
  solver.compute(matrix).setTolerance(1e-10).solve(rhs);
  EXPECT_TRUE(solver.summary().IsConverged());
  EXPECT_LE(solver.error(), 1e-10);
  const int tight = solver.iterations();
  solver.setMaxIterations(3).solve(rhs);
  EXPECT_EQ(solver.iterations(), 3);
  EXPECT_EQ(solver.summary().termination_type, TerminationType::kMaxIterations);
  EXPECT_GT(tight, 3);
}

TEST(EigenStyleSolverTest, SolveRemembersTheWarmStartBetweenCalls) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 15});
  const Vector rhs = Vector::Ones(matrix.rows());
  EigenStyleSolver solver(std::make_unique<ConjugateGradientSolver>(),
                          std::make_unique<PreviousSolutionWarmStart>());
  solver.compute(matrix).solve(rhs);
  EXPECT_GT(solver.iterations(), 0);
  solver.solve(rhs);  // the same system again: the previous solution is already converged
  EXPECT_EQ(solver.iterations(), 0);
  EXPECT_EQ(solver.summary().warm_start, "previous");
}

TEST(EigenStyleSolverTest, SolveWithoutComputeReportsInvalidInput) {
  EigenStyleSolver solver(std::make_unique<ConjugateGradientSolver>(), nullptr);
  solver.solve(Vector::Ones(3));
  EXPECT_EQ(solver.summary().termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(solver.summary().message.find("compute"), std::string::npos);
}

}  // namespace
}  // namespace warmstart
