// Measures the rod simulator on the paper's bending rod: per-step time, inner iterations,
// constraint violation and deviation from the direct solver's trajectory.
#include "sweep.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli.h"
#include "rod/rod_simulator.h"
#include "rod/scene.h"
#include "rod/scene_run.h"
#include "rod/scene_stepper.h"

namespace rodsim {

const char* const kSweepUsage = R"(usage: rodsim sweep [options]
Runs the paper's bending rod (L = 4 m, r = 0.05 m, E = 1e5 Pa, phi0 = 0, gravity, h = 0.02 s,
4 outer iterations) and prints Markdown tables; the direct solver is the reference trajectory.
  --table NAME        scaling | accuracy | convergence | all (default all: scaling and accuracy)
                      convergence: the hard-case grid (E, N, h) under the paper's fixed K = 4
                      against the default tolerance 1e-5 with a cap of 25 (direct solver), and
                      what each constraint tolerance costs in time
  --segments LIST     N values of the scaling table (default 10,30,100,300,1000)
  --accuracy-segments LIST  N values of the accuracy table (default 30,100)
  --steps N           time steps per run (default 50)
  --young E           Young's modulus in Pa (default 1e5)
  --table scene --scene FILE [--tolerances LIST]
                      the accuracy-cost table of a scene (e.g. scenes/net.json): direct, then
                      cg with each preconditioner and gauss_seidel, each with every classical
                      warm start (projection: 4 vectors), at each inner relative tolerance
                      (default 1e-3,1e-5,1e-7), the scene's outer loop; error against the
                      direct solver with the outer tolerance 1e-8 (cap 100)
  --table contact_hard_cases --scene FILE [--duration T]
                      the hard-case grid of a contact scene (e.g. scenes/helix_on_ground.json):
                      every rod's E (torsion modulus scaled with it) in 1e4..1e10 Pa, N in
                      10, 50, 200, h in 1e-3..0.05 s for T seconds of simulated time (default 1),
                      the scene's solver and outer loop: length change, unconverged steps, ground
                      penetration, outer iterations, time per step
)";

namespace {

using Clock = std::chrono::steady_clock;

struct RunResult {
  double milliseconds_per_step = 0;
  double iterations_per_step = 0;
  std::vector<double> iterations_per_outer;  // mean over steps, per outer-iteration slot
  double max_violation = 0;
  double max_deviation = 0;  // m, from the reference trajectory
  int unconverged = 0;
  bool finite = true;
  std::vector<std::vector<rod::Vector3>> trajectory;
};

// The paper's bending rod with N segments and modulus E under gravity.
rod::RodModel BendingRodModel(int num_segments, double young_modulus) {
  rod::RodDescription description = rod::PaperBendingRod();
  description.num_segments = num_segments;
  description.young_modulus = young_modulus;
  description.torsion_modulus = -1;
  rod::SceneEffects effects;
  effects.gravity = rod::Vector3(0, -9.81, 0);
  rod::RodModel model;
  std::string error;
  if (!rod::RodModel::Build({description}, effects, &model, &error)) throw UsageError(error);
  return model;
}

RunResult Run(int num_segments, double young_modulus, int num_steps,
              const rod::SimulatorOptions& options,
              const std::vector<std::vector<rod::Vector3>>* reference) {
  const rod::RodModel model = BendingRodModel(num_segments, young_modulus);
  std::string error;
  auto simulator = rod::RodSimulator::Create(model, options, &error);
  if (simulator == nullptr) throw UsageError(error);
  rod::RodState state = rod::MakeInitialState(model);
  RunResult result;
  result.iterations_per_outer.assign(options.solver.outer.max_num_outer_iterations, 0.0);
  double seconds = 0;
  for (int step = 0; step < num_steps; ++step) {
    const Clock::time_point start = Clock::now();
    const rod::StepSummary summary = simulator->Step(&state);
    seconds += std::chrono::duration<double>(Clock::now() - start).count();
    result.iterations_per_step += summary.num_inner_iterations;
    for (size_t k = 0; k < summary.inner_iterations_per_outer.size(); ++k) {
      result.iterations_per_outer[k] += summary.inner_iterations_per_outer[k];
    }
    result.max_violation = std::max(result.max_violation, summary.max_constraint_violation);
    result.unconverged += summary.num_unconverged_solves;
    if (!summary.finite) result.finite = false;
    result.trajectory.push_back(state.positions);
    if (reference != nullptr) {
      for (size_t s = 0; s < state.positions.size(); ++s) {
        result.max_deviation = std::max(
            result.max_deviation, (state.positions[s] - (*reference)[step][s]).norm());
      }
    }
  }
  result.milliseconds_per_step = 1e3 * seconds / num_steps;
  result.iterations_per_step /= num_steps;
  for (double& value : result.iterations_per_outer) value /= num_steps;
  return result;
}

rod::SimulatorOptions Options(rod::ProjectionSolverType type,
                              warmstart::PreconditionerType preconditioner,
                              warmstart::WarmStartType warm_start, double relative_tolerance,
                              warmstart::StoppingPolicy stopping) {
  rod::SimulatorOptions options;
  options.time_step_in_seconds = 0.02;
  options.solver.type = type;
  options.solver.preconditioner = preconditioner;
  options.solver.inner.relative_tolerance = relative_tolerance;
  options.solver.inner.policy = stopping;
  options.solver.inner.max_num_iterations = 10000;
  options.solver.outer = rod::FixedOuterIterations(4);
  options.warm_start.type = warm_start;
  return options;
}

std::vector<int> ParseList(const std::string& flag, const std::string& text) {
  std::vector<int> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) values.push_back(ParseInt(flag, item, 2, 100000));
  if (values.empty()) throw UsageError(flag + ": empty list");
  return values;
}

