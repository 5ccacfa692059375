// Time and iterations of every solver of the warmstart library on rod-shaped systems: SPD block
// tridiagonal matrices with 6x6 blocks from random rigid-body chains of 10 to 1000 joints.
// Run: build/bin/solver_bench --benchmark_counters_tabular=true (table in docs/warmstart.md).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/test_problems.h"

namespace {

using namespace warmstart;

const SparseMatrix& Chain(int num_joints) {
  static std::map<int, SparseMatrix> cache;
  auto it = cache.find(num_joints);
  if (it == cache.end()) {
    it = cache.emplace(num_joints, testing::MakeRigidBodyChainSystem({.num_joints = num_joints}))
             .first;
  }
  return it->second;
}

void RunSolver(benchmark::State& state, LinearSolver& solver, const StoppingCriteria& criteria) {
  const SparseMatrix& matrix = Chain(static_cast<int>(state.range(0)));
  SparseMatrixOperator op(matrix);
  const Vector rhs = Vector::LinSpaced(matrix.rows(), -1.0, 1.0);
  Vector x;
  SolveSummary summary;
  for (auto _ : state) {
    x.setZero(matrix.rows());
    summary = solver.Solve(op, rhs, criteria, &x);
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["iterations"] = summary.num_iterations;
  state.counters["converged"] = summary.IsConverged() ? 1 : 0;
  state.counters["rel_residual"] = summary.final_residual_norm / summary.rhs_norm;
  state.counters["unknowns"] = static_cast<double>(matrix.rows());
}

void ConjugateGradient(benchmark::State& state, PreconditionerType preconditioner,
                       double tolerance) {
  ConjugateGradientOptions options;
  options.preconditioner = preconditioner;
  ConjugateGradientSolver solver(options);
  RunSolver(state, solver, {100000, tolerance, 0.0});
}

void GaussSeidel(benchmark::State& state, int block_size, double tolerance) {
  GaussSeidelOptions options;
  options.block_size = block_size;
  options.sweep = SweepType::kSymmetric;
  options.residual_check_interval = 5;
  GaussSeidelSolver solver(options);
  // 5000 sweeps take ~1 s at N=1000: beyond that it is not a contender.
  RunSolver(state, solver, {5000, tolerance, 0.0});
}

void Cholmod(benchmark::State& state, CholmodFactorization factorization) {
  CholmodOptions options;
  options.factorization = factorization;
  CholmodSolver solver(options);
  RunSolver(state, solver, {0, 1e-8, 0.0});  // the residual check of a direct solve
}

void Sizes(benchmark::internal::Benchmark* b) {
  for (int n : {10, 30, 100, 300, 1000}) b->Arg(n);
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK_CAPTURE(ConjugateGradient, none_1e-6, PreconditionerType::kNone, 1e-6)->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, jacobi_1e-6, PreconditionerType::kJacobi, 1e-6)->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, block_jacobi_1e-6, PreconditionerType::kBlockJacobi, 1e-6)
    ->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, incomplete_cholesky_1e-6,
                  PreconditionerType::kIncompleteCholesky, 1e-6)
    ->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, none_1e-10, PreconditionerType::kNone, 1e-10)->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, jacobi_1e-10, PreconditionerType::kJacobi, 1e-10)
    ->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, block_jacobi_1e-10, PreconditionerType::kBlockJacobi, 1e-10)
    ->Apply(Sizes);
BENCHMARK_CAPTURE(ConjugateGradient, incomplete_cholesky_1e-10,
                  PreconditionerType::kIncompleteCholesky, 1e-10)
    ->Apply(Sizes);
BENCHMARK_CAPTURE(GaussSeidel, block6_symmetric_1e-6, 6, 1e-6)->Apply(Sizes);
BENCHMARK_CAPTURE(GaussSeidel, point_symmetric_1e-6, 1, 1e-6)->Apply(Sizes);
BENCHMARK_CAPTURE(GaussSeidel, block6_symmetric_1e-10, 6, 1e-10)->Apply(Sizes);
BENCHMARK_CAPTURE(Cholmod, simplicial, CholmodFactorization::kSimplicial)->Apply(Sizes);
BENCHMARK_CAPTURE(Cholmod, supernodal, CholmodFactorization::kSupernodal)->Apply(Sizes);

}  // namespace

BENCHMARK_MAIN();
