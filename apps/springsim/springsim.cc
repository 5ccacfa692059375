// springsim: runs the springs adapter's backward Euler cloth and chain, one summary line per step
// (simulate), or the table of docs/adding_an_adapter.md: Newton and CG iterations per step for
// every classical guess, and the time per step against CHOLMOD (table). Thin over the library.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "springs/spring_simulator.h"

namespace {

constexpr const char* kUsage = R"(usage: springsim <command> [options]

commands:
  table      per cloth size: Newton iterations, CG iterations and time per step for each
             classical guess (zero, previous, extrapolation, projection), against CHOLMOD
             --sizes N,N,...   cloth sizes (N x N particles)            [20,50]
             --steps N         steps per run (after one warm-up run)     [100]
             --repeat N        runs per configuration; the fastest one's
                               time is reported (iterations repeat)    [3]
  simulate   one run, one line per step
             --shape cloth|chain                                         [cloth]
             --size N          particles per side (cloth) or in total    [20]
             --steps N                                                   [100]
             --solver cg|gauss_seidel|cholmod|deflated_cg                [cg]
             --recycled-dimension K  deflated_cg: directions kept, [1, 256]   [8]
             --warm-start zero|previous|extrapolation|projection         [zero]
common options:
  --time-step S     h in s                                               [0.01]
  --tolerance V     Newton's violation tolerance, m/s                    [1e-6]
  --max-newton K    Newton iterations at most                            [10]
  --rtol R          the inner solves' relative tolerance (per_step)      [1e-8]

The cloth is 1 m x 1 m, 0.25 kg in total, structural springs 1e3 N/m, shear 1e2 N/m, pinned at
the two corners of its first row, starting horizontal at rest under gravity.
)";

/// Bad command-line input: main prints the message and exits with status 1.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::map<std::string, std::string> ParseFlags(int argc, char** argv,
                                              const std::vector<std::string>& allowed) {
  std::map<std::string, std::string> flags;
  for (int i = 2; i < argc; ++i) {
    const std::string flag = argv[i];
    bool known = false;
    for (const std::string& name : allowed) known |= flag == name;
    if (!known) throw UsageError("unknown option '" + flag + "' (see springsim --help)");
    if (i + 1 >= argc) throw UsageError("option " + flag + " needs a value");
    flags[flag] = argv[++i];
  }
  return flags;
}

std::string Flag(const std::map<std::string, std::string>& flags, const std::string& name,
                 const std::string& fallback) {
  const auto it = flags.find(name);
  return it == flags.end() ? fallback : it->second;
}

int ParsePositiveInt(const std::string& flag, const std::string& text) {
  try {
    size_t used = 0;
    const long value = std::stol(text, &used);
    if (used == text.size() && value >= 1 && value <= 100000) return static_cast<int>(value);
  } catch (const std::exception&) {
  }
  throw UsageError(flag + ": value '" + text + "' is not an integer in [1, 100000]");
}

double ParsePositive(const std::string& flag, const std::string& text) {
  try {
    size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && value > 0) return value;
  } catch (const std::exception&) {
  }
  throw UsageError(flag + ": value '" + text + "' is not a number > 0");
}

springs::ClothOptions TableCloth(int size) {
  springs::ClothOptions cloth;
  cloth.num_rows = size;
  cloth.num_columns = size;
  cloth.particle_mass = 0.25 / (size * size);
  return cloth;
}

// The options every command shares, from the flags (checked by the simulator's IsValid).
springs::SpringSimulatorOptions CommonOptions(const std::map<std::string, std::string>& flags) {
  springs::SpringSimulatorOptions options;
  options.time_step_in_seconds = ParsePositive("--time-step", Flag(flags, "--time-step", "0.01"));
  options.solver.outer.violation_tolerance =
      ParsePositive("--tolerance", Flag(flags, "--tolerance", "1e-6"));
  options.solver.inner.relative_tolerance = ParsePositive("--rtol", Flag(flags, "--rtol", "1e-8"));
  options.solver.outer.max_num_outer_iterations =
      ParsePositiveInt("--max-newton", Flag(flags, "--max-newton", "10"));
  return options;
}

springs::SpringModel BuildModel(const springs::SpringModelDescription& description) {
  springs::SpringModel model;
  std::string error;
  if (!springs::SpringModel::Build(description, &model, &error)) throw UsageError(error);
  return model;
}

