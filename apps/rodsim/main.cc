// rodsim: runs the XPBD rod simulator on a scene file and writes a summary, a trajectory and a
// side-view picture; `rodsim sweep` prints the measurement tables of docs/rod_simulator.md.
// Thin over the rod library: every check of the input happens before any output is written.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bridge/learned_warm_start.h"
#include "rod/rod_ceres_step.h"
#include "rod/rod_contacts.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_simulator.h"
#include "rod/scene.h"
#include "cli.h"
#include "evaluate.h"
#include "learning.h"
#include "sweep.h"
#include "svg_plot.h"
#include "view.h"

namespace rodsim {
namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage = R"(usage:
  rodsim simulate --scene FILE [options]   simulate a scene (docs/scenes.md)
  rodsim sweep [options]                   print the cost/accuracy tables (docs/rod_simulator.md)
  rodsim generate --scenario S --out FILE  simulate Table-1 trajectories into a data set
  rodsim train --data F --validation F --out MODEL.json   train the learned warm start
  rodsim evaluate --study NAME [options]   the learned guess beside every classical one
  rodsim view --trajectory T.json --out PAGE.html   play runs in 3D in a browser (docs/viewer.md)
  rodsim --help

simulate options:
  --scene FILE          scene JSON (required)
  --steps N             number of time steps (overrides "steps"), N >= 0
  --solver TYPE         cg | gauss_seidel | cholmod | direct | xpbd_gauss_seidel | ceres
  --preconditioner P    none | jacobi | block_jacobi | incomplete_cholesky (cg only)
  --tolerance R         inner relative tolerance, in [0, 1)
  --outer-iterations K  outer (Newton-like) iterations per step, in [1, 1000]
  --stopping POLICY     per_step | per_system | eisenstat_walker
  --operator FORM       assembled | blocks | matrix_free
  --guess TYPE          warm start: zero | previous | extrapolation | projection
  --model MODEL.json    learned warm start (COPINGNet) for the first outer iteration of each
                        step (the later ones keep the scene's or --guess's warm start); a model
                        that does not load or fit the rod encoding is an error
  --model-fallback      with --model: if the model does not load or fit, warn and run with the
                        scene's warm start (the summary's "model_fallback" says why)
  --combine-with TYPE   with --model: the best guess in the span of the network's and this
                        classical guess (Galerkin; e.g. projection)
  --summary OUT.json    write the run summary
  --trajectory OUT.json write segment centres and orientations per frame
  --frame-every K       keep every K-th step in the trajectory and plot (default: steps/100)
  --plot OUT.svg|png    write a side view of the rods over time (axes in m, ground, time colours)
  --plot-plane P        the plot's projection plane: xy (default) | xz | yz
  --view OUT.html       write the 3D viewer page of this run (rodsim view --help)
  --quiet               no progress line

Exit status: 0 on success, 1 on bad input (nothing is written), 3 if the simulation became
non-finite (the outputs are written, with "finite": false).
)";

// The output file must be writable; checked before the run so that bad paths fail early.
void CheckWritable(const std::string& flag, const std::string& path) {
  const std::filesystem::path parent = std::filesystem::absolute(path).parent_path();
  if (!std::filesystem::is_directory(parent)) {
    throw UsageError(flag + ": directory '" + parent.string() + "' does not exist");
  }
}

// Writes via a temporary file and a rename so that a failed write leaves no partial output.
void WriteFile(const std::string& path, const std::string& content) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary);
    out << content;
    if (!out) throw std::runtime_error("cannot write " + path);
  }
  std::filesystem::rename(temporary, path);
}

Json ToJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

// The contact stage split into detection, projection and restitution (totals over the run), with
// the candidate and active-contact counts; null when the scene has no contacts.
Json ContactsJson(const rod::RodContactHandler* contacts) {
  if (contacts == nullptr) return nullptr;
  const rod::ContactStatistics& s = contacts->statistics();
  return {{"seconds", {{"detection", s.total_detection_seconds},
                       {"projection", s.total_projection_seconds},
                       {"restitution", s.total_restitution_seconds}}},
          {"ground_candidates", s.total_ground_candidates},
          {"rod_candidates", s.total_rod_candidates},
          {"active_ground_contacts", s.total_active_ground_contacts},
          {"active_rod_contacts", s.total_active_rod_contacts}};
}

