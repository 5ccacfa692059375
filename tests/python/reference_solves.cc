// The C++ side of the Python bindings' agreement test (test_solvers.py): solves a sequence of
// systems read from a text file with one solver and one warm start, through the library directly,
// and prints each solve's termination, iterations and solution as exact hexadecimal floats.
//   reference_solves FILE SOLVER WARM_START
// FILE: "num_systems n" then per system nnz, indptr (n + 1), indices, data, rhs (%.17g numbers).
// SOLVER: cg-none, cg-jacobi, cg-block_jacobi, cg-incomplete_cholesky, deflated-jacobi (k = 4,
// l = 16: one object for the sequence, so later solves are deflated), gauss_seidel,
// block_gauss_seidel, sor, cholmod, block_cholesky (blocks of 2 rows). WARM_START: none (x0 = 0 each solve) or a classical type: zero, previous,
// extrapolation1, extrapolation2, projection.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/solve_with_warm_start.h"

namespace {

using namespace warmstart;

std::unique_ptr<LinearSolver> MakeSolver(const std::string& name) {
  if (name.rfind("cg-", 0) == 0) {
    ConjugateGradientOptions options;
    if (!ParsePreconditionerType(name.substr(3), &options.preconditioner)) return nullptr;
    return std::make_unique<ConjugateGradientSolver>(options);
  }
  if (name == "deflated-jacobi") {
    DeflatedConjugateGradientOptions options;
    options.recycled_dimension = 4;
    options.harvest_num_directions = 16;
    return std::make_unique<DeflatedConjugateGradientSolver>(options);
  }
  GaussSeidelOptions options;
  if (name == "gauss_seidel") return std::make_unique<GaussSeidelSolver>(options);
  if (name == "block_gauss_seidel") {
    options.block_size = 2;
    options.sweep = SweepType::kSymmetric;
    return std::make_unique<GaussSeidelSolver>(options);
  }
  if (name == "sor") {
    options.relaxation = 1.5;
    return std::make_unique<GaussSeidelSolver>(options);
  }
  if (name == "cholmod") return std::make_unique<CholmodSolver>();
  if (name == "block_cholesky") {
    BlockCholeskyOptions block;
    block.block_size = 2;
    return std::make_unique<BlockCholeskySolver>(block);
  }
  return nullptr;
}

std::unique_ptr<WarmStart> MakeWarmStart(const std::string& name) {
  ClassicalWarmStartOptions options;
  std::string type = name;
  if (name == "extrapolation1" || name == "extrapolation2") {
    type = "extrapolation";
    options.extrapolation_order = name.back() - '0';
  }
  if (!ParseWarmStartType(type, &options.type)) return nullptr;
  std::string error;
  return CreateClassicalWarmStart(options, &error);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: reference_solves FILE SOLVER WARM_START\n");
    return 1;
  }
  std::ifstream in(argv[1]);
  int num_systems = 0, n = 0;
  in >> num_systems >> n;
  std::unique_ptr<LinearSolver> solver = MakeSolver(argv[2]);
  const std::string warm_start_name = argv[3];
  std::unique_ptr<WarmStart> warm_start =
      warm_start_name == "none" ? nullptr : MakeWarmStart(warm_start_name);
  if (!in || solver == nullptr || (warm_start_name != "none" && warm_start == nullptr)) {
    std::fprintf(stderr, "reference_solves: bad file, solver or warm start\n");
    return 1;
  }
  StoppingCriteria criteria;
  criteria.relative_tolerance = 1e-8;
  criteria.max_num_iterations = 2000;
  for (int k = 0; k < num_systems; ++k) {
    int nnz = 0;
    in >> nnz;
    SparseMatrix matrix(n, n);
    matrix.resizeNonZeros(nnz);
    for (int i = 0; i <= n; ++i) in >> matrix.outerIndexPtr()[i];
    for (int i = 0; i < nnz; ++i) in >> matrix.innerIndexPtr()[i];
    for (int i = 0; i < nnz; ++i) in >> matrix.valuePtr()[i];
    Vector rhs(n);
    for (int i = 0; i < n; ++i) in >> rhs[i];
    if (!in) {
      std::fprintf(stderr, "reference_solves: %s: system %d is truncated\n", argv[1], k);
      return 1;
    }
    SparseMatrixOperator op(matrix);
    Vector x;
    const SolveSummary summary = warm_start != nullptr
                                     ? SolveWithWarmStart(*solver, *warm_start, op, rhs, criteria, &x)
                                     : solver->Solve(op, rhs, criteria, &x);
    std::printf("%s %d %d", TerminationTypeToString(summary.termination_type),
                summary.num_iterations, summary.recycled_dimension);
    for (int i = 0; i < x.size(); ++i) std::printf(" %a", x[i]);
    std::printf("\n");
  }
  return 0;
}
