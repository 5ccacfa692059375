// Unit tests of the CHOLMOD direct solver: reuse of the symbolic analysis and of the numeric
// factorisation, and failure reporting.
#include "warmstart/cholmod_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "warmstart/test_problems.h"

namespace warmstart {
namespace {

// Both factorisations are backward stable; the chain's condition number (~1e7) times eps bounds
// the forward difference of their solutions (1e-6 leaves a margin of ~100).
constexpr double kFactorizationAgreement = 1e-6;
// The residual check of the solves: 1e-8 relative, what a direct solve reaches on these systems.
const StoppingCriteria kDirect{0, 1e-8, 0.0};

TEST(CholmodSolverTest, SymbolicAnalysisIsReusedWhileThePatternRepeats) {
  const testing::ChainSystemSequence sequence({.num_joints = 40});
  CholmodSolver solver;
  SparseMatrix matrix;
  Vector rhs, x;
  for (int k = 0; k < 10; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    ASSERT_TRUE(solver.Solve(op, rhs, kDirect, &x).IsConverged());
  }
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 1);
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 10);

  const SparseMatrix other = testing::MakeRigidBodyChainSystem({.num_joints = 41});
  SparseMatrixOperator other_op(other);
  ASSERT_TRUE(solver.Solve(other_op, Vector::Ones(other.rows()), kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 2);
}

TEST(CholmodSolverTest, EveryOrderingSolvesAndReportsItsFillAndTime) {
  const auto problem = testing::MakeRandomSpdSystem({.size = 60, .seed = 3});
  SparseMatrixOperator op(problem.matrix);
  Vector reference;
  for (CholmodOrdering ordering : {CholmodOrdering::kDefault, CholmodOrdering::kMetis,
                                   CholmodOrdering::kNestedDissection}) {
    CholmodOptions options;
    options.ordering = ordering;
    CholmodSolver solver(options);
    EXPECT_EQ(solver.factorization()->factor_nonzeros, -1);
    Vector x;
    ASSERT_TRUE(solver.Solve(op, Vector::Ones(60), kDirect, &x).IsConverged()) << solver.Name();
    // L holds at least the lower triangle of the matrix, at most a dense one.
    EXPECT_GE(solver.factorization()->factor_nonzeros, (problem.matrix.nonZeros() + 60) / 2.0);
    EXPECT_LE(solver.factorization()->factor_nonzeros, 60.0 * 61.0 / 2.0);
    EXPECT_GT(solver.factorization()->factorization_seconds, 0.0);
    if (reference.size() == 0) reference = x;
    EXPECT_LE((x - reference).norm(), kFactorizationAgreement * reference.norm()) << solver.Name();
  }
  CholmodOptions metis;
  metis.ordering = CholmodOrdering::kMetis;
  EXPECT_EQ(CholmodSolver(metis).Name(), "cholmod(simplicial, metis)");
  EXPECT_EQ(CholmodSolver().Name(), "cholmod(simplicial)");
}

TEST(CholmodSolverTest, SameSizeWithAnotherPatternGetsANewAnalysis) {
  const auto a = testing::MakeRandomSpdSystem({.size = 50, .seed = 1});
  const auto b = testing::MakeRandomSpdSystem({.size = 50, .seed = 2});
  ASSERT_FALSE(a.matrix.nonZeros() == b.matrix.nonZeros() &&
               std::equal(a.matrix.innerIndexPtr(),
                          a.matrix.innerIndexPtr() + a.matrix.nonZeros(),
                          b.matrix.innerIndexPtr()));
  CholmodSolver solver;
  Vector x;
  SparseMatrixOperator op_a(a.matrix), op_b(b.matrix);
  ASSERT_TRUE(solver.Solve(op_a, Vector::Ones(50), kDirect, &x).IsConverged());
  ASSERT_TRUE(solver.Solve(op_b, Vector::Ones(50), kDirect, &x).IsConverged());
  // b's solution must be b's, which a stale analysis of a's pattern would not give.
  EXPECT_LE((Vector::Ones(50) - b.matrix * x).norm(), 1e-8 * std::sqrt(50.0));
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 2);
  CholmodSolver no_reuse({.reuse_symbolic_analysis = false});
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(no_reuse.Solve(op_a, Vector::Ones(50), kDirect, &x).IsConverged());
  }
  EXPECT_EQ(no_reuse.factorization()->num_symbolic_analyses, 3);
}

