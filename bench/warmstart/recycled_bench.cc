// recycled_bench: what a recycled Krylov space buys on slowly varying SPD sequences. Solves the
// same sequence with Jacobi-CG from the zero, previous and projection(4) guesses, and with deflated
// Jacobi-CG keeping 8 or 32 recycled directions (from the zero guess, and from projection(4)), and
// prints CG iterations and time per configuration with their ratios to the zero guess, measured in
// one run. Sequences: a moving rigid-body chain (the rod-shaped systems of warmstart_demo) and a
// 2D diffusion problem whose coefficient drifts. Table in docs/warmstart.md.
// Run: build/bin/recycled_bench [--systems K] [--joints N] [--grid G] [--tolerance T]
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/solve_with_warm_start.h"
#include "warmstart/test_problems.h"

namespace {

using namespace warmstart;

struct Sequence {
  std::string name;
  std::vector<SparseMatrix> matrices;
  std::vector<Vector> rhs;
};

struct Configuration {
  std::string guess;       // "zero", "previous", "projection"
  int recycled_dimension;  // 0: plain Jacobi-CG
};

struct Row {
  long iterations = 0;
  int not_converged = 0;
  int drops = 0;  // solves whose summary reports a dropped space
  double guess_seconds = 0, solve_seconds = 0, space_seconds = 0;
};

std::unique_ptr<WarmStart> MakeGuess(const std::string& name) {
  ClassicalWarmStartOptions options;
  if (!ParseWarmStartType(name, &options.type)) return nullptr;
  options.projection_num_vectors = 4;
  std::string error;
  return CreateClassicalWarmStart(options, &error);
}

std::unique_ptr<LinearSolver> MakeSolver(int recycled_dimension) {
  if (recycled_dimension == 0) return std::make_unique<ConjugateGradientSolver>();
  DeflatedConjugateGradientOptions options;
  options.recycled_dimension = recycled_dimension;
  options.harvest_num_directions = std::max(64, 2 * recycled_dimension);
  std::string error;
  return CreateDeflatedConjugateGradientSolver(options, &error);
}

Row Run(const Configuration& configuration, const Sequence& sequence,
        const StoppingCriteria& criteria) {
  auto solver = MakeSolver(configuration.recycled_dimension);
  auto guess = MakeGuess(configuration.guess);
  Row row;
  Vector x;
  for (size_t k = 0; k < sequence.matrices.size(); ++k) {
    SparseMatrixOperator op(sequence.matrices[k]);
    const SolveSummary summary =
        SolveWithWarmStart(*solver, *guess, op, sequence.rhs[k], criteria, &x);
    if (!summary.IsConverged()) ++row.not_converged;
    row.iterations += summary.num_iterations;
    row.guess_seconds += summary.guess_time_in_seconds;
    row.solve_seconds += summary.time_in_seconds;
    if (summary.recycled_space_seconds > 0) row.space_seconds += summary.recycled_space_seconds;
    if (summary.recycled_space_note.find("dropped") != std::string::npos) ++row.drops;
  }
  return row;
}

void PrintTable(const Sequence& sequence, const StoppingCriteria& criteria) {
  const std::vector<Configuration> configurations = {
      {"zero", 0}, {"previous", 0}, {"projection", 0},
      {"zero", 8}, {"zero", 32},    {"projection", 8}};
  std::printf("\n%s: %zu systems, %ld unknowns, Jacobi preconditioner, rtol %.0e\n",
              sequence.name.c_str(), sequence.matrices.size(),
              static_cast<long>(sequence.matrices.front().rows()), criteria.relative_tolerance);
  std::printf("%-28s %10s %8s %9s %9s %9s %9s %8s %6s %6s\n", "configuration", "iterations",
              "x zero", "guess ms", "solve ms", "space ms", "total ms", "x zero", "drops",
              "!conv");
  Row zero;
  for (const Configuration& configuration : configurations) {
    const Row row = Run(configuration, sequence, criteria);
    if (configuration.guess == "zero" && configuration.recycled_dimension == 0) zero = row;
    std::string name = configuration.guess == "projection" ? "projection(4)" : configuration.guess;
    if (configuration.recycled_dimension > 0) {
      name = (configuration.guess == "zero" ? std::string() : name + "+") + "recycled(" +
             std::to_string(configuration.recycled_dimension) + ")";
    }
    const double total = row.guess_seconds + row.solve_seconds;
    const double zero_total = zero.guess_seconds + zero.solve_seconds;
    std::printf("%-28s %10ld %8.2f %9.2f %9.2f %9.2f %9.2f %8.2f %6d %6d\n", name.c_str(),
                row.iterations, static_cast<double>(row.iterations) / zero.iterations,
                1e3 * row.guess_seconds, 1e3 * row.solve_seconds, 1e3 * row.space_seconds,
                1e3 * total, total / zero_total, row.drops, row.not_converged);
  }
  std::printf("'solve ms' includes the recycled space's set-up and harvest ('space ms'); "
              "'total' adds the guess.\n");
}

bool ParseNumber(const char* text, double min_value, double max_value, double* value) {
  char* end = nullptr;
  const double parsed = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(parsed >= min_value && parsed <= max_value)) return false;
  *value = parsed;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  double num_systems = 100, num_joints = 100, grid = 40, tolerance = 1e-6;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    double* target = arg == "--systems"     ? &num_systems
                     : arg == "--joints"    ? &num_joints
                     : arg == "--grid"      ? &grid
                     : arg == "--tolerance" ? &tolerance
                                            : nullptr;
    const double min_value = target == &tolerance ? 1e-14 : 1;
    const double max_value = target == &tolerance ? 0.5 : 100000;
    if (target == nullptr || i + 1 >= argc ||
        !ParseNumber(argv[i + 1], min_value, max_value, target)) {
      std::fprintf(stderr,
                   "usage: recycled_bench [--systems K] [--joints N] [--grid G] [--tolerance T]\n"
                   "(K, N, G integers in [1, 100000], T in [1e-14, 0.5]; defaults 100, 100, 40, "
                   "1e-6)\n");
      return 2;
    }
    ++i;
  }
  const StoppingCriteria criteria{20000, tolerance, 0.0};
  Sequence chain;
  chain.name = "rigid-body chain, " + std::to_string(static_cast<int>(num_joints)) + " joints";
  const testing::ChainSystemSequence chain_generator(
      {.num_joints = static_cast<int>(num_joints)}, /*time_per_system=*/0.02);
  Sequence diffusion;
  diffusion.name = "2D diffusion, " + std::to_string(static_cast<int>(grid)) + "^2 grid";
  const testing::DiffusionSystemSequence diffusion_generator({.grid = static_cast<int>(grid)});
  for (int k = 0; k < static_cast<int>(num_systems); ++k) {
    chain.matrices.emplace_back();
    chain.rhs.emplace_back();
    chain_generator.System(k, &chain.matrices.back(), &chain.rhs.back());
    diffusion.matrices.emplace_back();
    diffusion.rhs.emplace_back();
    diffusion_generator.System(k, &diffusion.matrices.back(), &diffusion.rhs.back());
  }
  PrintTable(chain, criteria);
  PrintTable(diffusion, criteria);
  return 0;
}