struct RunTotals {
  int num_steps = 0;
  int num_newton = 0;
  int num_inner = 0;
  int num_first_inner = 0;  // of the first Newton iteration's solve
  int num_unconverged_steps = 0;  // Newton did not reach the tolerance
  double violation_sum = 0;       // m/s, of the final violations
  springs::StageSeconds seconds;
  std::string solver, warm_start;
};

RunTotals RunCloth(int size, const springs::SpringSimulatorOptions& options, int num_steps) {
  springs::SpringModelDescription description;
  std::string error;
  if (!springs::MakeClothDescription(TableCloth(size), &description, &error)) {
    throw UsageError(error);
  }
  const springs::SpringModel model = BuildModel(description);
  auto simulator = springs::SpringSimulator::Create(model, options, &error);
  if (simulator == nullptr) throw UsageError(error);
  springs::SpringState state = springs::MakeInitialState(model);
  RunTotals totals;
  totals.solver = simulator->SolverName();
  totals.warm_start = simulator->WarmStartName();
  for (int step = 0; step < num_steps; ++step) {
    const springs::StepSummary summary = simulator->Step(&state);
    if (!summary.finite) throw std::runtime_error("the simulation became non-finite");
    ++totals.num_steps;
    totals.num_newton += summary.num_outer_iterations;
    totals.num_inner += summary.num_inner_iterations;
    if (!summary.inner_iterations_per_outer.empty()) {
      totals.num_first_inner += summary.inner_iterations_per_outer.front();
    }
    totals.num_unconverged_steps += !summary.reached_violation_tolerance;
    totals.violation_sum += summary.violation;
    totals.seconds.Add(summary.seconds);
  }
  return totals;
}

