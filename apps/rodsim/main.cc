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
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rod/rod_learned_warm_start.h"
#include "rod/scene.h"
#include "rod/scene_run.h"
#include "rod/scene_stepper.h"
#include "cli.h"
#include "evaluate.h"
#include "mpi_shards.h"
#include "learning.h"
#include "sweep.h"
#include "svg_plot.h"
#include "view.h"

namespace rodsim {
namespace {

using Json = nlohmann::json;

// The flags of simulate that set a scene option: each checked by the schema that declares the
// key, and listed in the usage with what that schema allows.
struct SceneFlag {
  const char* flag;
  const char* value;
  const char* key;
  const char* help;
};
constexpr SceneFlag kSceneFlags[] = {
    {"--steps", "N", "steps", "number of time steps (overrides \"steps\")"},
    {"--solver", "TYPE", "solver.type", "projection solver"},
    {"--preconditioner", "P", "solver.preconditioner", "of cg and deflated_cg"},
    {"--recycled-dimension", "K", "solver.recycled_dimension",
     "deflated_cg: directions of the recycled space"},
    {"--harvest-directions", "L", "solver.harvest_num_directions",
     "deflated_cg: search directions per solve that refresh the space"},
    {"--max-rate-ratio", "R", "solver.max_rate_ratio",
     "deflated_cg: drop the space when it converges slower than R x plain CG"},
    {"--tolerance", "R", "solver.relative_tolerance", "inner relative tolerance"},
    {"--outer-iterations", "K", "solver.outer_iterations", "outer (Newton-like) iterations per step"},
    {"--constraint-tolerance", "T", "solver.constraint_tolerance",
     "outer tolerance on the scaled residual (0: a fixed count)"},
    {"--line-search", "B", "solver.line_search", "backtrack outer corrections"},
    {"--substeps", "K", "substeps", "substeps per step"},
    {"--max-substeps", "K", "max_substeps",
     "split a step that does not converge, up to K substeps (0: never)"},
    {"--stopping", "POLICY", "solver.stopping", "inner stopping policy"},
    {"--operator", "FORM", "solver.operator", "how S applies itself"},
    {"--contact-projection", "MODE", "solver.contact_projection",
     "ground contacts as a pass or as rows of S"},
    {"--multiplier-warm-start", "WHAT", "solver.multiplier_warm_start",
     "start each step from the previous step's lambda: none, contacts, all"},
    {"--contact-solver", "SOLVER", "solver.contact_solver",
     "coupled contacts: active_set (re-factorise S) or contact_space (projected Gauss-Seidel)"},
    {"--guess", "TYPE", "warm_start.type", "warm start"},
};

std::string Usage() {
  std::string usage = R"(usage:
  rodsim simulate --scene FILE [options]   simulate a scene (docs/scenes.md)
  rodsim sweep [options]                   print the cost/accuracy tables (docs/rod_simulator.md)
  rodsim generate --scenario S --out FILE  simulate Table-1 rods, trees or nets into a data set
  rodsim train --data F --validation F --out MODEL.json   train the learned warm start
  rodsim evaluate --study NAME [options]   the learned guess beside every classical one
  rodsim view --trajectory T.json --out PAGE.html   play runs in 3D in a browser (docs/viewer.md)
  rodsim --help

simulate options:
  --scene FILE          scene JSON (required)
)";
  for (const SceneFlag& f : kSceneFlags) {
    std::string left = std::string("  ") + f.flag + " " + f.value;
    left.resize(std::max<size_t>(left.size() + 1, 24), ' ');
    usage += left + f.help + ": " + rod::SceneOptionAllowed(f.key) + "\n";
  }
  usage += R"(  --model MODEL.json    learned warm start (COPINGNet) for the first outer iteration of each
                        step (the later ones keep the scene's or --guess's warm start); a model
                        that does not load or fit the rod encoding is an error
  --model-fallback      with --model: if the model does not load or fit, warn and run with the
                        scene's warm start (the summary's "model_fallback" says why)
  --combine-with TYPE   with --model: the best guess in the span of the network's and this
                        classical guess (Galerkin; e.g. projection)
  --learned-outer-iterations L  with --model: first (default) or all (the network in every outer
                        iteration; for models trained with --record-outer-iterations all)
  --step-model MODEL.json  the learned whole-step start: each step starts from the model's
                        prediction of its final multipliers (rod_encoding.target
                        step_correction_to_previous, rodsim generate --encoding step_correction)
                        instead of the previous step's, through solver.multiplier_warm_start
                        "all" (set by this flag when the scene has "none") and its merit
                        safeguard; an XPBD linear projection solver, no coupled contacts
  --summary OUT.json    write the run summary
  --trajectory OUT.json write segment centres and orientations per frame
  --frame-every K       keep every K-th step in the trajectory and plot (default: steps/100)
  --plot OUT.svg|png    write a side view of the rods over time (axes in m, ground, time colours)
  --plot-plane P        the plot's projection plane: xy (default) | xz | yz
  --view OUT.html       write the 3D viewer page of this run (rodsim view --help)
  --strict              a step that ends above solver.constraint_tolerance is an error (exit 3)
  --quiet               no progress line

Exit status: 0 on success, 1 on bad input (nothing is written), 3 if the simulation became
non-finite (the outputs are written, with "finite": false) or, with --strict (or the scene key
"strict"), if a step did not converge (the outputs are written, with "converged": false).
)";
  return usage;
}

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