int Simulate(int argc, char** argv) {
  const auto flags = ParseFlags(
      argc, argv, 2,
      {"--scene", "--steps", "--solver", "--preconditioner", "--tolerance", "--outer-iterations",
       "--stopping", "--operator", "--guess", "--summary", "--trajectory", "--frame-every",
       "--plot", "--model", "--combine-with", "--view", "--plot-plane"},
      {"--quiet", "--model-fallback"});
  auto flag = [&](const std::string& name) -> const std::string* {
    auto it = flags.find(name);
    return it == flags.end() ? nullptr : &it->second;
  };
  if (flag("--scene") == nullptr) throw UsageError("--scene FILE is required");
  rod::Scene scene;
  std::string error;
  if (!rod::LoadSceneFile(*flag("--scene"), &scene, &error)) throw UsageError(error);
  rod::ProjectionSolverOptions& solver = scene.simulator.solver;
  if (const std::string* v = flag("--steps")) scene.num_steps = ParseInt("--steps", *v, 0, 100'000'000);
  if (const std::string* v = flag("--solver")) {
    if (!rod::ParseProjectionSolverType(*v, &solver.type)) {
      throw UsageError("--solver: '" + *v +
                       "' is not one of cg, gauss_seidel, cholmod, direct, xpbd_gauss_seidel, ceres");
    }
  }
  if (const std::string* v = flag("--preconditioner")) {
    if (!warmstart::ParsePreconditionerType(*v, &solver.preconditioner)) {
      throw UsageError("--preconditioner: '" + *v +
                       "' is not one of none, jacobi, block_jacobi, incomplete_cholesky");
    }
  }
  if (const std::string* v = flag("--tolerance")) {
    solver.relative_tolerance = ParseDouble("--tolerance", *v, 0, 1);
  }
  if (const std::string* v = flag("--outer-iterations")) {
    solver.max_num_outer_iterations = ParseInt("--outer-iterations", *v, 1, 1000);
  }
  if (const std::string* v = flag("--stopping")) {
    if (!rod::ParseStoppingPolicy(*v, &solver.stopping)) {
      throw UsageError("--stopping: '" + *v + "' is not one of per_step, per_system, eisenstat_walker");
    }
  }
  if (const std::string* v = flag("--operator")) {
    if (!rod::ParseOperatorForm(*v, &solver.operator_form)) {
      throw UsageError("--operator: '" + *v + "' is not one of assembled, blocks, matrix_free");
    }
  }
  if (const std::string* v = flag("--guess")) {
    if (!warmstart::ParseWarmStartType(*v, &scene.simulator.warm_start.type)) {
      throw UsageError("--guess: '" + *v + "' is not one of zero, previous, extrapolation, projection");
    }
  }
  int frame_every = std::max(1, scene.num_steps / 100);
  if (const std::string* v = flag("--frame-every")) {
    frame_every = ParseInt("--frame-every", *v, 1, 100'000'000);
  }
  for (const char* output : {"--summary", "--trajectory", "--plot", "--view"}) {
    if (const std::string* v = flag(output)) CheckWritable(output, *v);
  }
  if (const std::string* v = flag("--plot")) {
    const std::string extension = std::filesystem::path(*v).extension().string();
    if (extension != ".svg" && extension != ".png") {
      throw UsageError("--plot: the file must end in .svg or .png, got '" + *v + "'");
    }
  }
  if (flag("--view") != nullptr) RequireViewer("--view");
  PlotPlane plot_plane = PlotPlane::kXY;
  if (const std::string* v = flag("--plot-plane"); v != nullptr && !ParsePlotPlane(*v, &plot_plane)) {
    throw UsageError("--plot-plane: '" + *v + "' is not one of xy, xz, yz");
  }

  rod::RodModel model;
  if (!rod::RodModel::Build(scene.rods, scene.effects, &model, &error)) {
    throw UsageError(scene.source + ": " + error);
  }
  // The step: XPBD with a projection solver, or (solver type "ceres") the whole step as nonlinear
  // least squares. Both are driven through `advance` and described by the three names below.
  std::function<rod::StepSummary(rod::RodState*)> advance;
  std::string solver_name, warm_start_name;
  std::vector<std::string> effect_names;
  std::unique_ptr<rod::RodSimulator> simulator;
  std::unique_ptr<rod::RodCeresStepper> ceres_stepper;
  std::string model_fallback;  // why --model-fallback was needed, empty if it was not
  if (solver.type == rod::ProjectionSolverType::kCeres) {
    if (scene.HasContacts()) {
      throw UsageError(scene.source + ": solver.type = ceres does not support contacts "
                       "(ground, rod_contacts)");
    }
    if (flag("--model") != nullptr && solver.ceres_start != rod::RodCeresStart::kPredictedCorrection) {
      throw UsageError("--model: with solver type ceres the network's dp is the start "
                       "\"predicted_correction\" only (scene key solver.start)");
    }
    rod::RodCeresStepperOptions ceres;
    ceres.time_step_in_seconds = scene.simulator.time_step_in_seconds;
    ceres.start = solver.ceres_start;
    // The scene reader accepts only names that these parsers know (test in rod_ceres).
    if (!warmstart::ParseTrustRegionStrategy(solver.ceres.trust_region, &ceres.solver.trust_region) ||
        !warmstart::ParseNonlinearLinearSolver(solver.ceres.linear_solver,
                                               &ceres.solver.linear_solver)) {
      throw UsageError(scene.source + ": solver.ceres: unknown trust region or linear solver");
    }
    ceres.solver.max_num_iterations = solver.ceres.max_iterations;
    ceres.solver.function_tolerance = solver.ceres.function_tolerance;
    ceres_stepper = rod::RodCeresStepper::Create(model, ceres, &error);
    if (ceres_stepper == nullptr) throw UsageError(scene.source + ": " + error);
    if (const std::string* path = flag("--model"); path != nullptr) {
      const rod::RodNetwork network = rod::LoadRodNetwork(*path, &error);
      if (network.network == nullptr && flag("--model-fallback") == nullptr) {
        throw UsageError("--model: " + error);
      }
      if (network.network == nullptr) {
        model_fallback = error;
        std::fprintf(stderr, "rodsim: warning: --model: %s; starting from p* instead "
                     "(--model-fallback)\n", error.c_str());
      } else if (network.encoding.target != rod::RodTarget::kMultipliers) {
        // The Ceres step has no first-iteration solutions or b to give such a model.
        throw UsageError("--model: " + *path + " uses the rod encoding " +
                         network.encoding.ToJson().dump() +
                         ", which needs the projection solve's history; the Ceres start needs "
                         "target \"multipliers\" (e.g. models/bending_mse.json)");
      }
      if (network.network != nullptr) {
        auto predictor = std::make_shared<rod::RodCorrectionNetwork>(network);
        ceres_stepper->set_correction_predictor(
            [predictor](const rod::RodModel& m, const rod::RodState& predicted,
                        std::vector<rod::Vector6>* dp) { return predictor->Predict(m, predicted, dp); });
      }
    }
    advance = [&](rod::RodState* state) {
      const rod::RodCeresStepSummary ceres_summary = ceres_stepper->Step(state);
      rod::StepSummary summary;
      summary.num_outer_iterations = 1;
      summary.num_inner_iterations = std::max(0, ceres_summary.solve.num_iterations);
      summary.inner_iterations_per_outer = {summary.num_inner_iterations};
      if (!ceres_summary.solve.IsConverged()) ++summary.num_unconverged_solves;
      if (!ceres_summary.solve.IsSolutionUsable()) ++summary.num_failed_solves;
      summary.max_stretch_violation = ceres_summary.max_stretch_violation;
      // The Ceres step has no multipliers: its bend-twist rows are elastic energy, not a
      // constraint, so the violation reported is that of the zero-stretch rows.
      summary.max_constraint_violation = ceres_summary.max_stretch_violation;
      summary.finite = ceres_summary.finite;
      summary.seconds = ceres_summary.seconds;
      return summary;
    };
    solver_name = std::string("ceres(") + warmstart::TrustRegionStrategyToString(ceres.solver.trust_region) +
                  "," + warmstart::NonlinearLinearSolverToString(ceres.solver.linear_solver) + ")";
    warm_start_name = rod::RodCeresStartToString(ceres.start);
    effect_names = model.EffectNames();
  } else {
    simulator = rod::RodSimulator::Create(model, scene.simulator, &error);
    if (simulator == nullptr) throw UsageError(scene.source + ": " + error);
  }
  // Contacts run only when the scene asks for them: no handler, no collision work.
  std::unique_ptr<rod::RodContactHandler> contacts;
  if (scene.HasContacts() && simulator != nullptr) {
    contacts = rod::RodContactHandler::Create(scene.ground, scene.rod_contacts, &error);
    if (contacts == nullptr) throw UsageError(scene.source + ": " + error);
    simulator->set_contact_handler(contacts.get());
  }
  // The learned guess: only with an explicit model, which must load and fit; falling back to the
  // scene's guess happens only when asked (--model-fallback), with a warning and in the summary.
  if (flag("--model-fallback") != nullptr && flag("--model") == nullptr) {
    throw UsageError("--model-fallback needs --model");
  }
  if (flag("--combine-with") != nullptr && (flag("--model") == nullptr || simulator == nullptr)) {
    throw UsageError("--combine-with needs --model and an XPBD projection solver");
  }
  std::unique_ptr<rod::RodLearnedWarmStart> learned;
  rod::RodNetwork network;
  if (const std::string* path = flag("--model"); path != nullptr && simulator != nullptr) {
    network = rod::LoadRodNetwork(*path, &error);
    if (network.network == nullptr) {
      if (flag("--model-fallback") == nullptr) throw UsageError("--model: " + error);
      model_fallback = error;
      std::fprintf(stderr, "rodsim: warning: --model: %s; running with the scene's warm start "
                   "instead (--model-fallback)\n", error.c_str());
    }
  }
  if (network.network != nullptr) {
    learned = std::make_unique<rod::RodLearnedWarmStart>(network);
    learned->set_safeguard_options(scene.simulator.warm_start.safeguard);
    // The network serves the first outer iteration; the scene's guess serves the others.
    if (!learned->SetLaterSlots(scene.simulator.warm_start, &error)) {
      throw UsageError(scene.source + ": warm_start: " + error);
    }
    if (const std::string* with = flag("--combine-with"); with != nullptr) {
      warmstart::ClassicalWarmStartOptions classical = scene.simulator.warm_start;
      if (!warmstart::ParseWarmStartType(*with, &classical.type)) {
        throw UsageError("--combine-with: '" + *with +
                         "' is not one of zero, previous, extrapolation, projection");
      }
      if (!learned->CombineWithClassical(classical, &error)) {
        throw UsageError("--combine-with: " + error);
      }
    }
    simulator->set_warm_start(learned.get());
  }
  if (simulator != nullptr) {
    advance = [&](rod::RodState* state) { return simulator->Step(state); };
    solver_name = simulator->SolverName();
    warm_start_name = simulator->WarmStartName();
    effect_names = simulator->EffectNames();
  }
  rod::RodState state = rod::MakeInitialState(model);
  const bool quiet = flag("--quiet") != nullptr;

  // Trajectory frames (centres and orientations) and plot frames (joint-point polylines).
  Json frames = Json::array();
  std::vector<PlotFrame> plot_frames;
  std::vector<double> rest_lengths(model.num_rods());
  for (int r = 0; r < model.num_rods(); ++r) {
    rest_lengths[r] = rod::PolylineLength(rod::RodPolyline(model, state, r));
  }
  std::vector<double> max_length_change(model.num_rods(), 0.0);
  auto record = [&]() {
    Json positions = Json::array(), orientations = Json::array();
    PlotFrame plot;
    plot.time = state.time;
    for (int r = 0; r < model.num_rods(); ++r) {
      const rod::RodRange& range = model.rods()[r];
      Json rod_positions = Json::array(), rod_orientations = Json::array();
      for (int s = range.first_segment; s < range.first_segment + range.num_segments; ++s) {
        rod_positions.push_back(ToJson(state.positions[s]));
        const rod::Quaternion& q = state.orientations[s];
        rod_orientations.push_back(Json::array({q.w(), q.x(), q.y(), q.z()}));
      }
      positions.push_back(rod_positions);
      orientations.push_back(rod_orientations);
      plot.rods.push_back(rod::RodPolyline(model, state, r));
    }
    Json frame = {{"time", state.time}, {"positions", positions}, {"orientations", orientations}};
    if (contacts != nullptr) {
      // Active contacts of the step that ended here, as global segment indices (-1: the ground).
      Json active = Json::array();
      for (const auto& [a, b] : contacts->ActiveContacts()) active.push_back(Json::array({a, b}));
      frame["contacts"] = active;
    }
    frames.push_back(std::move(frame));
    plot_frames.push_back(std::move(plot));
  };
  const bool keep_frames = flag("--trajectory") != nullptr || flag("--plot") != nullptr ||
                           flag("--view") != nullptr;
  if (keep_frames) record();

  rod::StageSeconds seconds;
  std::vector<int> iterations_per_step, outer_per_step, active_contacts_per_step;
  std::vector<double> violation_per_step, stretch_per_step;
  std::map<std::string, std::vector<double>> stage_seconds_per_step;
  long long total_iterations = 0;
  int unconverged = 0, failed = 0;
  double max_violation = 0, max_stretch = 0;
  bool finite = true;
  const Clock::time_point start = Clock::now();
  Clock::time_point last_progress = start;
  bool progress_shown = false;
  for (int step = 0; step < scene.num_steps; ++step) {
    const rod::StepSummary summary = advance(&state);
    seconds.Add(summary.seconds);
    iterations_per_step.push_back(summary.num_inner_iterations);
    outer_per_step.push_back(summary.num_outer_iterations);
    violation_per_step.push_back(summary.max_constraint_violation);
    stretch_per_step.push_back(summary.max_stretch_violation);
    for (const auto& [name, value] :
         {std::pair<const char*, double>{"predict", summary.seconds.predict},
          {"guess", summary.seconds.guess}, {"assemble", summary.seconds.assemble},
          {"solve", summary.seconds.solve}, {"contacts", summary.seconds.contacts},
          {"velocity", summary.seconds.velocity}, {"measure", summary.seconds.measure}}) {
      stage_seconds_per_step[name].push_back(value);
    }
    if (contacts != nullptr) {
      active_contacts_per_step.push_back(static_cast<int>(contacts->ActiveContacts().size()));
    }
    total_iterations += summary.num_inner_iterations;
    unconverged += summary.num_unconverged_solves;
    failed += summary.num_failed_solves;
    max_violation = std::max(max_violation, summary.max_constraint_violation);
    max_stretch = std::max(max_stretch, summary.max_stretch_violation);
    for (int r = 0; r < model.num_rods(); ++r) {
      const double length = rod::PolylineLength(rod::RodPolyline(model, state, r));
      max_length_change[r] = std::max(max_length_change[r], std::abs(length / rest_lengths[r] - 1));
    }
    if (!summary.finite) {
      finite = false;
      if (keep_frames) record();
      break;
    }
    if (keep_frames && ((step + 1) % frame_every == 0 || step + 1 == scene.num_steps)) record();
    const Clock::time_point now = Clock::now();
    if (!quiet && std::chrono::duration<double>(now - last_progress).count() > 0.5) {
      const double elapsed = std::chrono::duration<double>(now - start).count();
      std::fprintf(stderr, "\rrodsim: step %d/%d (%.0f%%), %.1f s elapsed, %.1f s left   ",
                   step + 1, scene.num_steps, 100.0 * (step + 1) / scene.num_steps, elapsed,
                   elapsed / (step + 1) * (scene.num_steps - step - 1));
      last_progress = now;
      progress_shown = true;
    }
  }
  const double total_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (progress_shown) std::fprintf(stderr, "\n");

  Json summary = {
      {"scene", scene.source},
      {"steps", static_cast<int>(iterations_per_step.size())},
      {"time_step", scene.simulator.time_step_in_seconds},
      {"solver", solver_name},
      {"solver_type", rod::ProjectionSolverTypeToString(solver.type)},
      {"relative_tolerance", solver.relative_tolerance},
      {"stopping", rod::StoppingPolicyToString(solver.stopping)},
      {"operator", rod::OperatorFormToString(solver.operator_form)},
      {"warm_start", warm_start_name},
      {"model_fallback", model_fallback.empty() ? Json(nullptr) : Json(model_fallback)},
      {"effects", effect_names},
      {"finite", finite},
      {"num_rods", model.num_rods()},
      {"num_segments", model.num_segments()},
      {"num_joints", model.num_joints()},
      {"iterations", {{"total", total_iterations}, {"per_step", iterations_per_step}}},
      {"outer_iterations", {{"max_per_step", solver.max_num_outer_iterations},
                            {"per_step", outer_per_step}}},
      {"unconverged_solves", unconverged},
      {"failed_solves", failed},
      {"seconds", {{"total", total_seconds},
                   {"predict", seconds.predict},
                   {"guess", seconds.guess},
                   {"assemble", seconds.assemble},
                   {"solve", seconds.solve},
                   {"contacts", seconds.contacts},
                   {"velocity", seconds.velocity},
                   {"measure", seconds.measure}}},
      {"contacts", ContactsJson(contacts.get())},
      {"max_constraint_violation", max_violation},
      {"max_stretch_violation", max_stretch},
      {"max_relative_length_change", max_length_change},
      // One entry per step: what each step cost and how accurate it ended.
      {"series", {{"inner_iterations", iterations_per_step},
                  {"outer_iterations", outer_per_step},
                  {"max_constraint_violation", violation_per_step},
                  {"max_stretch_violation", stretch_per_step},
                  {"seconds", stage_seconds_per_step},
                  {"active_contacts", contacts != nullptr ? Json(active_contacts_per_step)
                                                          : Json(nullptr)}}},
  };
  if (const std::string* path = flag("--summary")) WriteFile(*path, summary.dump(2) + "\n");
  if (flag("--trajectory") != nullptr || flag("--view") != nullptr) {
    Json rods = Json::array();
    for (int r = 0; r < model.num_rods(); ++r) {
      const rod::RodRange& range = model.rods()[r];
      Json fixed = Json::array();
      for (int s = 0; s < range.num_segments; ++s) {
        if (model.segments()[range.first_segment + s].fixed) fixed.push_back(s);
      }
      rods.push_back({{"segments", range.num_segments},
                      {"first_segment", range.first_segment},
                      {"radius", range.radius},
                      {"length", range.rest_length},
                      {"fixed_segments", fixed}});
    }
    Json trajectory = {
        {"time_step", scene.simulator.time_step_in_seconds}, {"rods", rods}, {"frames", frames}};
    if (scene.ground) {
      trajectory["ground"] = {{"height", scene.ground->height},
                              {"normal", ToJson(scene.ground->normal.normalized())}};
    }
    if (const std::string* path = flag("--trajectory")) WriteFile(*path, trajectory.dump() + "\n");
    if (const std::string* path = flag("--view")) WriteSimulationView(*path, trajectory, summary, scene.source);
  }
  if (const std::string* path = flag("--plot")) {
    // At most ~12 instants in the picture, evenly spaced, as in the paper's Figure 8.
    std::vector<PlotFrame> shown;
    const size_t stride = std::max<size_t>(1, (plot_frames.size() + 10) / 11);
    for (size_t f = 0; f < plot_frames.size(); f += stride) shown.push_back(plot_frames[f]);
    if (!plot_frames.empty() && shown.back().time != plot_frames.back().time) {
      shown.push_back(plot_frames.back());
    }
    SideViewOptions plot_options;
    plot_options.title = std::filesystem::path(scene.source).filename().string();
    plot_options.plane = plot_plane;
    if (scene.ground) {
      plot_options.has_ground = true;
      plot_options.ground_height = scene.ground->height;
      plot_options.ground_normal = scene.ground->normal.normalized();
    }
    if (std::filesystem::path(*path).extension() == ".png") {
      WriteFile(*path, RenderSideViewPng(shown, plot_options));
    } else {
      WriteFile(*path, RenderSideViewSvg(shown, plot_options));
    }
  }
  std::printf("%s: %d steps, %s, warm start %s, %lld inner iterations, %.3f s, max violation %.3e%s\n",
              scene.source.c_str(), static_cast<int>(iterations_per_step.size()),
              solver_name.c_str(), warm_start_name.c_str(), total_iterations,
              total_seconds, max_violation, finite ? "" : ", NOT FINITE");
  return finite ? 0 : 3;
}

}  // namespace
}  // namespace rodsim