std::string PerOuter(const std::vector<double>& values) {
  std::string text;
  char buffer[32];
  for (double value : values) {
    std::snprintf(buffer, sizeof(buffer), "%s%.0f", text.empty() ? "" : " / ", value);
    text += buffer;
  }
  return text;
}

void ScalingTable(const std::vector<int>& segments, double young_modulus, int num_steps) {
  using rod::ProjectionSolverType;
  using warmstart::PreconditionerType;
  using warmstart::WarmStartType;
  struct Config {
    const char* solver;
    const char* guess;
    rod::SimulatorOptions options;
  };
  const warmstart::StoppingPolicy per_step = warmstart::StoppingPolicy::kPerStep;
  const std::vector<Config> configs = {
      {"direct (block LDL^T)", "-", Options(ProjectionSolverType::kDirect, PreconditionerType::kNone, WarmStartType::kZero, 1e-6, per_step)},
      {"cholmod (simplicial)", "-", Options(ProjectionSolverType::kCholmod, PreconditionerType::kNone, WarmStartType::kZero, 1e-6, per_step)},
      {"cg(jacobi) 1e-6", "zero", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kJacobi, WarmStartType::kZero, 1e-6, per_step)},
      {"cg(jacobi) 1e-6", "previous", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kJacobi, WarmStartType::kPrevious, 1e-6, per_step)},
      {"cg(jacobi) 1e-6", "extrapolation", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kJacobi, WarmStartType::kExtrapolation, 1e-6, per_step)},
      {"cg(jacobi) 1e-6", "projection", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kJacobi, WarmStartType::kProjection, 1e-6, per_step)},
      {"cg(block_jacobi) 1e-6", "zero", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kBlockJacobi, WarmStartType::kZero, 1e-6, per_step)},
      {"cg(incomplete_cholesky) 1e-6", "zero", Options(ProjectionSolverType::kConjugateGradient, PreconditionerType::kIncompleteCholesky, WarmStartType::kZero, 1e-6, per_step)},
      {"gauss_seidel(6x6 blocks) 1e-6", "zero", Options(ProjectionSolverType::kGaussSeidel, PreconditionerType::kNone, WarmStartType::kZero, 1e-6, per_step)},
      {"xpbd_gauss_seidel (4 sweeps)", "-", Options(ProjectionSolverType::kXpbdGaussSeidel, PreconditionerType::kNone, WarmStartType::kZero, 1e-6, per_step)},
  };
  std::printf("\n### Cost against N (bending rod, E = %g Pa, %d steps of 0.02 s, 4 outer iterations, stopping per_step)\n\n",
              young_modulus, num_steps);
  std::printf("| N | solver | warm start | ms / step | inner iterations / step | per outer iteration | unconverged solves | max violation | max deviation from direct (m) |\n");
  std::printf("|---:|---|---|---:|---:|---|---:|---:|---:|\n");
  for (int n : segments) {
    std::vector<std::vector<rod::Vector3>> reference;
    for (size_t c = 0; c < configs.size(); ++c) {
      // Gauss-Seidel needs ~N^2 sweeps: beyond N = 100 it only burns its budget.
      if (configs[c].options.solver.type == ProjectionSolverType::kGaussSeidel && n > 100) {
        continue;
      }
      rod::SimulatorOptions options = configs[c].options;
      if (options.solver.type == ProjectionSolverType::kGaussSeidel) options.solver.inner.max_num_iterations = 2000;
      const RunResult result = Run(n, young_modulus, num_steps, options, c == 0 ? nullptr : &reference);
      if (c == 0) reference = result.trajectory;
      std::printf("| %d | %s | %s | %.3f | %.1f | %s | %d | %.2e | %.2e |%s\n", n, configs[c].solver,
                  configs[c].guess, result.milliseconds_per_step, result.iterations_per_step,
                  PerOuter(result.iterations_per_outer).c_str(), result.unconverged,
                  result.max_violation, result.max_deviation, result.finite ? "" : " NOT FINITE");
      std::fflush(stdout);
    }
  }
}

