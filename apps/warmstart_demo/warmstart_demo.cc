// warmstart_demo: solves a slowly varying sequence of rod-shaped SPD systems (random rigid-body
// chains, 6x6 block tridiagonal) with every solver and every classical warm start, and prints what
// each guess buys: iterations, initial residual, guess time and solve time, against CHOLMOD.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "warmstart/cholmod_solver.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"

namespace {

using namespace warmstart;

struct Row {
  std::string solver, guess;
  long iterations = 0;
  double initial_relative_residual = 0;  // median over the systems
  double guess_seconds = 0, solve_seconds = 0;
  int failures = 0;
};

Row Run(LinearSolver& solver, WarmStart& warm_start, const testing::ChainSystemSequence& sequence,
        int num_systems) {
  Row row{solver.Name(), warm_start.Name()};
  SparseMatrix matrix;
  Vector rhs, x;
  std::vector<double> relative_residuals;
  for (int k = 0; k < num_systems; ++k) {
    sequence.System(k, &matrix, &rhs);
    SparseMatrixOperator op(matrix);
    const SolveSummary summary = SolveWithWarmStart(solver, warm_start, op, rhs, &x);
    if (!summary.IsConverged()) ++row.failures;
    row.iterations += summary.num_iterations;
    if (summary.initial_residual_norm >= 0) {
      relative_residuals.push_back(summary.initial_residual_norm / summary.rhs_norm);
    }
    row.guess_seconds += summary.guess_time_in_seconds;
    row.solve_seconds += summary.time_in_seconds;
  }
  if (!relative_residuals.empty()) {
    std::nth_element(relative_residuals.begin(),
                     relative_residuals.begin() + relative_residuals.size() / 2,
                     relative_residuals.end());
    row.initial_relative_residual = relative_residuals[relative_residuals.size() / 2];
  }
  return row;
}

void PrintUsage() {
  std::printf(
      "usage: warmstart_demo [--joints N] [--systems K] [--seed S]\n"
      "Solves K consecutive systems of a slowly moving random rigid-body chain with N joints\n"
      "(6N unknowns) with each solver and warm start and prints a table. Defaults: N=100, K=100.\n");
}

bool ParseInt(const char* text, int min_value, int* value) {
  char* end = nullptr;
  const long parsed = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || parsed < min_value || parsed > 1000000) return false;
  *value = static_cast<int>(parsed);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int num_joints = 100, num_systems = 100, seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    int* target = arg == "--joints" ? &num_joints : arg == "--systems" ? &num_systems
                                                    : arg == "--seed"  ? &seed
                                                                       : nullptr;
    if (arg == "--help" || arg == "-h") {
      PrintUsage();
      return 0;
    }
    if (target == nullptr || i + 1 >= argc || !ParseInt(argv[i + 1], 1, target)) {
      std::fprintf(stderr, "warmstart_demo: bad argument '%s' (expected --joints/--systems/--seed "
                   "followed by an integer in [1, 1000000])\n", arg.c_str());
      PrintUsage();
      return 2;
    }
    ++i;
  }
  testing::RigidBodyChainOptions chain;
  chain.num_joints = num_joints;
  chain.seed = static_cast<uint64_t>(seed);
  const testing::ChainSystemSequence sequence(chain, /*time_per_system=*/0.02);
  std::printf("warmstart_demo: %d systems of a rigid-body chain, %d joints (%d unknowns)\n",
              num_systems, num_joints, 6 * num_joints);

  std::vector<std::unique_ptr<LinearSolver>> solvers;
  for (double tolerance : {1e-6, 1e-10}) {
    ConjugateGradientOptions cg;
    cg.relative_tolerance = tolerance;
    cg.max_num_iterations = 10000;
    solvers.push_back(std::make_unique<ConjugateGradientSolver>(cg));
  }
  GaussSeidelOptions gs;
  gs.block_size = 6;
  gs.sweep = SweepType::kSymmetric;
  gs.max_num_iterations = 20;  // a fixed real-time budget: the guess decides the accuracy
  gs.relative_tolerance = 1e-6;
  solvers.push_back(std::make_unique<GaussSeidelSolver>(gs));

  std::vector<ClassicalWarmStartOptions> guesses(6);
  guesses[1].type = WarmStartType::kPrevious;
  guesses[2].type = WarmStartType::kExtrapolation;
  guesses[2].extrapolation_order = 1;
  guesses[3].type = WarmStartType::kExtrapolation;
  guesses[3].extrapolation_order = 2;
  guesses[4].type = WarmStartType::kProjection;
  guesses[4].projection_num_vectors = 4;
  guesses[5].type = WarmStartType::kProjection;
  guesses[5].projection_num_vectors = 4;
  guesses[5].safeguard.energy_optimal_scaling = true;

  std::printf("\n%-32s %-20s %6s %10s %11s %10s %10s %10s %s\n", "solver", "guess", "rtol",
              "iterations", "med|r0|/|b|", "guess ms", "solve ms", "total ms", "not conv.");
  for (const auto& solver : solvers) {
    for (const ClassicalWarmStartOptions& options : guesses) {
      std::string error;
      auto warm_start = CreateClassicalWarmStart(options, &error);
      const Row row = Run(*solver, *warm_start, sequence, num_systems);
      std::printf("%-32s %-20s %6.0e %10ld %11.2e %10.3f %10.3f %10.3f %d\n", row.solver.c_str(),
                  (row.guess + (options.safeguard.energy_optimal_scaling ? "+scale" : "")).c_str(),
                  solver->stopping_criteria().relative_tolerance, row.iterations,
                  row.initial_relative_residual, 1e3 * row.guess_seconds, 1e3 * row.solve_seconds,
                  1e3 * (row.guess_seconds + row.solve_seconds), row.failures);
    }
  }
  CholmodSolver cholmod;
  ZeroWarmStart zero;
  const Row direct = Run(cholmod, zero, sequence, num_systems);
  std::printf("%-32s %-20s %6s %10s %11s %10s %10.3f %10.3f %d\n", direct.solver.c_str(), "-", "-",
              "-", "-", "-", 1e3 * direct.solve_seconds, 1e3 * direct.solve_seconds,
              direct.failures);
  std::printf("\nTimes are totals over the %d systems; 'total' counts the guess. Gauss-Seidel runs a "
              "fixed budget of %d sweeps, so 'not conv.' counts systems it left above 1e-6.\n",
              num_systems, gs.max_num_iterations);
  return 0;
}