int Simulate(int argc, char** argv) {
  const auto flags = ParseFlags(
      argc, argv, 2,
      [] {
        std::vector<std::string> valued = {"--scene", "--summary", "--trajectory", "--frame-every",
                                           "--plot", "--model", "--combine-with", "--view",
                                           "--plot-plane", "--learned-outer-iterations",
                                           "--step-model"};
        for (const SceneFlag& f : kSceneFlags) valued.push_back(f.flag);
        return valued;
      }(),
      {"--quiet", "--model-fallback", "--strict"});
  auto flag = [&](const std::string& name) -> const std::string* {
    auto it = flags.find(name);
    return it == flags.end() ? nullptr : &it->second;
  };
  if (flag("--scene") == nullptr) throw UsageError("--scene FILE is required");
  rod::Scene scene;
  std::string error;
  if (!rod::LoadSceneFile(*flag("--scene"), &scene, &error)) throw UsageError(error);
  rod::ProjectionSolverOptions& solver = scene.simulator.solver;
  for (const SceneFlag& f : kSceneFlags) {
    if (const std::string* v = flag(f.flag)) {
      if (!rod::SetSceneOption(f.key, *v, f.flag, &scene, &error)) throw UsageError(error);
    }
  }
  if (flag("--strict") != nullptr) scene.strict = true;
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
  if (!rod::CheckSimulatorOptions(scene.simulator, &error)) {
    throw UsageError(scene.source + ": " + error);
  }

  rod::RodModel model;
  if (!rod::BuildSceneModel(scene, &model, &error)) {
    throw UsageError(scene.source + ": " + error);
  }
  // The learned guess: only with an explicit model, which must load and fit; falling back to the
  // scene's guess happens only when asked (--model-fallback), with a warning and in the summary.
  if (flag("--model-fallback") != nullptr && flag("--model") == nullptr) {
    throw UsageError("--model-fallback needs --model");
  }
  if (flag("--combine-with") != nullptr && flag("--model") == nullptr) {
    throw UsageError("--combine-with needs --model and an XPBD projection solver");
  }
  rod::StepperExtras extras;
  if (const std::string* served = flag("--learned-outer-iterations"); served != nullptr) {
    if (flag("--model") == nullptr) throw UsageError("--learned-outer-iterations needs --model");
    if (!rod::ParseOuterIterationSet("--learned-outer-iterations", *served, &extras.served,
                                     &error)) {
      throw UsageError(error);
    }
    if (solver.type == rod::ProjectionSolverType::kCeres) {
      throw UsageError("--learned-outer-iterations needs an XPBD projection solver");
    }
  }
  rod::RodNetwork network;
  std::string model_fallback;  // why --model-fallback was needed, empty if it was not
  if (const std::string* path = flag("--model"); path != nullptr) {
    network = rod::LoadRodNetwork(*path, &error);
    if (network.network == nullptr) {
      if (flag("--model-fallback") == nullptr) throw UsageError("--model: " + error);
      model_fallback = error;
      std::fprintf(stderr, "rodsim: warning: --model: %s; running with the scene's warm start "
                   "instead (--model-fallback)\n", error.c_str());
    } else {
      if (!rod::CheckLearnedModelFits(scene, network, &error) ||
          !rod::CheckNetworkRole(network.encoding, /*step_start=*/false, &error)) {
        throw UsageError("--model: " + *path + ": " + error);
      }
      extras.network = &network;
    }
  }
  rod::RodNetwork step_network;
  if (const std::string* path = flag("--step-model"); path != nullptr) {
    step_network = rod::LoadRodNetwork(*path, &error);
    if (step_network.network == nullptr) throw UsageError("--step-model: " + error);
    if (!rod::CheckNetworkRole(step_network.encoding, /*step_start=*/true, &error)) {
      throw UsageError("--step-model: " + *path + ": " + error);
    }
    // The learned start takes the place of the previous step's multipliers in their start.
    if (solver.multiplier_warm_start == rod::MultiplierWarmStart::kNone) {
      solver.multiplier_warm_start = rod::MultiplierWarmStart::kAll;
    }
    extras.step_network = &step_network;
  }
  if (const std::string* with = flag("--combine-with"); with != nullptr) {
    warmstart::WarmStartType type;
    if (!warmstart::ParseWarmStartType(*with, &type)) {
      throw UsageError("--combine-with: '" + *with +
                       "' is not one of zero, previous, extrapolation, projection");
    }
    if (solver.type == rod::ProjectionSolverType::kCeres) {
      throw UsageError("--combine-with needs --model and an XPBD projection solver");
    }
    if (extras.network != nullptr) extras.combine_with = type;
  }
  std::unique_ptr<rod::SceneStepper> stepper = rod::CreateStepper(scene, model, extras, &error);
  if (stepper == nullptr) throw UsageError(scene.source + ": " + error);

  rod::RodState state = rod::MakeInitialState(model);
  rod::SceneRunOptions run_options;
  run_options.num_steps = scene.num_steps;
  run_options.frame_every = frame_every;
  run_options.keep_frames = flag("--trajectory") != nullptr || flag("--plot") != nullptr ||
                           flag("--view") != nullptr;
  bool progress_shown = false;
  if (flag("--quiet") == nullptr) {
    run_options.progress = [&](int done, int total, double elapsed) {
      std::fprintf(stderr, "\rrodsim: step %d/%d (%.0f%%), %.1f s elapsed, %.1f s left   ", done,
                   total, 100.0 * done / total, elapsed, elapsed / done * (total - done));
      progress_shown = true;
    };
  }
  const rod::SceneRun run = rod::RunScene(*stepper, &state, run_options);
  if (progress_shown) std::fprintf(stderr, "\n");

  const Json summary = rod::SceneRunSummaryJson(scene, *stepper, run, model_fallback);
  if (const std::string* path = flag("--summary")) WriteFile(*path, summary.dump(2) + "\n");
  if (flag("--trajectory") != nullptr || flag("--view") != nullptr) {
    const Json trajectory = rod::SceneRunTrajectoryJson(scene, model, run);
    if (const std::string* path = flag("--trajectory")) WriteFile(*path, trajectory.dump() + "\n");
    if (const std::string* path = flag("--view")) {
      WriteSimulationView(*path, trajectory, summary, scene.source);
    }
  }
  if (const std::string* path = flag("--plot")) {
    // At most ~12 instants in the picture, evenly spaced, as in the paper's Figure 8.
    std::vector<PlotFrame> shown;
    const size_t stride = std::max<size_t>(1, (run.frames.size() + 10) / 11);
    auto plot_frame = [&](const rod::SceneFrame& frame) {
      PlotFrame plot;
      plot.time = frame.state.time;
      for (int r = 0; r < model.num_rods(); ++r) {
        plot.rods.push_back(rod::RodPolyline(model, frame.state, r));
      }
      return plot;
    };
    for (size_t f = 0; f < run.frames.size(); f += stride) shown.push_back(plot_frame(run.frames[f]));
    if (!run.frames.empty() && shown.back().time != run.frames.back().state.time) {
      shown.push_back(plot_frame(run.frames.back()));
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
  // The guess of the linear solves, and where the multipliers start when that is not lambda = 0
  // (solver.multiplier_warm_start; without it "warm start none" read as if nothing started warm).
  std::string multipliers;
  if (extras.step_network != nullptr) {
    multipliers = ", multipliers from the learned step start (" + *flag("--step-model") + ")";
  } else if (solver.multiplier_warm_start != rod::MultiplierWarmStart::kNone) {
    multipliers = std::string(", multipliers from the previous step (") +
                  rod::MultiplierWarmStartToString(solver.multiplier_warm_start) + ")";
  }
  std::printf(
      "%s: %d steps, %s, warm start %s%s, %lld inner iterations, %.3f s, max violation %.3e%s\n",
      scene.source.c_str(), run.num_steps, stepper->SolverName().c_str(),
      stepper->WarmStartName().c_str(), multipliers.c_str(), run.num_inner_iterations,
      run.total_seconds, run.max_constraint_violation, run.finite ? "" : ", NOT FINITE");
  if (!run.Converged()) {
    std::fprintf(stderr,
                 "rodsim: %s: %d of %d steps ended above solver.constraint_tolerance = %g (worst "
                 "residual %.3g at step %d); raise solver.outer_iterations (now %d), add substeps "
                 "(or max_substeps, to split only such steps) or lower time_step\n",
                 scene.strict ? "error" : "warning", run.num_unconverged_steps, run.num_steps,
                 solver.outer.violation_tolerance, run.worst_violation, run.worst_violation_step,
                 solver.outer.max_num_outer_iterations);
  }
  if (run.num_diverged_steps > 0) {
    std::fprintf(stderr,
                 "rodsim: warning: %d of %d steps diverged (scaled residual >= %g, from step %d: "
                 "a constraint off by a segment's length); the outputs are not a solution of the "
                 "scene, lower time_step or raise solver.outer_iterations\n",
                 run.num_diverged_steps, run.num_steps, rod::kDivergedResidual,
                 run.first_diverged_step);
  }
  if (!run.finite) return 3;
  return scene.strict && !run.Converged() ? 3 : 0;
}

}  // namespace
}  // namespace rodsim