void AccuracyTable(const std::vector<int>& segments, double young_modulus, int num_steps) {
  std::printf("\n### What accuracy costs in time (cg(jacobi), zero guess, bending rod, E = %g Pa, %d steps)\n\n",
              young_modulus, num_steps);
  std::printf("| N | stopping | rtol | ms / step | inner iterations / step | per outer iteration | max violation | max deviation from direct (m) |\n");
  std::printf("|---:|---|---:|---:|---:|---|---:|---:|\n");
  for (int n : segments) {
    const RunResult reference =
        Run(n, young_modulus, num_steps,
            Options(rod::ProjectionSolverType::kDirect, warmstart::PreconditionerType::kNone,
                    warmstart::WarmStartType::kZero, 1e-6, warmstart::StoppingPolicy::kPerStep),
            nullptr);
    std::printf("| %d | direct | - | %.3f | 0 | - | %.2e | 0 |\n", n,
                reference.milliseconds_per_step, reference.max_violation);
    for (warmstart::StoppingPolicy policy : {warmstart::StoppingPolicy::kPerSystem, warmstart::StoppingPolicy::kPerStep,
                                       warmstart::StoppingPolicy::kEisenstatWalker}) {
      for (double rtol : {1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10}) {
        const RunResult result =
            Run(n, young_modulus, num_steps,
                Options(rod::ProjectionSolverType::kConjugateGradient,
                        warmstart::PreconditionerType::kJacobi, warmstart::WarmStartType::kZero,
                        rtol, policy),
                &reference.trajectory);
        std::printf("| %d | %s | %.0e | %.3f | %.1f | %s | %.2e | %.2e |%s\n", n,
                    warmstart::StoppingPolicyToString(policy), rtol, result.milliseconds_per_step,
                    result.iterations_per_step, PerOuter(result.iterations_per_outer).c_str(),
                    result.max_violation, result.max_deviation, result.finite ? "" : " NOT FINITE");
        std::fflush(stdout);
      }
    }
  }
}

// One run of the outer-loop study: the direct solver (exact inner solves), so that only the outer
// loop decides the accuracy.
struct ConvergenceResult {
  double max_length_change = 0;  // relative, polyline through the joint points, over all steps
  int unconverged_steps = 0;
  double mean_outer = 0;
  int max_outer = 0;
  double milliseconds_per_step = 0;
  bool finite = true;
};

