// warmstart_demo: solves a slowly varying sequence of rod-shaped SPD systems (random rigid-body
// chains, 6x6 block tridiagonal) with every solver and every classical warm start, and prints what
// each guess buys (iterations, initial residual, guess and solve time) against CHOLMOD. With
// --sweep it prints what accuracy costs in time: Jacobi-CG over tolerances 1e-2..1e-10 per guess,
// with the error against the direct solution.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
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

/// The systems of the sequence with their direct solutions, computed once.
struct Sequence {
  std::vector<SparseMatrix> matrices;
  std::vector<Vector> rhs, solutions;
  double direct_seconds = 0;  // CHOLMOD, summed over the systems
};

Sequence MakeSequence(const testing::ChainSystemSequence& generator, int num_systems) {
  Sequence sequence;
  sequence.matrices.resize(num_systems);
  sequence.rhs.resize(num_systems);
  sequence.solutions.resize(num_systems);
  CholmodSolver cholmod;
  // The reference's residual check: 1e-8 relative (a direct solve's accuracy on these systems).
  const StoppingCriteria reference{0, 1e-8, 0.0};
  for (int k = 0; k < num_systems; ++k) {
    generator.System(k, &sequence.matrices[k], &sequence.rhs[k]);
    SparseMatrixOperator op(sequence.matrices[k]);
    const SolveSummary summary =
        cholmod.Solve(op, sequence.rhs[k], reference, &sequence.solutions[k]);
    sequence.direct_seconds += summary.time_in_seconds;
  }
  return sequence;
}

struct Row {
  long iterations = 0;
  int not_converged = 0;
  double median_initial_relative_residual = 0;
  double guess_seconds = 0, solve_seconds = 0;
  double max_relative_error = 0;  // ||x - x_direct|| / ||x_direct||
};

Row Run(LinearSolver& solver, const StoppingCriteria& criteria, WarmStart& warm_start,
        const Sequence& sequence) {
  Row row;
  Vector x;
  std::vector<double> relative_residuals;
  for (size_t k = 0; k < sequence.matrices.size(); ++k) {
    SparseMatrixOperator op(sequence.matrices[k]);
    const SolveSummary summary =
        SolveWithWarmStart(solver, warm_start, op, sequence.rhs[k], criteria, &x);
    if (!summary.IsConverged()) ++row.not_converged;
    row.iterations += summary.num_iterations;
    if (summary.initial_residual_norm >= 0) {
      relative_residuals.push_back(summary.initial_residual_norm / summary.rhs_norm);
    }
    row.guess_seconds += summary.guess_time_in_seconds;
    row.solve_seconds += summary.time_in_seconds;
    row.max_relative_error =
        std::max(row.max_relative_error,
                 (x - sequence.solutions[k]).norm() / sequence.solutions[k].norm());
  }
  if (!relative_residuals.empty()) {
    auto middle = relative_residuals.begin() + relative_residuals.size() / 2;
    std::nth_element(relative_residuals.begin(), middle, relative_residuals.end());
    row.median_initial_relative_residual = *middle;
  }
  return row;
}

std::vector<ClassicalWarmStartOptions> ClassicalGuesses(bool with_scaled_projection) {
  std::vector<ClassicalWarmStartOptions> guesses(5);
  guesses[1].type = WarmStartType::kPrevious;
  guesses[2].type = WarmStartType::kExtrapolation;
  guesses[2].extrapolation_order = 1;
  guesses[3].type = WarmStartType::kExtrapolation;
  guesses[3].extrapolation_order = 2;
  guesses[4].type = WarmStartType::kProjection;
  if (with_scaled_projection) {
    guesses.push_back(guesses[4]);
    guesses.back().safeguard.energy_optimal_scaling = true;
  }
  return guesses;
}

std::string GuessName(const ClassicalWarmStartOptions& options) {
  std::string error;
  return CreateClassicalWarmStart(options, &error)->Name() +
         (options.safeguard.energy_optimal_scaling ? "+scale" : "");
}