namespace {

// " (rank r of K)" under mpiexec with several ranks, where every rank reports its own error.
std::string RankLabel() {
  const rodsim::MpiWorld& world = rodsim::World();
  if (world.size == 1) return "";
  return " (rank " + std::to_string(world.rank) + " of " + std::to_string(world.size) + ")";
}

int RunCommand(int argc, char** argv) {
  try {
    if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" ||
        std::string(argv[1]) == "help") {
      std::fputs(rodsim::Usage().c_str(), argc < 2 ? stderr : stdout);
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
                                           : rodsim::Usage().c_str(),
                   stdout);
        return 0;
      }
    }
    if (rodsim::World().size > 1 && command != "generate" && command != "evaluate") {
      throw rodsim::UsageError("mpiexec -n " + std::to_string(rodsim::World().size) + " rodsim " +
                               command + ": only generate and evaluate run over several ranks");
    }
    if (command == "simulate") return rodsim::Simulate(argc, argv);
    if (command == "sweep") return rodsim::Sweep(argc, argv);
    if (command == "generate") return rodsim::Generate(argc, argv);
    if (command == "train") return rodsim::Train(argc, argv);
    if (command == "evaluate") return rodsim::Evaluate(argc, argv);
    if (command == "view") return rodsim::View(argc, argv);
    throw rodsim::UsageError("unknown command '" + command + "' (see rodsim --help)");
  } catch (const rodsim::UsageError& e) {
    std::fprintf(stderr, "rodsim%s: error: %s\n", RankLabel().c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rodsim%s: error: %s\n", RankLabel().c_str(), e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  rodsim::StartMpiIfLaunched(&argc, &argv);
  const int status = RunCommand(argc, argv);
  rodsim::StopMpi();
  return status;
}