int main(int argc, char** argv) {
  try {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" ||
        std::string(argv[1]) == "help") {
      std::fputs(rodsim::kUsage, argc < 2 ? stderr : stdout);
      return argc < 2 ? 1 : 0;
    }
    const std::string command = argv[1];
    for (int i = 2; i < argc; ++i) {
      if (std::string(argv[i]) == "--help") {
        std::fputs(command == "sweep"      ? rodsim::kSweepUsage
                   : command == "generate" ? rodsim::kGenerateUsage
                   : command == "train"    ? rodsim::kTrainUsage
                   : command == "evaluate" ? rodsim::kEvaluateUsage
                   : command == "view"     ? rodsim::kViewUsage
                                           : rodsim::kUsage,
                   stdout);
        return 0;
      }
    }
    if (command == "simulate") return rodsim::Simulate(argc, argv);
    if (command == "sweep") return rodsim::Sweep(argc, argv);
    if (command == "generate") return rodsim::Generate(argc, argv);
    if (command == "train") return rodsim::Train(argc, argv);
    if (command == "evaluate") return rodsim::Evaluate(argc, argv);
    if (command == "view") return rodsim::View(argc, argv);
    throw rodsim::UsageError("unknown command '" + command + "' (see rodsim --help)");
  } catch (const rodsim::UsageError& e) {
    std::fprintf(stderr, "rodsim: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rodsim: error: %s\n", e.what());
    return 1;
  }
}