int Table(int argc, char** argv) {
  const auto flags = ParseFlags(
      argc, argv, {"--sizes", "--steps", "--repeat", "--time-step", "--tolerance", "--rtol", "--max-newton"});
  const int num_steps = ParsePositiveInt("--steps", Flag(flags, "--steps", "100"));
  const int num_repeats = ParsePositiveInt("--repeat", Flag(flags, "--repeat", "3"));
  std::vector<int> sizes;
  std::stringstream list(Flag(flags, "--sizes", "20,50"));
  for (std::string item; std::getline(list, item, ',');) {
    sizes.push_back(ParsePositiveInt("--sizes", item));
  }
  const springs::SpringSimulatorOptions common = CommonOptions(flags);
  std::string error;
  if (!common.IsValid(&error)) throw UsageError(error);
  std::printf("h = %g s, %d steps (fastest of %d runs), Newton to %g m/s (K = %d), "
              "CG(block_jacobi) per_step rtol %g\n\n",
              common.time_step_in_seconds, num_steps, num_repeats,
              common.solver.outer.violation_tolerance,
              common.solver.outer.max_num_outer_iterations,
              common.solver.inner.relative_tolerance);
  std::printf("| cloth | unknowns | solver | guess | Newton / step | CG iterations / step | "
              "of which first solve | steps ending at K | mean final violation m/s | ms / step | "
              "guess + solve ms / step | vs CHOLMOD |\n");
  std::printf("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
  // A throwaway run first, so that no configuration pays for cold caches and page faults.
  RunCloth(sizes.front(), common, std::min(num_steps, 10));
  for (int size : sizes) {
    springs::SpringSimulatorOptions cholmod = common;
    cholmod.solver.type = springs::SpringSolverType::kCholmod;
    std::vector<springs::SpringSimulatorOptions> runs = {cholmod};
    for (warmstart::WarmStartType type :
         {warmstart::WarmStartType::kZero, warmstart::WarmStartType::kPrevious,
          warmstart::WarmStartType::kExtrapolation, warmstart::WarmStartType::kProjection}) {
      springs::SpringSimulatorOptions options = common;
      options.warm_start.type = type;
      runs.push_back(options);
    }
    double cholmod_ms = 0;
    for (const springs::SpringSimulatorOptions& options : runs) {
      RunTotals totals = RunCloth(size, options, num_steps);
      for (int repeat = 1; repeat < num_repeats; ++repeat) {
        const RunTotals again = RunCloth(size, options, num_steps);
        if (again.seconds.Total() < totals.seconds.Total()) totals.seconds = again.seconds;
      }
      const double steps = totals.num_steps;
      const double ms = 1e3 * totals.seconds.Total() / steps;
      if (options.solver.type == springs::SpringSolverType::kCholmod) cholmod_ms = ms;
      const bool direct = options.solver.type == springs::SpringSolverType::kCholmod;
      auto per_step = [&](int count) {
        return direct ? std::string("-") : std::to_string(static_cast<int>(count / steps + 0.5));
      };
      std::printf("| %dx%d | %d | %s | %s | %.2f | %s | %s | %d | %.1e | %.2f | %.2f | %.2fx |\n",
                  size, size, 3 * (size * size - 2), direct ? "cholmod" : "cg",
                  totals.warm_start.c_str(), totals.num_newton / steps,
                  per_step(totals.num_inner).c_str(), per_step(totals.num_first_inner).c_str(),
                  totals.num_unconverged_steps, totals.violation_sum / steps, ms,
                  1e3 * (totals.seconds.guess + totals.seconds.solve) / steps, cholmod_ms / ms);
      std::fflush(stdout);
    }
  }
  return 0;
}

int Simulate(int argc, char** argv) {
  const auto flags = ParseFlags(argc, argv,
                                {"--shape", "--size", "--steps", "--solver", "--warm-start",
                                 "--recycled-dimension", "--time-step", "--tolerance", "--rtol",
                                 "--max-newton"});
  springs::SpringSimulatorOptions options = CommonOptions(flags);
  const std::string solver = Flag(flags, "--solver", "cg");
  if (!springs::ParseSpringSolverType(solver, &options.solver.type)) {
    throw UsageError("--solver: '" + solver +
                     "' is not one of cg, gauss_seidel, cholmod, deflated_cg");
  }
  std::string error;
  if (const auto it = flags.find("--recycled-dimension"); it != flags.end()) {
    if (options.solver.type != springs::SpringSolverType::kDeflatedConjugateGradient) {
      throw UsageError("--recycled-dimension needs --solver deflated_cg");
    }
    // The library's declaration checks it and names the flag.
    if (!warmstart::RecycledSpaceSchema().SetFromText("recycled_dimension", it->second,
                                                      "--recycled-dimension",
                                                      &options.solver.deflated, &error)) {
      throw UsageError(error);
    }
  }
  const std::string guess = Flag(flags, "--warm-start", "zero");
  if (!warmstart::ParseWarmStartType(guess, &options.warm_start.type)) {
    throw UsageError("--warm-start: '" + guess +
                     "' is not one of zero, previous, extrapolation, projection");
  }
  const int size = ParsePositiveInt("--size", Flag(flags, "--size", "20"));
  const int num_steps = ParsePositiveInt("--steps", Flag(flags, "--steps", "100"));
  const std::string shape = Flag(flags, "--shape", "cloth");
  springs::SpringModelDescription description;
  bool built = false;
  if (shape == "cloth") {
    built = springs::MakeClothDescription(TableCloth(size), &description, &error);
  } else if (shape == "chain") {
    springs::ChainOptions chain;
    chain.num_particles = size;
    chain.direction = springs::Vector3(1, 0, 0);
    built = springs::MakeChainDescription(chain, &description, &error);
  } else {
    throw UsageError("--shape: '" + shape + "' is not one of cloth, chain");
  }
  if (!built) throw UsageError(error);
  const springs::SpringModel model = BuildModel(description);
  auto simulator = springs::SpringSimulator::Create(model, options, &error);
  if (simulator == nullptr) throw UsageError(error);
  springs::SpringState state = springs::MakeInitialState(model);
  std::printf("%s, %d particles, %s, guess %s\n", shape.c_str(), model.num_particles(),
              simulator->SolverName().c_str(), simulator->WarmStartName().c_str());
  std::printf("step  newton  inner  violation_m/s  energy_J  ms\n");
  for (int step = 0; step < num_steps; ++step) {
    const springs::StepSummary summary = simulator->Step(&state);
    std::printf("%4d  %6d  %5d  %13.3e  %8.4f  %.3f%s\n", step, summary.num_outer_iterations,
                summary.num_inner_iterations, summary.violation,
                springs::MechanicalEnergy(model, state), 1e3 * summary.seconds.Total(),
                summary.finite ? "" : "  non-finite");
    if (!summary.finite) return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
      std::fputs(kUsage, argc < 2 ? stderr : stdout);
      return argc < 2 ? 1 : 0;
    }
    const std::string command = argv[1];
    if (command == "table") return Table(argc, argv);
    if (command == "simulate") return Simulate(argc, argv);
    throw UsageError("unknown command '" + command + "' (see springsim --help)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "springsim: error: %s\n", e.what());
    return 1;
  }
}
