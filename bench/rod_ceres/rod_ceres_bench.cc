// Iterations and time per step of the Ceres rod step from each start (p*, previous solution,
// extrapolation, previous correction) on the paper's bending rod (N = 30) and helix (N = 60),
// beside the XPBD step with the direct and the Jacobi-CG projection solvers. Prints a table
// (docs/ceres.md). Usage: rod_ceres_bench [num_steps (default 100)]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "rod/rod_ceres_step.h"
#include "rod/rod_simulator.h"

namespace {

using rod::RodCeresStart;
using Clock = std::chrono::steady_clock;

struct Scene {
  std::string name;
  rod::RodDescription rod;
  int xpbd_outer_iterations;  // as in scenes/*.json
};

std::vector<Scene> PaperScenes() {
  rod::RodDescription bending;  // scenes/bending_rod.json
  bending.num_segments = 30;
  bending.length = 4.0;
  bending.radius = 0.05;
  bending.young_modulus = 1e5;
  bending.torsion_modulus = 3.8e4;
  rod::RodDescription helix;  // scenes/helix.json
  helix.shape = rod::RodShape::kHelix;
  helix.num_segments = 60;
  helix.helix_radius = 0.5;
  helix.helix_height = 0.5;
  helix.windings = 2.5;
  helix.radius = 0.05;
  helix.young_modulus = 2.6e5;
  helix.torsion_modulus = 1e5;
  return {{"bending_rod N=30", bending, 4}, {"helix N=60", helix, 8}};
}

struct Row {
  std::string method;
  double iterations_per_step = 0;  // trust-region iterations (Ceres) or inner iterations (XPBD)
  double outer_per_step = 0;       // XPBD outer iterations; 0 for Ceres
  double milliseconds_per_step = 0;
  double max_stretch_violation = 0;  // m
  double tip_difference = 0;  // m, |tip - tip of the converged XPBD reference| at the end
  double tip_difference_ceres = 0;  // m, |tip - tip of the converged Ceres reference| at the end
  int not_converged = 0;
};

rod::Vector3 Tip(const rod::RodState& state) { return state.positions.back(); }

rod::RodState RunXpbd(const rod::RodModel& model, const rod::SimulatorOptions& options,
                      int num_steps, Row* row) {
  std::string error;
  auto simulator = rod::RodSimulator::Create(model, options, &error);
  if (simulator == nullptr) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  rod::RodState state = rod::MakeInitialState(model);
  double seconds = 0;
  long inner = 0, outer = 0;
  for (int step = 0; step < num_steps; ++step) {
    const auto start = Clock::now();
    const rod::StepSummary summary = simulator->Step(&state);
    seconds += std::chrono::duration<double>(Clock::now() - start).count();
    inner += summary.num_inner_iterations;
    outer += summary.num_outer_iterations;
    row->max_stretch_violation = std::max(row->max_stretch_violation, summary.max_stretch_violation);
    row->not_converged += summary.num_unconverged_solves > 0 ? 1 : 0;
  }
  row->iterations_per_step = static_cast<double>(inner) / num_steps;
  row->outer_per_step = static_cast<double>(outer) / num_steps;
  row->milliseconds_per_step = 1e3 * seconds / num_steps;
  return state;
}

rod::RodState RunCeres(const rod::RodModel& model, RodCeresStart start, int num_steps, Row* row,
                       int max_num_iterations = 50, double tolerance = 1e-10) {
  rod::RodCeresStepperOptions options;
  options.start = start;
  options.solver.max_num_iterations = max_num_iterations;
  options.solver.function_tolerance = tolerance;
  options.solver.parameter_tolerance = tolerance;
  std::string error;
  auto stepper = rod::RodCeresStepper::Create(model, options, &error);
  if (stepper == nullptr) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  rod::RodState state = rod::MakeInitialState(model);
  double seconds = 0;
  long iterations = 0;
  for (int step = 0; step < num_steps; ++step) {
    const auto begin = Clock::now();
    const rod::RodCeresStepSummary summary = stepper->StepCeres(&state);
    seconds += std::chrono::duration<double>(Clock::now() - begin).count();
    iterations += summary.solve.num_iterations;
    row->max_stretch_violation = std::max(row->max_stretch_violation, summary.max_stretch_violation);
    row->not_converged += summary.solve.IsConverged() ? 0 : 1;
  }
  row->iterations_per_step = static_cast<double>(iterations) / num_steps;
  row->milliseconds_per_step = 1e3 * seconds / num_steps;
  return state;
}

}  // namespace