TEST(CholmodSolverTest, TheSameMatrixAgainReusesItsFactorization) {
  const auto problem = testing::MakeRandomSpdSystem({.size = 40, .seed = 5});
  SparseMatrixOperator op(problem.matrix);
  const Vector b1 = Vector::Ones(40), b2 = Vector::LinSpaced(40, -1, 1);
  CholmodSolver solver;
  Vector x;
  ASSERT_TRUE(solver.Solve(op, b1, kDirect, &x).IsConverged());
  ASSERT_TRUE(solver.Solve(op, b2, kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 1);
  EXPECT_EQ(solver.factorization()->num_reused_factorizations, 1);
  EXPECT_LE((b2 - problem.matrix * x).norm(), 1e-8 * b2.norm());

  // The same pattern with one value changed (the diagonal stays dominant): factorised again, and
  // the solution is the new matrix's, which the stale factor would not give.
  SparseMatrix changed = problem.matrix;
  changed.coeffRef(7, 7) *= 3.0;
  SparseMatrixOperator changed_op(changed);
  ASSERT_TRUE(solver.Solve(changed_op, b2, kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 2);
  EXPECT_EQ(solver.factorization()->num_symbolic_analyses, 1);
  EXPECT_LE((b2 - changed * x).norm(), 1e-8 * b2.norm());

  CholmodSolver no_reuse({.reuse_factorization = false});
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(no_reuse.Solve(op, b1, kDirect, &x).IsConverged());
  EXPECT_EQ(no_reuse.factorization()->num_numeric_factorizations, 3);
  EXPECT_EQ(no_reuse.factorization()->num_reused_factorizations, 0);
}

TEST(CholmodSolverTest, AFailedFactorizationIsNeverReused) {
  const auto good = testing::MakeRandomSpdSystem({.size = 30, .seed = 4});
  SparseMatrix indefinite = good.matrix;
  indefinite.coeffRef(3, 3) = -5.0 * indefinite.coeff(3, 3);
  SparseMatrixOperator good_op(good.matrix), bad_op(indefinite);
  CholmodSolver solver;
  Vector x;
  ASSERT_TRUE(solver.Solve(good_op, Vector::Ones(30), kDirect, &x).IsConverged());
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(solver.Solve(bad_op, Vector::Ones(30), kDirect, &x).termination_type,
              TerminationType::kNumericalFailure);
  }
  ASSERT_TRUE(solver.Solve(good_op, Vector::Ones(30), kDirect, &x).IsConverged());
  EXPECT_EQ(solver.factorization()->num_reused_factorizations, 0);
  EXPECT_EQ(solver.factorization()->num_numeric_factorizations, 4);
  EXPECT_LE((Vector::Ones(30) - good.matrix * x).norm(), 1e-8 * std::sqrt(30.0));
}

TEST(CholmodSolverTest, IndefiniteMatrixIsANumericalFailureAndLeavesXUntouched) {
  SparseMatrix matrix = testing::MakeRandomSpdSystem({.size = 30, .seed = 2}).matrix;
  matrix.coeffRef(12, 12) = -5.0 * matrix.coeff(12, 12);
  SparseMatrixOperator op(matrix);
  Vector x = Vector::Constant(30, 0.5);
  const Vector before = x;
  CholmodSolver solver;
  const SolveSummary summary = solver.Solve(op, Vector::Ones(30), kDirect, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kNumericalFailure);
  EXPECT_NE(summary.message.find("not positive definite"), std::string::npos) << summary.message;
  EXPECT_EQ(x, before);
  // The solver recovers on the next, valid system.
  const auto good = testing::MakeRandomSpdSystem({.size = 30, .seed = 3});
  SparseMatrixOperator good_op(good.matrix);
  EXPECT_TRUE(solver.Solve(good_op, Vector::Ones(30), kDirect, &x).IsConverged());
}

TEST(CholmodSolverTest, SimplicialAndSupernodalGiveTheSameSolution) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 200});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(matrix.rows(), -1, 1);
  CholmodSolver simplicial({.factorization = CholmodFactorization::kSimplicial});
  CholmodSolver supernodal({.factorization = CholmodFactorization::kSupernodal});
  Vector a, b;
  ASSERT_TRUE(simplicial.Solve(op, rhs, kDirect, &a).IsConverged());
  ASSERT_TRUE(supernodal.Solve(op, rhs, kDirect, &b).IsConverged());
  EXPECT_LE((a - b).norm(), kFactorizationAgreement * a.norm());
}

}  // namespace
}  // namespace warmstart