ConvergenceResult RunConvergence(double young_modulus, int num_segments, double time_step,
                                 const warmstart::OuterLoopOptions& outer, int num_steps,
                                 int num_substeps = 1) {
  const rod::RodModel model = BendingRodModel(num_segments, young_modulus);
  std::string error;
  rod::SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = rod::ProjectionSolverType::kDirect;
  options.solver.outer = outer;
  options.num_substeps = num_substeps;
  auto simulator = rod::RodSimulator::Create(model, options, &error);
  if (simulator == nullptr) throw UsageError(error);
  rod::RodState state = rod::MakeInitialState(model);
  const double rest_length = rod::PolylineLength(rod::RodPolyline(model, state, 0));
  ConvergenceResult result;
  double seconds = 0;
  int steps_run = 0;
  for (int step = 0; step < num_steps && result.finite; ++step, ++steps_run) {
    const Clock::time_point start = Clock::now();
    const rod::StepSummary summary = simulator->Step(&state);
    seconds += std::chrono::duration<double>(Clock::now() - start).count();
    result.finite = summary.finite;
    result.unconverged_steps += summary.has_tolerance && !summary.converged;
    result.mean_outer += summary.num_outer_iterations;
    result.max_outer = std::max(result.max_outer, summary.num_outer_iterations);
    const double length = rod::PolylineLength(rod::RodPolyline(model, state, 0));
    result.max_length_change =
        std::max(result.max_length_change, std::abs(length / rest_length - 1));
  }
  // Per step run: a run that became non-finite stops early (and says so in the table).
  result.mean_outer /= std::max(1, steps_run);
  result.milliseconds_per_step = 1e3 * seconds / std::max(1, steps_run);
  return result;
}

void ConvergenceTables(int num_steps) {
  const warmstart::OuterLoopOptions fixed = rod::FixedOuterIterations(4);
  const warmstart::OuterLoopOptions converged = rod::RodOuterLoopDefaults();
  std::printf("\n### Hard cases: fixed K = 4 against tolerance %g (cap %d), direct solver, %d steps"
              " (paper bending rod, L = 4 m, gravity)\n\n",
              converged.violation_tolerance, converged.max_num_outer_iterations, num_steps);
  std::printf("| E (Pa) | N | h (s) | K = 4: max length change | tolerance: max length change | "
              "unconverged steps | outer it. mean / max | ms / step (K = 4, tolerance) |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  int silent_failures = 0, reported = 0, cases = 0;
  double worst_converged = 0;
  for (double young_modulus : {1e4, 1e6, 1e8, 1e10}) {
    for (int num_segments : {2, 30, 300, 2000}) {
      for (double time_step : {1e-4, 1e-3, 0.02, 0.05}) {
        const ConvergenceResult a =
            RunConvergence(young_modulus, num_segments, time_step, fixed, num_steps);
        const ConvergenceResult b =
            RunConvergence(young_modulus, num_segments, time_step, converged, num_steps);
        ++cases;
        silent_failures += a.max_length_change > 1e-3;
        reported += b.unconverged_steps > 0;
        if (b.unconverged_steps == 0) {
          worst_converged = std::max(worst_converged, b.max_length_change);
        }
        std::printf("| %g | %d | %g | %.2e%s | %.2e%s | %d | %.2f / %d | %.3f, %.3f |\n",
                    young_modulus, num_segments, time_step, a.max_length_change,
                    a.finite ? "" : " (not finite)", b.max_length_change,
                    b.finite ? "" : " (not finite)", b.unconverged_steps, b.mean_outer,
                    b.max_outer, a.milliseconds_per_step, b.milliseconds_per_step);
      }
    }
  }
  std::printf("\n%d cases: K = 4 changes the length by more than 1e-3 in %d (silently); with the "
              "tolerance %d report unconverged steps, and the converged ones change it by at "
              "most %.2e.\n",
              cases, silent_failures, reported, worst_converged);

  std::printf("\n### What the constraint tolerance costs (direct solver, E = 1e5 Pa, h = 0.02 s,"
              " cap 25, %d steps)\n\n", num_steps);
  std::printf("| N | tolerance | outer it. mean / max | ms / step | max length change | "
              "unconverged steps |\n|---|---|---|---|---|---|\n");
  for (int num_segments : {30, 300}) {
    for (double tolerance : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10}) {
      warmstart::OuterLoopOptions outer = converged;
      outer.violation_tolerance = tolerance;
      const ConvergenceResult r = RunConvergence(1e5, num_segments, 0.02, outer, num_steps);
      std::printf("| %d | %g | %.2f / %d | %.3f | %.2e | %d |\n", num_segments, tolerance,
                  r.mean_outer, r.max_outer, r.milliseconds_per_step, r.max_length_change,
                  r.unconverged_steps);
    }
  }

  std::printf("\n### Substeps against outer iterations (direct solver, N = 30, %d steps; outer "
              "iterations summed over a step's substeps)\n\n", num_steps);
  std::printf("| E (Pa) | h (s) | substeps | outer loop | outer it. per step mean / max | ms / step "
              "| max length change | unconverged steps |\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& [young_modulus, time_step] : {std::pair{1e4, 0.05}, std::pair{1e5, 0.02}}) {
    for (int substeps : {1, 2, 4, 8}) {
      for (int k : {1, 2, 4, 0}) {
        const warmstart::OuterLoopOptions outer = k > 0 ? rod::FixedOuterIterations(k) : converged;
        const ConvergenceResult r =
            RunConvergence(young_modulus, 30, time_step, outer, num_steps, substeps);
        std::printf("| %g | %g | %d | %s | %.2f / %d | %.3f | %.2e%s | %s |\n", young_modulus,
                    time_step, substeps,
                    k > 0 ? ("K = " + std::to_string(k)).c_str() : "tolerance 1e-5, cap 25",
                    r.mean_outer, r.max_outer, r.milliseconds_per_step, r.max_length_change,
                    r.finite ? "" : " (not finite)",
                    k > 0 ? "-" : std::to_string(r.unconverged_steps).c_str());
      }
    }
  }
}