int main(int argc, char** argv) {
  const int num_steps = argc > 1 ? std::atoi(argv[1]) : 100;
  if (num_steps < 1) {
    std::fprintf(stderr, "usage: rod_ceres_bench [num_steps >= 1]\n");
    return 1;
  }
  const double h = 0.02;
  std::printf("%d steps, h = %.3f s, gravity -9.81 m/s^2; per step: mean iterations (Ceres: "
              "trust-region steps; XPBD: inner iterations summed over outer ones), mean time\n",
              num_steps, h);
  for (const Scene& scene : PaperScenes()) {
    rod::SceneEffects effects;
    effects.gravity = rod::Vector3(0, -9.81, 0);
    rod::RodModel model;
    std::string error;
    if (!rod::RodModel::Build({scene.rod}, effects, &model, &error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 1;
    }
    // The reference: XPBD with the direct solver, up to 20 outer iterations to 1e-10.
    rod::SimulatorOptions reference_options;
    reference_options.time_step_in_seconds = h;
    reference_options.solver.type = rod::ProjectionSolverType::kDirect;
    reference_options.solver.outer.max_num_outer_iterations = 20;
    reference_options.solver.outer.violation_tolerance = 1e-10;
    Row reference_row;
    const rod::RodState reference = RunXpbd(model, reference_options, num_steps, &reference_row);
    reference_row.method = "xpbd direct, <=20 outer to 1e-10 (ref)";

    // The Ceres reference: converged to 1e-14 (up to 500 iterations) from p*.
    Row ceres_reference_row;
    const rod::RodState ceres_reference = RunCeres(model, RodCeresStart::kInertialPrediction,
                                                   num_steps, &ceres_reference_row, 500, 1e-14);
    ceres_reference_row.method = "ceres lm sparse, p*, tol 1e-14 (ceres ref)";
    ceres_reference_row.tip_difference = (Tip(ceres_reference) - Tip(reference)).norm();
    auto tip_to_ceres = [&](const rod::RodState& state) {
      return (Tip(state) - Tip(ceres_reference)).norm();
    };
    reference_row.tip_difference_ceres = tip_to_ceres(reference);
    std::vector<Row> rows = {reference_row};
    for (const bool direct : {true, false}) {
      rod::SimulatorOptions options;
      options.time_step_in_seconds = h;
      options.solver.type =
          direct ? rod::ProjectionSolverType::kDirect : rod::ProjectionSolverType::kConjugateGradient;
      options.solver.outer.max_num_outer_iterations = scene.xpbd_outer_iterations;
      Row row;
      row.method = std::string(direct ? "xpbd direct, " : "xpbd jacobi-cg 1e-6, ") +
                   std::to_string(scene.xpbd_outer_iterations) + " outer";
      const rod::RodState state = RunXpbd(model, options, num_steps, &row);
      row.tip_difference = (Tip(state) - Tip(reference)).norm();
      row.tip_difference_ceres = tip_to_ceres(state);
      rows.push_back(row);
    }
    for (RodCeresStart start :
         {RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousSolution,
          RodCeresStart::kExtrapolation, RodCeresStart::kPreviousCorrection}) {
      Row row;
      row.method = std::string("ceres lm sparse, start ") + rod::RodCeresStartToString(start);
      const rod::RodState state = RunCeres(model, start, num_steps, &row);
      row.tip_difference = (Tip(state) - Tip(reference)).norm();
      row.tip_difference_ceres = tip_to_ceres(state);
      rows.push_back(row);
    }
    rows.push_back(ceres_reference_row);
    // Truncated solves: a fixed small budget, the way XPBD runs a fixed number of outer iterations.
    for (const int budget : {2, 4}) {
      for (RodCeresStart start :
           {RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousCorrection}) {
        Row row;
        row.method = std::string("ceres lm sparse, ") + rod::RodCeresStartToString(start) +
                     ", max " + std::to_string(budget) + " it";
        const rod::RodState state = RunCeres(model, start, num_steps, &row, budget);
        row.tip_difference = (Tip(state) - Tip(reference)).norm();
        row.tip_difference_ceres = tip_to_ceres(state);
        rows.push_back(row);
      }
    }
    std::printf("\n%s\n", scene.name.c_str());
    std::printf("| %-46s | %9s | %5s | %7s | %11s | %11s | %11s | %6s |\n", "method",
                "iter/step", "outer", "ms/step", "max stretch", "tip-xpbdref", "tip-ceresref",
                "unconv");
    std::printf("|%s|%s|%s|%s|%s|%s|%s|%s|\n", std::string(48, '-').c_str(),
                std::string(11, '-').c_str(), std::string(7, '-').c_str(),
                std::string(9, '-').c_str(), std::string(13, '-').c_str(),
                std::string(13, '-').c_str(), std::string(14, '-').c_str(),
                std::string(8, '-').c_str());
    for (const Row& row : rows) {
      std::printf("| %-46s | %9.1f | %5.1f | %7.3f | %11.2e | %11.2e | %12.2e | %6d |\n",
                  row.method.c_str(), row.iterations_per_step, row.outer_per_step,
                  row.milliseconds_per_step, row.max_stretch_violation, row.tip_difference,
                  row.tip_difference_ceres, row.not_converged);
    }
  }
  return 0;
}
