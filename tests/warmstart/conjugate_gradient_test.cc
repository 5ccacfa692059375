// Unit tests of the preconditioned conjugate gradient beyond the conformance suite.
#include "warmstart/conjugate_gradient.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "warmstart/test_problems.h"

// Counts heap allocations in this test binary (Eigen allocates with malloc, std containers with
// operator new, which calls malloc): glibc's malloc is wrapped, to show loops allocate nothing.
extern "C" void* __libc_malloc(std::size_t size);
namespace {
std::atomic<long> g_num_allocations{0};
}
extern "C" void* malloc(std::size_t size) {
  ++g_num_allocations;
  return __libc_malloc(size);
}

namespace warmstart {
namespace {

TEST(ConjugateGradientTest, JacobiRemovesTheRowScalingOfABadlyScaledSystem) {
  const auto system = testing::MakeRandomSpdSystem({.size = 400, .scale_spread = 100, .seed = 1});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::Ones(400);
  ConjugateGradientOptions options;
  const StoppingCriteria criteria{100000, 1e-6, 0.0};
  options.preconditioner = PreconditionerType::kNone;
  Vector x_none = Vector::Zero(400), x_jacobi = Vector::Zero(400);
  const SolveSummary none = SolveConjugateGradient(options, criteria, op, rhs, &x_none);
  options.preconditioner = PreconditionerType::kJacobi;
  const SolveSummary jacobi = SolveConjugateGradient(options, criteria, op, rhs, &x_jacobi);
  ASSERT_TRUE(none.IsConverged()) << none.BriefReport();
  ASSERT_TRUE(jacobi.IsConverged()) << jacobi.BriefReport();
  // Jacobi undoes D exactly here (the unscaled matrix has condition number < 10), so it must be
  // far better than unpreconditioned CG; a factor 5 is a loose margin.
  EXPECT_LT(5 * jacobi.num_iterations, none.num_iterations);
}

TEST(ConjugateGradientTest, ResidualHistoryIsRecordedOnlyWhenRequested) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 20});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  ConjugateGradientOptions options;
  Vector x = Vector::Zero(matrix.rows());
  SolveSummary summary = SolveConjugateGradient(options, {}, op, rhs, &x);
  EXPECT_TRUE(summary.residual_history.empty());
  options.record_residual_history = true;
  x.setZero();
  summary = SolveConjugateGradient(options, {}, op, rhs, &x);
  ASSERT_EQ(static_cast<int>(summary.residual_history.size()), summary.num_iterations + 1);
  EXPECT_EQ(summary.residual_history.front(), summary.initial_residual_norm);
  EXPECT_LE(summary.residual_history.back(), summary.tolerance);
}

TEST(ConjugateGradientTest, AbsoluteToleranceWinsWhenLarger) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 30});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  const StoppingCriteria criteria{1000, 1e-12, 1e-3 * rhs.norm()};
  Vector x = Vector::Zero(matrix.rows());
  const SolveSummary summary = SolveConjugateGradient({}, criteria, op, rhs, &x);
  EXPECT_TRUE(summary.IsConverged());
  EXPECT_EQ(summary.tolerance, criteria.absolute_tolerance);
  EXPECT_LE(summary.final_residual_norm, criteria.absolute_tolerance);
}

TEST(ConjugateGradientTest, InvalidOptionsAreRejectedWithTheFieldName) {
  std::string error;
  StoppingCriteria criteria;
  criteria.relative_tolerance = 1.5;
  EXPECT_FALSE(criteria.IsValid(&error));
  EXPECT_NE(error.find("relative_tolerance"), std::string::npos);
  criteria = {};
  criteria.max_num_iterations = -1;
  EXPECT_FALSE(criteria.IsValid(&error));
  EXPECT_NE(error.find("max_num_iterations"), std::string::npos);
  const SparseMatrix chain = testing::MakeRigidBodyChainSystem({.num_joints = 2});
  SparseMatrixOperator chain_op(chain);
  Vector untouched = Vector::Ones(chain.rows());
  const SolveSummary rejected =
      SolveConjugateGradient({}, criteria, chain_op, Vector::Ones(chain.rows()), &untouched);
  EXPECT_EQ(rejected.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(rejected.message.find("max_num_iterations"), std::string::npos) << rejected.message;
  EXPECT_EQ(untouched, Vector::Ones(chain.rows()));

  ConjugateGradientOptions options;
  options.block_size = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("block_size"), std::string::npos);

  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 3});
  SparseMatrixOperator op(matrix);
  Vector x = Vector::Ones(matrix.rows());
  const Vector before = x;
  const SolveSummary summary = SolveConjugateGradient(options, {}, op, Vector::Ones(18), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("block_size"), std::string::npos);
  EXPECT_EQ(x, before);
}