// One run of a scene with its options changed by `configure`: wall time and the projection's
// time (assemble, guess, solve) per step, inner and outer iterations per step, unconverged steps
// and solves, and the largest distance of any segment from the reference trajectory.
struct SceneCaseResult {
  std::string solver;
  double milliseconds_per_step = 0;
  double projection_milliseconds_per_step = 0;
  double inner_per_step = 0;
  double outer_per_step = 0;
  int unconverged_steps = 0;
  int unconverged_solves = 0;
  double max_deviation = 0;  // m
  bool finite = true;
  std::vector<std::vector<rod::Vector3>> trajectory;
};

// The stepper of `scene`, over `model` built from it (kept by the caller); a scene or option the
// simulator refuses is a usage error with its message.
std::unique_ptr<rod::SceneStepper> MakeSceneStepper(const rod::Scene& scene,
                                                    rod::RodModel* model) {
  std::string error;
  if (!rod::CheckSimulatorOptions(scene.simulator, &error)) throw UsageError(error);
  if (!rod::BuildSceneModel(scene, model, &error)) throw UsageError(error);
  auto stepper = rod::CreateStepper(scene, *model, rod::StepperExtras(), &error);
  if (stepper == nullptr) throw UsageError(error);
  return stepper;
}

template <typename Configure>
SceneCaseResult RunSceneCase(const rod::Scene& base, int num_steps, const Configure& configure,
                             const std::vector<std::vector<rod::Vector3>>* reference) {
  rod::Scene scene = base;
  configure(&scene);
  rod::RodModel model;
  const auto stepper = MakeSceneStepper(scene, &model);
  rod::RodState state = rod::MakeInitialState(model);
  SceneCaseResult result;
  result.solver = stepper->SolverName();
  double seconds = 0, projection_seconds = 0;
  int steps_run = 0;
  for (int step = 0; step < num_steps && result.finite; ++step, ++steps_run) {
    const Clock::time_point start = Clock::now();
    const rod::StepSummary summary = stepper->Step(&state);
    seconds += std::chrono::duration<double>(Clock::now() - start).count();
    projection_seconds += summary.seconds.assemble + summary.seconds.guess + summary.seconds.solve;
    result.inner_per_step += summary.num_inner_iterations;
    result.outer_per_step += summary.num_outer_iterations;
    result.unconverged_steps += summary.has_tolerance && !summary.converged;
    result.unconverged_solves += summary.num_unconverged_solves + summary.num_failed_solves;
    result.finite = summary.finite;
    result.trajectory.push_back(state.positions);
    if (reference != nullptr && step < static_cast<int>(reference->size())) {
      for (size_t s = 0; s < state.positions.size(); ++s) {
        result.max_deviation =
            std::max(result.max_deviation, (state.positions[s] - (*reference)[step][s]).norm());
      }
    }
  }
  const double n = std::max(1, steps_run);
  result.milliseconds_per_step = 1e3 * seconds / n;
  result.projection_milliseconds_per_step = 1e3 * projection_seconds / n;
  result.inner_per_step /= n;
  result.outer_per_step /= n;
  return result;
}

