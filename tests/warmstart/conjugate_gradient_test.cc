// Unit tests of the preconditioned conjugate gradient beyond the conformance suite.
#include "warmstart/conjugate_gradient.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "warmstart/test_problems.h"

// Counts heap allocations in this test binary, to show the iteration loop allocates nothing.
namespace {
std::atomic<long> g_num_allocations{0};
}
void* operator new(std::size_t size) {
  ++g_num_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace warmstart {
namespace {

TEST(ConjugateGradientTest, JacobiRemovesTheRowScalingOfABadlyScaledSystem) {
  const auto system = testing::MakeRandomSpdSystem({.size = 400, .scale_spread = 100, .seed = 1});
  SparseMatrixOperator op(system.matrix);
  const Vector rhs = Vector::Ones(400);
  ConjugateGradientOptions options;
  options.max_num_iterations = 100000;
  options.preconditioner = PreconditionerType::kNone;
  Vector x_none = Vector::Zero(400), x_jacobi = Vector::Zero(400);
  const SolveSummary none = SolveConjugateGradient(options, op, rhs, &x_none);
  options.preconditioner = PreconditionerType::kJacobi;
  const SolveSummary jacobi = SolveConjugateGradient(options, op, rhs, &x_jacobi);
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
  SolveSummary summary = SolveConjugateGradient(options, op, rhs, &x);
  EXPECT_TRUE(summary.residual_history.empty());
  options.record_residual_history = true;
  x.setZero();
  summary = SolveConjugateGradient(options, op, rhs, &x);
  ASSERT_EQ(static_cast<int>(summary.residual_history.size()), summary.num_iterations + 1);
  EXPECT_EQ(summary.residual_history.front(), summary.initial_residual_norm);
  EXPECT_LE(summary.residual_history.back(), summary.tolerance);
}

TEST(ConjugateGradientTest, AbsoluteToleranceWinsWhenLarger) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 30});
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::Ones(matrix.rows());
  ConjugateGradientOptions options;
  options.relative_tolerance = 1e-12;
  options.absolute_tolerance = 1e-3 * rhs.norm();
  Vector x = Vector::Zero(matrix.rows());
  const SolveSummary summary = SolveConjugateGradient(options, op, rhs, &x);
  EXPECT_TRUE(summary.IsConverged());
  EXPECT_EQ(summary.tolerance, options.absolute_tolerance);
  EXPECT_LE(summary.final_residual_norm, options.absolute_tolerance);
}

TEST(ConjugateGradientTest, InvalidOptionsAreRejectedWithTheFieldName) {
  ConjugateGradientOptions options;
  std::string error;
  options.relative_tolerance = 1.5;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("relative_tolerance"), std::string::npos);
  options = {};
  options.max_num_iterations = -1;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("max_num_iterations"), std::string::npos);
  options = {};
  options.block_size = 0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("block_size"), std::string::npos);

  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 3});
  SparseMatrixOperator op(matrix);
  Vector x = Vector::Ones(matrix.rows());
  const Vector before = x;
  const SolveSummary summary = SolveConjugateGradient(options, op, Vector::Ones(18), &x);
  EXPECT_EQ(summary.termination_type, TerminationType::kInvalidInput);
  EXPECT_NE(summary.message.find("block_size"), std::string::npos);
  EXPECT_EQ(x, before);
}

TEST(ConjugateGradientTest, MatrixFreeIterationLoopDoesNotAllocate) {
  const SparseMatrix matrix = testing::MakeRigidBodyChainSystem({.num_joints = 50});
  const int n = static_cast<int>(matrix.rows());
  FunctionOperator op(
      n, [&](const Eigen::Ref<const Vector>& in, Eigen::Ref<Vector> out) {
        out.noalias() = matrix * in;
      },
      [&](Vector* d) { *d = matrix.diagonal(); });
  const Vector rhs = Vector::Ones(n);
  ConjugateGradientOptions options;
  options.relative_tolerance = 1e-14;
  auto count_allocations = [&](ConjugateGradientSolver& solver, int iterations) {
    solver.SetStoppingCriteria({iterations, 1e-14, 0.0});
    Vector x = Vector::Zero(n);
    const long before = g_num_allocations.load();
    const SolveSummary summary = solver.Solve(op, rhs, &x);
    const long after = g_num_allocations.load();
    EXPECT_EQ(summary.num_iterations, iterations);
    return after - before;
  };
  ConjugateGradientSolver solver(options);
  count_allocations(solver, 1);  // warm-up: sizes the workspace
  const long short_solve = count_allocations(solver, 5);
  const long long_solve = count_allocations(solver, 200);
  // Allocations per call (summary strings, the Jacobi diagonal) must not grow with iterations.
  EXPECT_EQ(short_solve, long_solve);
}

}  // namespace
}  // namespace warmstart