// Allocations of one solve with a budget of `iterations` (after a warm-up solve of the same size).
long AllocationsOfOneSolve(ConjugateGradientSolver& solver, const LinearOperator& op,
                           const Vector& rhs, int iterations) {
  const StoppingCriteria criteria{iterations, 0.0, 0.0};
  Vector x = Vector::Zero(rhs.size());
  const long before = g_num_allocations.load();
  const SolveSummary summary = solver.Solve(op, rhs, criteria, &x);
  const long after = g_num_allocations.load();
  EXPECT_EQ(summary.num_iterations, iterations) << summary.BriefReport();
  return after - before;
}

TEST(ConjugateGradientTest, IterationLoopDoesNotAllocateForAnyPreconditioner) {
  // A random sparse pattern so that incomplete Cholesky is not exact (it would converge at once).
  const SparseMatrix matrix =
      testing::MakeRandomSpdSystem({.size = 300, .scale_spread = 30, .seed = 9}).matrix;
  const int n = static_cast<int>(matrix.rows());
  SparseMatrixOperator sparse_op(matrix);
  FunctionOperator free_op(
      n, [&](const Eigen::Ref<const Vector>& in, Eigen::Ref<Vector> out) {
        out.noalias() = matrix * in;
      },
      [&](Vector* d) { *d = matrix.diagonal(); },
      [&](int block_size, std::vector<Matrix>* blocks) {
        ExtractBlockDiagonal(matrix, block_size, blocks);
        return true;
      });
  const Vector rhs = Vector::Ones(n);
  for (PreconditionerType type :
       {PreconditionerType::kNone, PreconditionerType::kJacobi, PreconditionerType::kBlockJacobi,
        PreconditionerType::kIncompleteCholesky}) {
    SCOPED_TRACE(PreconditionerTypeToString(type));
    ConjugateGradientOptions options;
    options.preconditioner = type;
    ConjugateGradientSolver solver(options);
    const LinearOperator& op =
        type == PreconditionerType::kIncompleteCholesky ? static_cast<const LinearOperator&>(sparse_op)
                                                        : free_op;
    AllocationsOfOneSolve(solver, op, rhs, 1);  // warm-up: sizes the workspace
    const long short_solve = AllocationsOfOneSolve(solver, op, rhs, 3);
    const long long_solve = AllocationsOfOneSolve(solver, op, rhs, 60);
    // Allocations per call (summary strings, preconditioner set-up) must not grow with iterations.
    EXPECT_EQ(short_solve, long_solve);
  }
}

TEST(ConjugateGradientTest, TolerancesBelowAttainableAccuracyStopAsStagnated) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 100});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(matrix.rows(), -1, 1);
  // rtol below double precision times the condition number.
  const StoppingCriteria criteria{20000, 1e-17, 0.0};
  Vector x = Vector::Zero(matrix.rows());
  const SolveSummary summary = SolveConjugateGradient({}, criteria, op, rhs, &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kMaxIterations);
  EXPECT_NE(summary.message.find("stagnated"), std::string::npos) << summary.message;
  // Without detection the whole budget is spent restarting; a few restarts must suffice.
  EXPECT_LT(summary.num_iterations, criteria.max_num_iterations / 4) << summary.BriefReport();
  EXPECT_TRUE(x.allFinite());
}

TEST(ConjugateGradientTest, OperatorCallbacksOfTheWrongSizeAreRejected) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 5});
  const int n = static_cast<int>(matrix.rows());
  FunctionOperator short_diagonal(
      n, [&](const Eigen::Ref<const Vector>& in, Eigen::Ref<Vector> out) { out = matrix * in; },
      [&](Vector* d) { *d = matrix.diagonal().head(n - 3); },
      [&](int, std::vector<Matrix>* blocks) {
        blocks->assign(2, Matrix::Identity(6, 6));  // covers 12 of 30 rows
        return true;
      });
  Vector x = Vector::Zero(n);
  ConjugateGradientOptions options;
  SolveSummary summary = SolveConjugateGradient(options, {}, short_diagonal, Vector::Ones(n), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("diagonal has 27 entries, expected 30"), std::string::npos)
      << summary.message;
  options.preconditioner = PreconditionerType::kBlockJacobi;
  summary = SolveConjugateGradient(options, {}, short_diagonal, Vector::Ones(n), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("cover 12 rows, expected 30"), std::string::npos)
      << summary.message;
}

}  // namespace
}  // namespace warmstart