void SceneTable(const std::string& path, const std::vector<double>& tolerances, int num_steps) {
  rod::Scene scene;
  std::string error;
  if (!rod::LoadSceneFile(path, &scene, &error)) throw UsageError(error);
  const warmstart::InnerStoppingOptions& inner = scene.simulator.solver.inner;
  std::printf("\n### Accuracy against cost: %s, %d steps (outer loop: tolerance %g, cap %d; inner "
              "stopping %s, at most %d iterations per solve)\n\n",
              path.c_str(), num_steps, scene.simulator.solver.outer.violation_tolerance,
              scene.simulator.solver.outer.max_num_outer_iterations,
              warmstart::StoppingPolicyToString(inner.policy), inner.max_num_iterations);
  const SceneCaseResult reference = RunSceneCase(
      scene, num_steps,
      [](rod::Scene* s) {
        s->simulator.solver.type = rod::ProjectionSolverType::kDirect;
        s->simulator.solver.outer.violation_tolerance = 1e-8;
        s->simulator.solver.outer.max_num_outer_iterations = 100;
      },
      nullptr);
  std::printf("| solver | warm start | rtol | inner it. / step | outer it. / step | projection ms / "
              "step | ms / step | unconverged steps (solves) | max error (m) |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
  auto row = [](const std::string& solver, const std::string& warm_start, const std::string& rtol,
                const SceneCaseResult& r) {
    std::printf("| %s | %s | %s | %.1f | %.2f | %.2f | %.2f | %d (%d) | %.2e |%s\n", solver.c_str(),
                warm_start.c_str(), rtol.c_str(), r.inner_per_step, r.outer_per_step,
                r.projection_milliseconds_per_step, r.milliseconds_per_step, r.unconverged_steps,
                r.unconverged_solves, r.max_deviation, r.finite ? "" : " NOT FINITE");
    std::fflush(stdout);
  };
  row(reference.solver + ", outer tolerance 1e-8 (reference)", "-", "-", reference);
  row(reference.solver, "-", "-",
      RunSceneCase(
          scene, num_steps,
          [](rod::Scene* s) { s->simulator.solver.type = rod::ProjectionSolverType::kDirect; },
          &reference.trajectory));
  struct Iterative {
    rod::ProjectionSolverType type;
    warmstart::PreconditionerType preconditioner;
  };
  const std::vector<Iterative> solvers = {
      {rod::ProjectionSolverType::kConjugateGradient, warmstart::PreconditionerType::kJacobi},
      {rod::ProjectionSolverType::kConjugateGradient, warmstart::PreconditionerType::kBlockJacobi},
      {rod::ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kIncompleteCholesky},
      {rod::ProjectionSolverType::kGaussSeidel, warmstart::PreconditionerType::kNone}};
  for (const Iterative& solver : solvers) {
    for (double rtol : tolerances) {
      for (warmstart::WarmStartType warm_start : warmstart::AllWarmStartTypes()) {
        const SceneCaseResult result = RunSceneCase(
            scene, num_steps,
            [&](rod::Scene* s) {
              s->simulator.solver.type = solver.type;
              s->simulator.solver.preconditioner = solver.preconditioner;
              s->simulator.solver.inner.relative_tolerance = rtol;
              s->simulator.warm_start.type = warm_start;
              s->simulator.warm_start.projection_num_vectors = 4;
            },
            &reference.trajectory);
        char rtol_text[16];
        std::snprintf(rtol_text, sizeof(rtol_text), "%.0e", rtol);
        std::string warm_start_name = warmstart::WarmStartTypeToString(warm_start);
        if (warm_start == warmstart::WarmStartType::kProjection) warm_start_name += "(4)";
        row(result.solver, warm_start_name, rtol_text, result);
      }
    }
  }
}

// The deepest segment end point below the ground in `state`, over its segment's radius (0 when
// every end is at or above the ground).
double GroundPenetration(const rod::RodModel& model, const rod::RodState& state,
                         const rod::GroundOptions& ground) {
  double penetration = 0;
  for (int k = 0; k < model.num_segments(); ++k) {
    const rod::Segment& segment = model.segments()[k];
    rod::Vector3 ends[2];
    rod::SegmentEndPoints(segment, state.positions[k], state.orientations[k], &ends[0],
                          &ends[1]);
    for (const rod::Vector3& end : ends) {
      const double depth = ground.height + segment.radius - ground.normal.dot(end);
      penetration = std::max(penetration, depth / segment.radius);
    }
  }
  return penetration;
}

// The hard-case grid of a contact scene: every rod's Young's (and torsion) modulus scaled to E,
// its segment count set to N, the time step h for `duration` seconds of simulated time, with the
// scene's own solver and outer loop (the shipped contact scenes: direct, coupled, tolerance
// 1e-5, cap 25). Per case the peak relative length change of any rod at a step's end, the
// unconverged steps, the deepest ground penetration over the radius (0 without a ground), the
// outer iterations and the wall time per step.
void ContactHardCasesTable(const std::string& path, double duration) {
  rod::Scene base;
  std::string error;
  if (!rod::LoadSceneFile(path, &base, &error)) throw UsageError(error);
  if (!base.HasContacts()) throw UsageError(path + ": the scene has no contacts");
  std::printf("\n### Contact hard cases: %s, %g s of simulated time (solver %s, contact projection "
              "%s, tolerance %g, cap %d)\n\n",
              path.c_str(), duration, rod::ProjectionSolverTypeToString(base.simulator.solver.type),
              rod::ContactProjectionToString(base.simulator.solver.contact_projection),
              base.simulator.solver.outer.violation_tolerance,
              base.simulator.solver.outer.max_num_outer_iterations);
  std::printf("| E (Pa) | N | h (s) | steps | max length change | unconverged steps | ground "
              "penetration / r | outer it. mean / max | ms / step |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  int cases = 0, reported = 0, held = 0;
  double worst_converged = 0;
  for (double young_modulus : {1e4, 1e6, 1e8, 1e10}) {
    for (int num_segments : {10, 50, 200}) {
      for (double time_step : {1e-3, 5e-3, 0.02, 0.05}) {
        rod::Scene scene = base;
        for (rod::RodDescription& rod : scene.rods) {
          const double ratio = rod.torsion_modulus / rod.young_modulus;
          rod.young_modulus = young_modulus;
          rod.torsion_modulus = ratio * young_modulus;
          rod.num_segments = num_segments;
        }
        scene.simulator.time_step_in_seconds = time_step;
        rod::RodModel model;
        const auto stepper = MakeSceneStepper(scene, &model);
        rod::RodState state = rod::MakeInitialState(model);
        // The run's series and totals as rodsim simulate records them; the wall time is the
        // steps' alone, and the ground penetration is this table's.
        rod::SceneRunRecorder recorder(*stepper, state, /*keep_frames=*/false);
        const int num_steps = static_cast<int>(std::ceil(duration / time_step - 1e-9));
        double seconds = 0, penetration = 0;
        for (int step = 0; step < num_steps && recorder.run().finite; ++step) {
          const Clock::time_point start = Clock::now();
          const rod::StepSummary summary = stepper->Step(&state);
          seconds += std::chrono::duration<double>(Clock::now() - start).count();
          recorder.AddStep(summary, *stepper, state, /*record_frame=*/false);
          if (scene.ground) {
            penetration = std::max(penetration, GroundPenetration(model, state, *scene.ground));
          }
        }
        const rod::SceneRun& run = recorder.run();
        const int steps_run = std::max(1, run.num_steps);
        const double length_change = *std::max_element(run.max_relative_length_change.begin(),
                                                       run.max_relative_length_change.end());
        const int unconverged = run.num_unconverged_steps;
        double mean_outer = 0;
        int max_outer = 0;
        for (int outer : run.outer_iterations) {
          mean_outer += outer;
          max_outer = std::max(max_outer, outer);
        }
        const bool finite = run.finite;
        ++cases;
        reported += unconverged > 0;
        held += length_change <= 1e-3;
        if (unconverged == 0) worst_converged = std::max(worst_converged, length_change);
        std::printf("| %g | %d | %g | %d | %.2e%s | %d | %.2e | %.2f / %d | %.2f |\n",
                    young_modulus, num_segments, time_step, num_steps, length_change,
                    finite ? "" : " (not finite)", unconverged, penetration,
                    mean_outer / steps_run, max_outer, 1e3 * seconds / steps_run);
        std::fflush(stdout);
      }
    }
  }
  std::printf("\n%d cases: the length held within 1e-3 in %d; %d report unconverged steps; the "
              "fully converged ones change it by at most %.2e.\n",
              cases, held, reported, worst_converged);
}

}  // namespace

int Sweep(int argc, char** argv) {
  const auto flags = ParseFlags(argc, argv, 2,
                                {"--table", "--segments", "--accuracy-segments", "--steps", "--young",
                                 "--scene", "--tolerances", "--duration"},
                                {});
  auto value = [&](const std::string& name, const std::string& fallback) {
    auto it = flags.find(name);
    return it == flags.end() ? fallback : it->second;
  };
  const std::string table = value("--table", "all");
  if (table != "all" && table != "scaling" && table != "accuracy" && table != "convergence" &&
      table != "scene" && table != "contact_hard_cases") {
    throw UsageError("--table: '" + table +
                     "' is not one of scaling, accuracy, convergence, scene, contact_hard_cases, "
                     "all");
  }
  if (table == "contact_hard_cases") {
    if (flags.find("--scene") == flags.end()) {
      throw UsageError("--table contact_hard_cases needs --scene FILE");
    }
    ContactHardCasesTable(flags.at("--scene"),
                          ParseDouble("--duration", value("--duration", "1"), 1e-3, 100.0));
    return 0;
  }
  if (table == "scene") {
    if (flags.find("--scene") == flags.end()) throw UsageError("--table scene needs --scene FILE");
    std::vector<double> tolerances;
    std::stringstream stream(value("--tolerances", "1e-3,1e-5,1e-7"));
    std::string item;
    while (std::getline(stream, item, ',')) {
      tolerances.push_back(ParseDouble("--tolerances", item, 0.0, 1.0));
    }
    if (tolerances.empty()) throw UsageError("--tolerances: empty list");
    SceneTable(flags.at("--scene"), tolerances, ParseInt("--steps", value("--steps", "30"), 1, 1000000));
    return 0;
  }
  const std::vector<int> segments = ParseList("--segments", value("--segments", "10,30,100,300,1000"));
  const std::vector<int> accuracy_segments =
      ParseList("--accuracy-segments", value("--accuracy-segments", "30,100"));
  const int num_steps = ParseInt("--steps", value("--steps", "50"), 1, 1000000);
  const double young_modulus = ParseDouble("--young", value("--young", "1e5"), 1e-300, 1e300);
  if (table == "all" || table == "scaling") ScalingTable(segments, young_modulus, num_steps);
  if (table == "all" || table == "accuracy") AccuracyTable(accuracy_segments, young_modulus, num_steps);
  if (table == "convergence") ConvergenceTables(num_steps);
  return 0;
}

}  // namespace rodsim