void PrintSolverTable(const Sequence& sequence) {
  std::vector<std::pair<std::unique_ptr<LinearSolver>, StoppingCriteria>> solvers;
  for (double tolerance : {1e-6, 1e-10}) {
    solvers.emplace_back(std::make_unique<ConjugateGradientSolver>(),
                         StoppingCriteria{10000, tolerance, 0.0});
  }
  GaussSeidelOptions gs;
  gs.block_size = 6;
  gs.sweep = SweepType::kSymmetric;
  // A fixed real-time budget of 20 sweeps: the guess decides the accuracy.
  const StoppingCriteria gs_budget{20, 1e-6, 0.0};
  solvers.emplace_back(std::make_unique<GaussSeidelSolver>(gs), gs_budget);

  std::printf("\n%-32s %-20s %6s %10s %11s %10s %10s %10s %9s\n", "solver", "guess", "rtol",
              "iterations", "med|r0|/|b|", "guess ms", "solve ms", "total ms", "not conv.");
  for (const auto& [solver, criteria] : solvers) {
    for (const ClassicalWarmStartOptions& options : ClassicalGuesses(true)) {
      std::string error;
      auto warm_start = CreateClassicalWarmStart(options, &error);
      const Row row = Run(*solver, criteria, *warm_start, sequence);
      std::printf("%-32s %-20s %6.0e %10ld %11.2e %10.3f %10.3f %10.3f %9d\n",
                  solver->Name().c_str(), GuessName(options).c_str(),
                  criteria.relative_tolerance, row.iterations,
                  row.median_initial_relative_residual, 1e3 * row.guess_seconds,
                  1e3 * row.solve_seconds, 1e3 * (row.guess_seconds + row.solve_seconds),
                  row.not_converged);
    }
  }
  std::printf("%-32s %-20s %6s %10s %11s %10s %10.3f %10.3f %9d\n", "cholmod(simplicial)", "-",
              "-", "-", "-", "-", 1e3 * sequence.direct_seconds, 1e3 * sequence.direct_seconds, 0);
  std::printf("\nTimes are totals over the %zu systems; 'total' counts the guess. Gauss-Seidel "
              "runs a fixed budget of %d sweeps, so 'not conv.' counts systems it left above "
              "1e-6.\n",
              sequence.matrices.size(), gs_budget.max_num_iterations);
}

void PrintAccuracySweep(const Sequence& sequence) {
  const double num_systems = static_cast<double>(sequence.matrices.size());
  std::printf("\nWhat accuracy costs in time: Jacobi-CG, per solve (mean over %zu systems)\n",
              sequence.matrices.size());
  std::printf("%6s %-18s %12s %14s %14s\n", "rtol", "guess", "iterations", "us (w/ guess)",
              "max rel. error");
  for (double tolerance : {1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10}) {
    for (const ClassicalWarmStartOptions& options : ClassicalGuesses(false)) {
      ConjugateGradientSolver solver;
      std::string error;
      auto warm_start = CreateClassicalWarmStart(options, &error);
      const Row row = Run(solver, {10000, tolerance, 0.0}, *warm_start, sequence);
      std::printf("%6.0e %-18s %12.1f %14.1f %14.2e\n", tolerance, GuessName(options).c_str(),
                  row.iterations / num_systems,
                  1e6 * (row.guess_seconds + row.solve_seconds) / num_systems,
                  row.max_relative_error);
    }
  }
  std::printf("%6s %-18s %12s %14.1f %14s\n", "direct", "cholmod", "-",
              1e6 * sequence.direct_seconds / num_systems, "reference");
}

void PrintUsage() {
  std::printf(
      "usage: warmstart_demo [--joints N] [--systems K] [--seed S] [--sweep]\n"
      "Solves K consecutive systems of a slowly moving random rigid-body chain with N joints\n"
      "(6N unknowns) with each solver and warm start and prints a table (defaults N=100,\n"
      "K=100). --sweep prints tolerance against time and error for Jacobi-CG instead.\n");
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
  bool sweep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      PrintUsage();
      return 0;
    }
    if (arg == "--sweep") {
      sweep = true;
      continue;
    }
    int* target = arg == "--joints" ? &num_joints : arg == "--systems" ? &num_systems
                                                    : arg == "--seed"  ? &seed
                                                                       : nullptr;
    if (target == nullptr || i + 1 >= argc || !ParseInt(argv[i + 1], 1, target)) {
      std::fprintf(stderr,
                   "warmstart_demo: bad argument '%s' (expected --sweep, or --joints, --systems "
                   "or --seed followed by an integer in [1, 1000000])\n",
                   arg.c_str());
      PrintUsage();
      return 2;
    }
    ++i;
  }
  testing::RigidBodyChainOptions chain;
  chain.num_joints = num_joints;
  chain.seed = static_cast<uint64_t>(seed);
  const testing::ChainSystemSequence generator(chain, /*time_per_system=*/0.02);
  std::printf("warmstart_demo: %d systems of a rigid-body chain, %d joints (%d unknowns)\n",
              num_systems, num_joints, 6 * num_joints);
  const Sequence sequence = MakeSequence(generator, num_systems);
  if (sweep) {
    PrintAccuracySweep(sequence);
  } else {
    PrintSolverTable(sequence);
  }
  return 0;
}
