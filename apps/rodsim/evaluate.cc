// rodsim evaluate: runs the rod simulator with every guess (zero, previous, extrapolation,
// projection, learned models) on held-out Table-1 scenes, scene files and the paper's studies, and
// prints Markdown tables. Times are per step and include the guess (inference, encoding) wherever
// a speed-up is reported; the guess's initial error is measured in a separate pass so that the
// measurement never enters a timing.
#include "evaluate.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "assembly_samples.h"
#include "cli.h"
#include "mpi_shards.h"
#include "rod/block_tridiagonal_solver.h"
#include "rod/projection_system.h"
#include "rod/tree_ldlt_solver.h"
#include "rod/rod_dataset.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_simulator.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/classical_warm_starts.h"

namespace rodsim {

const char* const kEvaluateUsage = R"(usage: rodsim evaluate --study NAME [options]
Studies (each prints a Markdown table; docs/learned_warm_start.md shows them with their commands):
  heldout         Table-1 scenes not seen in training (--scenario, --scenes K, --seed S): CG
                  iterations and projection time per step of every guess, relative to zero
  scene           one scene file (--scene FILE) with every guess
  discretization  the paper's Figure 5: N from --segments against inference / CG time, the
                  iteration ratio and the net speed-ups of the projection and of the step
  temporal        the paper's Figure 6: iterations per step over --steps (default 1000), in
                  windows; --csv FILE writes every step
  stability       the paper's Figure 7: relative rod length over --steps (default 1000) with the
                  learned guess + CG and with the network replacing the solver (guess_only)
  architecture    the paper's Figure 4: every model of --models on held-out scenes: iteration
                  ratio and inference time against blocks, layers and width
  pareto          what accuracy costs in time: CG at tolerances 1e-1..1e-8 and Gauss-Seidel at
                  budgets 1..32, each with every guess: time per step against the constraint
                  violation and the deviation from the direct solver's trajectory; --csv FILE
  assemblies      rod assemblies: --scenes K held-out trees or nets (--scenario tree|net, the
                  ranges of rodsim generate --scenario tree|net, --seed S) or the scene
                  --scene FILE (a tree or a net), 4 outer iterations: CG with every
                  --preconditioners entry and every guess (classical, the recycled Krylov space
                  of deflated CG alone and with projection(4), the learned models alone and with
                  the recycled space) against the exact solver "direct" picks (tree LDL^T, or
                  the block Cholesky with loops); iterations and times per step with the guess
                  (inference) counted
Options:
  --models LIST        comma-separated model files (learned guesses; default models/bending.json)
  --scenario S         bending_rod | helix (default bending_rod); assemblies: tree | net
                       (default tree)
  --scene FILE         scene file (study scene)
  --scenes K           held-out scenes (default 20)      --seed S  their seed (default 3)
  --steps N            steps per run (default 50; temporal and stability 1000)
  --segments LIST      N values (discretization; default 10,20,30,55,80,110,165 for bending_rod,
                       45,75,105,150,210,315 for helix)
  --tolerances LIST    CG relative tolerances (default 1e-6,1e-3)
  --stopping LIST      stopping policies (default per_step,per_system)
  --csv FILE           per-step series (temporal, stability) or the points (pareto)
  --preconditioners L  assemblies: jacobi,block_jacobi (default both)
  --learned-outer-iterations L  heldout, scene: first (default; the network in the first outer
                       iteration, classical guesses in the later ones: three rows per model)
                       and / or all (the network in every outer iteration, each slot's base its
                       own projection(4) history, the same safeguard: one row per model)
  --multiplier-warm-start all  heldout, scene: also the classical whole-step start
                       (solver.multiplier_warm_start all: each step starts from the previous
                       step's final multipliers, kept if it lowers the merit), with zero and
                       with projection(4) in every outer iteration
  --step-models LIST   heldout, scene: models that predict the step's final multipliers
                       (rod_encoding.target step_correction_to_previous, rodsim generate
                       --encoding step_correction): each step starts from the prediction through
                       the same start and safeguard, with zero and with projection(4) in every
                       outer iteration (two rows per model; the start's time, inference
                       included, is guess time)
  --step-oracle        heldout, scene: also the whole-step start's bound: each step starts from
                       the final multipliers of the same step taken by the direct solver (as if
                       a network predicted them exactly; its time, a whole step, means nothing)
  --tolerance-reference L  with the whole-step rows: warm (default: per_step's rtol relative to
                       the first outer iteration's b at the step's start, which a good start
                       makes small) and / or cold (relative to b at the prediction with
                       lambda = 0, the cold step's: every start solved to a cold step's
                       accuracy); a row per reference
)";

namespace {

using Clock = std::chrono::steady_clock;

// One guess under evaluation: a classical warm start or a learned model.
struct Guess {
  std::string label;
  warmstart::WarmStartType classical = warmstart::WarmStartType::kZero;
  const rod::RodNetwork* learned = nullptr;
  bool energy_optimal_scaling = false;
  bool with_projection = false;  // learned: Galerkin combination with projection(4)
  /// learned: the guess of the outer iterations after the first (the network serves the first).
  warmstart::WarmStartType later = warmstart::WarmStartType::kZero;
  /// Solve with deflated CG (a recycled Krylov space kept across solves) instead of plain CG.
  bool deflated = false;
  /// learned: the outer iterations the network serves (kAll: every one; `later` unused).
  rod::OuterIterationSet served = rod::OuterIterationSet::kFirst;
  /// Where each step's multipliers start (kAll: the previous step's final ones, the classical
  /// whole-step start) and, with step_start, the learned whole-step start in their place.
  rod::MultiplierWarmStart multipliers = rod::MultiplierWarmStart::kNone;
  const rod::RodNetwork* step_start = nullptr;
  /// With a multiplier start: the inner targets measured from the cold start's b
  /// (RodSimulator::set_tolerance_from_cold_start).
  bool cold_tolerance = false;
  /// With a multiplier start: the exact step's final multipliers as the start (OracleStepStart).
  bool step_oracle = false;
};

struct RunStats {
  int steps = 0;
  double iterations = 0;        // inner iterations per step
  double first_iterations = 0;  // of the first outer iteration, per step
  double guess_ms = 0;          // per step (learned: encode + inference + decode + safeguard)
  double solve_ms = 0;
  double step_ms = 0;
  double inference_ms = 0;      // learned only
  double outer_iterations = 0;  // per step
  double kept_starts = 0;       // per step: steps that started from recalled or predicted lambda
  double undone_starts = 0;     // per step: such starts the merit safeguard undid
  int unconverged = 0;
  bool finite = true;
  std::vector<int> iterations_per_step;
  std::vector<double> length_ratio_per_step;  // rod 0 length / rest length
  std::vector<std::vector<rod::Vector3>> trajectory;  // segment positions after each step
  double max_violation = 0;  // max over steps of max |C + alpha_tilde lambda|
  double max_deviation = 0;  // m, from the reference trajectory (if given)
  // Diagnostics of the first outer iteration's guess (median over steps, mean over scenes;
  // separate pass).
  double relative_energy_error = 0;    // e' S e / x*' S x*
  double relative_residual = 0;        // ||b - S x0|| / ||b||
  double stretch_relative_error = 0;   // ||e|| / ||x*|| over the stretch rows
  double rotation_relative_error = 0;  // over the bend-twist rows
  double projection_ms() const { return guess_ms + solve_ms; }
};

// Wraps the step's warm start and measures its guess of the first outer iteration against the
// exact solution of the same system (direct block LDL^T for chains, tree LDL^T for loop-free
// assemblies, the block Cholesky with loops).
class DiagnosingWarmStart final : public warmstart::WarmStart {
 public:
  explicit DiagnosingWarmStart(warmstart::WarmStart* inner) : inner_(inner) {}
  std::string Name() const override { return inner_->Name(); }
  std::vector<double> energy, residual, stretch, rotation;  // per step

 protected:
  void DoBeginOuterIteration(int outer_iteration) override {
    iteration_ = outer_iteration;
    inner_->BeginOuterIteration(outer_iteration);
  }
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override {
    inner_->PredictGuess(op, rhs, guess);
    const auto* system = dynamic_cast<const rod::ProjectionSystem*>(&op);
    if (iteration_ != 0 || system == nullptr || rhs.norm() == 0) return;
    warmstart::Vector exact = warmstart::Vector::Zero(rhs.size()), product(rhs.size());
    if (system->IsBlockTridiagonal()) {
      if (!direct_.Factorize(system->diagonal_blocks(), system->upper_blocks())) return;
      direct_.SolveFactorized(rhs, &exact);
    } else {
      if (system != checked_system_ || system->pattern_version() != checked_version_) {
        checked_system_ = system;
        checked_version_ = system->pattern_version();
        loop_free_ = rod::TreeLdltSolver::IsLoopFree(*system);
      }
      warmstart::LinearSolver& solver =
          loop_free_ ? static_cast<warmstart::LinearSolver&>(tree_) : loops_;
      if (solver.Solve(*system, rhs, warmstart::StoppingCriteria(), &exact).termination_type !=
          warmstart::TerminationType::kConverged) {
        return;
      }
    }
    const warmstart::Vector error = *guess - exact;
    op.Apply(error, product);
    const double exact_energy = exact.dot(rhs);
    energy.push_back(error.dot(product) / exact_energy);
    op.Apply(*guess, product);
    residual.push_back((rhs - product).norm() / rhs.norm());
    double stretch_error = 0, stretch_norm = 0, rotation_error = 0, rotation_norm = 0;
    for (Eigen::Index j = 0; j + 6 <= rhs.size(); j += 6) {
      stretch_error += error.segment<3>(j).squaredNorm();
      stretch_norm += exact.segment<3>(j).squaredNorm();
      rotation_error += error.segment<3>(j + 3).squaredNorm();
      rotation_norm += exact.segment<3>(j + 3).squaredNorm();
    }
    stretch.push_back(stretch_norm > 0 ? std::sqrt(stretch_error / stretch_norm) : 0);
    rotation.push_back(rotation_norm > 0 ? std::sqrt(rotation_error / rotation_norm) : 0);
  }
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override {
    inner_->ObserveSolution(op, rhs, solution);
  }
  void DoReset() override { inner_->Reset(); }

 private:
  warmstart::WarmStart* inner_;
  rod::BlockTridiagonalSolver direct_;
  rod::TreeLdltSolver tree_;
  warmstart::BlockCholeskySolver loops_;
  const rod::ProjectionSystem* checked_system_ = nullptr;
  int checked_version_ = -1;
  bool loop_free_ = false;
  int iteration_ = 0;
};

// The whole-step start's bound (--step-oracle): asked at the prediction, it takes the same step
// from the step's start state with the direct solver (exact solves, the same outer iterations, a
// cold start) and returns that step's final multipliers, the start a perfect network would
// predict. Its time is a whole step and is no cost a start could have.
class OracleStepStart final : public warmstart::WarmStart {
 public:
  OracleStepStart(const rod::RodModel& model, rod::SimulatorOptions options) {
    options.solver.type = rod::ProjectionSolverType::kDirect;
    options.solver.multiplier_warm_start = rod::MultiplierWarmStart::kNone;
    std::string error;
    simulator_ = rod::RodSimulator::Create(model, options, &error);
    if (simulator_ == nullptr) throw UsageError("--step-oracle: " + error);
  }
  std::string Name() const override { return "oracle"; }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector&,
                      warmstart::Vector* guess) override {
    const rod::RodStepContext* context = rod::RodContextOf(op);
    if (context == nullptr || context->previous_state == nullptr) return;
    state_ = *context->previous_state;
    simulator_->Step(&state_);
    if (state_.multipliers.size() == guess->size()) *guess = state_.multipliers;
  }

 private:
  std::unique_ptr<rod::RodSimulator> simulator_;
  rod::RodState state_;
};

// A model of `flag` loaded and checked for its role (the step's start, or an outer iteration's
// guess: rod::CheckNetworkRole); a UsageError naming the flag (and the file) otherwise.
rod::RodNetwork LoadModelForRole(const std::string& flag, const std::string& path,
                                 bool step_start) {
  std::string error;
  rod::RodNetwork network = rod::LoadRodNetwork(path, &error);
  if (network.network == nullptr) throw UsageError(flag + ": " + error);
  if (!rod::CheckNetworkRole(network.encoding, step_start, &error)) {
    throw UsageError(flag + ": " + path + ": " + error);
  }
  return network;
}

// The median: the errors of single steps span orders of magnitude, a mean would be one step's.
double Median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// The step's warm start of a learned guess: the network in the first outer iteration (combined
// with projection(4) when asked), the guess's `later` classical one after it.
std::unique_ptr<warmstart::OuterIterationWarmStart> MakeLearned(const Guess& guess,
                                                                int num_outer_iterations) {
  warmstart::SafeguardOptions safeguard;
  safeguard.energy_optimal_scaling = guess.energy_optimal_scaling;
  warmstart::ClassicalWarmStartOptions later;
  later.type = guess.later;
  warmstart::ClassicalWarmStartOptions projection;
  projection.type = warmstart::WarmStartType::kProjection;
  std::string error;
  auto learned = rod::MakeLearnedWarmStart(*guess.learned, safeguard, later, num_outer_iterations,
                                           guess.with_projection ? &projection : nullptr, &error,
                                           guess.served);
  if (learned == nullptr) throw UsageError(error);
  return learned;
}

// A scene to study: its rods, effects and contacts, and the model built from them (the options
// of each run are the study's, not the scene's).
struct StudyCase {
  rod::Scene scene;
  rod::RodModel model;
};

// Runs `steps` steps of `study` from its initial state with the stepper the scene asks for
// (contacts included), the projection options `options` and the guess `guess`. With `diagnose`,
// the guesses are measured (and the timings are not meaningful).
RunStats Run(const StudyCase& study, rod::SimulatorOptions options, const Guess& guess,
             int steps, bool diagnose,
             const std::vector<std::vector<rod::Vector3>>* reference = nullptr) {
  options.warm_start.type = guess.classical;
  options.warm_start.safeguard.energy_optimal_scaling = guess.energy_optimal_scaling;
  if (guess.deflated) options.solver.type = rod::ProjectionSolverType::kDeflatedConjugateGradient;
  options.solver.multiplier_warm_start = guess.multipliers;
  const rod::RodModel& model = study.model;
  rod::Scene scene = study.scene;
  scene.simulator = options;
  std::string error;
  rod::StepperExtras extras;
  extras.step_network = guess.step_start;
  std::unique_ptr<rod::SceneStepper> stepper = rod::CreateStepper(scene, model, extras, &error);
  if (stepper == nullptr || stepper->xpbd() == nullptr) {
    throw UsageError(stepper == nullptr ? error : "the evaluation needs an XPBD solver");
  }
  rod::RodSimulator* simulator = stepper->xpbd();
  simulator->set_tolerance_from_cold_start(guess.cold_tolerance);
  std::unique_ptr<OracleStepStart> oracle;
  if (guess.step_oracle) {
    oracle = std::make_unique<OracleStepStart>(model, options);
    simulator->set_step_start_predictor(oracle.get());
  }
  const int num_outer = options.solver.outer.max_num_outer_iterations;
  std::unique_ptr<warmstart::OuterIterationWarmStart> warm_start =
      guess.learned != nullptr
          ? MakeLearned(guess, num_outer)
          : warmstart::CreateOuterIterationWarmStart(options.warm_start, num_outer, &error);
  if (warm_start == nullptr) throw UsageError(error);
  // The learned slots (the first, or every one): their inference times add up.
  std::vector<const rod::RodLearnedWarmStart*> learned;
  for (int k = 0; guess.learned != nullptr && k < warm_start->num_slots(); ++k) {
    const auto* slot = dynamic_cast<const rod::RodLearnedWarmStart*>(&warm_start->slot(k));
    if (slot != nullptr) learned.push_back(slot);
  }
  std::unique_ptr<DiagnosingWarmStart> diagnosing;
  if (diagnose) {
    diagnosing = std::make_unique<DiagnosingWarmStart>(warm_start.get());
    simulator->set_warm_start(diagnosing.get());
  } else {
    simulator->set_warm_start(warm_start.get());
  }
  rod::RodState state = rod::MakeInitialState(model);
  const double rest_length = rod::PolylineLength(rod::RodPolyline(model, state, 0));
  RunStats stats;
  stats.steps = steps;
  for (int step = 0; step < steps; ++step) {
    const Clock::time_point start = Clock::now();
    const rod::StepSummary summary = stepper->Step(&state);
    stats.step_ms += 1e3 * std::chrono::duration<double>(Clock::now() - start).count();
    stats.iterations += summary.num_inner_iterations;
    stats.first_iterations +=
        summary.inner_iterations_per_outer.empty() ? 0 : summary.inner_iterations_per_outer[0];
    stats.guess_ms += 1e3 * summary.seconds.guess;
    stats.solve_ms += 1e3 * summary.seconds.solve;
    stats.unconverged += summary.num_unconverged_solves;
    stats.outer_iterations += summary.num_outer_iterations;
    stats.kept_starts += summary.num_multiplier_warm_starts;
    stats.undone_starts += summary.num_rejected_multiplier_warm_starts;
    stats.iterations_per_step.push_back(summary.num_inner_iterations);
    stats.length_ratio_per_step.push_back(
        rod::PolylineLength(rod::RodPolyline(model, state, 0)) / rest_length);
    stats.max_violation = std::max(stats.max_violation, summary.max_constraint_violation);
    if (reference != nullptr && step < static_cast<int>(reference->size())) {
      for (size_t s = 0; s < state.positions.size(); ++s) {
        stats.max_deviation =
            std::max(stats.max_deviation, (state.positions[s] - (*reference)[step][s]).norm());
      }
    } else if (reference == nullptr) {
      stats.trajectory.push_back(state.positions);
    }
    if (!summary.finite) {
      stats.finite = false;
      stats.steps = step + 1;
      break;
    }
  }
  const double n = std::max(1, stats.steps);
  for (double* value : {&stats.iterations, &stats.first_iterations, &stats.guess_ms,
                        &stats.solve_ms, &stats.step_ms, &stats.outer_iterations,
                        &stats.kept_starts, &stats.undone_starts}) {
    *value /= n;
  }
  for (const rod::RodLearnedWarmStart* slot : learned) {
    stats.inference_ms += 1e3 * slot->statistics().inference_seconds / n;
  }
  if (stepper->step_start() != nullptr) {
    stats.inference_ms += 1e3 * stepper->step_start()->statistics().inference_seconds / n;
  }
  if (diagnosing != nullptr && !diagnosing->energy.empty()) {
    stats.relative_energy_error = Median(diagnosing->energy);
    stats.relative_residual = Median(diagnosing->residual);
    stats.stretch_relative_error = Median(diagnosing->stretch);
    stats.rotation_relative_error = Median(diagnosing->rotation);
  }
  return stats;
}

// Timing pass plus diagnostic pass; the iteration counts of both are identical.
RunStats Measure(const StudyCase& model, const rod::SimulatorOptions& options,
                 const Guess& guess, int steps) {
  RunStats timed = Run(model, options, guess, steps, false);
  const RunStats measured = Run(model, options, guess, steps, true);
  if (measured.iterations != timed.iterations) {
    std::fprintf(stderr, "rodsim evaluate: warning: the diagnostic pass of %s took %.1f iterations "
                 "per step, the timed pass %.1f\n", guess.label.c_str(), measured.iterations,
                 timed.iterations);
  }
  timed.relative_energy_error = measured.relative_energy_error;
  timed.relative_residual = measured.relative_residual;
  timed.stretch_relative_error = measured.stretch_relative_error;
  timed.rotation_relative_error = measured.rotation_relative_error;
  return timed;
}

// Averages over scenes (each scene's per-step means weigh alike).
void Accumulate(const RunStats& run, double weight, RunStats* sum) {
  sum->iterations += weight * run.iterations;
  sum->first_iterations += weight * run.first_iterations;
  sum->guess_ms += weight * run.guess_ms;
  sum->solve_ms += weight * run.solve_ms;
  sum->step_ms += weight * run.step_ms;
  sum->inference_ms += weight * run.inference_ms;
  sum->outer_iterations += weight * run.outer_iterations;
  sum->kept_starts += weight * run.kept_starts;
  sum->undone_starts += weight * run.undone_starts;
  sum->max_violation += weight * run.max_violation;  // the mean of the scenes' largest
  sum->relative_energy_error += weight * run.relative_energy_error;
  sum->relative_residual += weight * run.relative_residual;
  sum->stretch_relative_error += weight * run.stretch_relative_error;
  sum->rotation_relative_error += weight * run.rotation_relative_error;
  sum->unconverged += run.unconverged;
  sum->finite = sum->finite && run.finite;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

struct Settings {
  std::vector<rod::RodNetwork> models;
  std::vector<std::string> model_paths;
  rod::Scenario scenario = rod::Scenario::kBendingRod;
  std::string assembly_scenario = "tree";  ///< the assemblies study's: tree or net
  std::string scene_path;
  int num_scenes = 20;
  uint64_t seed = 3;
  int steps = -1;
  std::vector<int> segments;
  std::vector<double> tolerances = {1e-6, 1e-3};
  std::vector<warmstart::StoppingPolicy> stopping = {warmstart::StoppingPolicy::kPerStep,
                                               warmstart::StoppingPolicy::kPerSystem};
  std::string csv_path;
  std::vector<warmstart::PreconditionerType> preconditioners = {
      warmstart::PreconditionerType::kJacobi, warmstart::PreconditionerType::kBlockJacobi};
  /// Which outer iterations the learned rows of the heldout and scene studies serve.
  std::vector<rod::OuterIterationSet> learned_outer_iterations = {rod::OuterIterationSet::kFirst};
  /// The heldout and scene studies' whole-step rows: the previous step's multipliers
  /// (--multiplier-warm-start all) and the learned step starts (--step-models).
  bool previous_multiplier_rows = false;
  bool step_oracle_rows = false;  ///< --step-oracle
  std::vector<rod::RodNetwork> step_models;
  std::vector<std::string> step_model_paths;
  /// The whole-step rows' tolerance references (false: the start's b, true: the cold start's).
  std::vector<bool> cold_tolerances = {false};
  /// Time step and outer iterations of every run (the scene's own in the scene study).
  rod::SimulatorOptions base = [] {
    rod::SimulatorOptions options;
    options.time_step_in_seconds = 0.02;
    options.solver.outer = rod::FixedOuterIterations(4);
    return options;
  }();
};

std::vector<Guess> ClassicalGuesses() {
  using warmstart::WarmStartType;
  return {{"zero", WarmStartType::kZero},
          {"previous", WarmStartType::kPrevious},
          {"extrapolation(1)", WarmStartType::kExtrapolation},
          {"projection(4)", WarmStartType::kProjection}};
}

// The classical guesses, then per model three rows with the network in the first outer iteration
// (alone, with projection(4) in the later outer iterations, and combined with projection(4)) and
// one with it in every outer iteration, as --learned-outer-iterations asks.
std::vector<Guess> AllGuesses(const Settings& settings) {
  using warmstart::WarmStartType;
  std::vector<Guess> guesses = ClassicalGuesses();
  for (size_t k = 0; k < settings.models.size(); ++k) {
    const std::string& path = settings.model_paths[k];
    for (rod::OuterIterationSet served : settings.learned_outer_iterations) {
      if (served == rod::OuterIterationSet::kAll) {
        Guess every{"learned " + path + " (every outer iteration)", WarmStartType::kZero,
                    &settings.models[k]};
        every.served = served;
        guesses.push_back(every);
        continue;
      }
      guesses.push_back({"learned " + path + " (later outer iterations: zero)",
                         WarmStartType::kZero, &settings.models[k]});
      guesses.push_back({"learned " + path + " (later: projection(4))", WarmStartType::kZero,
                         &settings.models[k], false, false, WarmStartType::kProjection});
      guesses.push_back({"galerkin(learned + projection(4)) " + path + " (later: projection(4))",
                         WarmStartType::kZero, &settings.models[k], false, true,
                         WarmStartType::kProjection});
    }
  }
  // The whole-step starts, each with zero and with projection(4) in every outer iteration.
  auto add_step_rows = [&](const std::string& name, const rod::RodNetwork* step_start,
                           bool oracle = false) {
    for (bool cold : settings.cold_tolerances) {
      for (WarmStartType type : {WarmStartType::kZero, WarmStartType::kProjection}) {
        Guess guess{name + (type == WarmStartType::kZero ? " (per iteration: zero"
                                                         : " (per iteration: projection(4)") +
                        (cold ? "; tolerance of the cold start)" : ")"),
                    type};
        guess.multipliers = rod::MultiplierWarmStart::kAll;
        guess.step_start = step_start;
        guess.cold_tolerance = cold;
        guess.step_oracle = oracle;
        guesses.push_back(guess);
      }
    }
  };
  if (settings.previous_multiplier_rows) add_step_rows("previous multipliers", nullptr);
  for (size_t k = 0; k < settings.step_models.size(); ++k) {
    add_step_rows("learned step start " + settings.step_model_paths[k], &settings.step_models[k]);
  }
  if (settings.step_oracle_rows) add_step_rows("oracle step start", nullptr, true);
  return guesses;
}

// Jacobi-CG at `rtol` on top of `base` (time step and outer iterations: 0.02 s and 4, the
// paper's, or a scene's own for the scene study).
rod::SimulatorOptions CgOptions(const rod::SimulatorOptions& base, double rtol,
                                warmstart::StoppingPolicy stopping) {
  rod::SimulatorOptions options;
  options.time_step_in_seconds = base.time_step_in_seconds;
  options.solver.type = rod::ProjectionSolverType::kConjugateGradient;
  options.solver.preconditioner = warmstart::PreconditionerType::kJacobi;
  options.solver.inner.relative_tolerance = rtol;
  options.solver.inner.max_num_iterations = 10000;
  options.solver.outer = base.solver.outer;
  options.solver.inner.policy = stopping;
  return options;
}

StudyCase BuildModel(const std::vector<rod::RodDescription>& rods,
                     const rod::SceneEffects& effects,
                     const std::vector<rod::JunctionDescription>& junctions = {}) {
  StudyCase study;
  study.scene.rods = rods;
  study.scene.junctions = junctions;
  study.scene.effects = effects;
  std::string error;
  if (!rod::BuildSceneModel(study.scene, &study.model, &error)) throw UsageError(error);
  return study;
}

rod::SceneEffects Gravity() {
  rod::SceneEffects effects;
  effects.gravity = rod::Vector3(0, -9.81, 0);
  return effects;
}

// The held-out scenes: Table-1 samples with a seed the training data did not use.
std::vector<StudyCase> HeldOutModels(const Settings& settings) {
  std::vector<StudyCase> models;
  for (int k = 0; k < settings.num_scenes; ++k) {
    std::seed_seq seeds{static_cast<uint32_t>(settings.seed),
                        static_cast<uint32_t>(settings.seed >> 32), static_cast<uint32_t>(k)};
    std::mt19937 random(seeds);
    const rod::RodDescription rod = settings.scenario == rod::Scenario::kBendingRod
                                        ? rod::SampleBendingRod(rod::BendingRodRanges(), random)
                                        : rod::SampleHelix(rod::HelixRanges(), random);
    models.push_back(BuildModel({rod}, Gravity()));
  }
  return models;
}

void PrintGuessTableHeader() {
  std::printf("| rtol | stopping | guess | CG it / step | first outer it / step | ratio to zero | "
              "energy error of guess | residual of guess | stretch / rotation rel. error | "
              "guess ms | projection ms (guess + solve) | projection ratio | step ms |\n");
  std::printf("|---:|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|\n");
}

void PrintGuessRow(double rtol, warmstart::StoppingPolicy stopping, const std::string& label,
                   const RunStats& run, const RunStats& zero) {
  std::printf("| %.0e | %s | %s | %.1f | %.1f | %.2f | %.2e | %.2e | %.2e / %.2e | %.4f | %.4f | "
              "%.2f | %.4f |%s\n",
              rtol, warmstart::StoppingPolicyToString(stopping), label.c_str(), run.iterations,
              run.first_iterations, run.iterations / zero.iterations, run.relative_energy_error,
              run.relative_residual, run.stretch_relative_error, run.rotation_relative_error,
              run.guess_ms, run.projection_ms(), run.projection_ms() / zero.projection_ms(),
              run.step_ms, run.finite ? "" : " NOT FINITE");
  std::fflush(stdout);
}

// The RunStats fields that Accumulate sums, as doubles, for the gather over ranks.
constexpr size_t kSummedFields = 16;
void AppendSummedFields(const RunStats& run, std::string* bytes) {
  const double fields[kSummedFields] = {
      run.iterations, run.first_iterations, run.guess_ms, run.solve_ms, run.step_ms,
      run.inference_ms, run.relative_energy_error, run.relative_residual,
      run.stretch_relative_error, run.rotation_relative_error, static_cast<double>(run.unconverged),
      run.finite ? 1.0 : 0.0, run.outer_iterations, run.kept_starts, run.undone_starts,
      run.max_violation};
  bytes->append(reinterpret_cast<const char*>(fields), sizeof(fields));
}
RunStats SummedFieldsAt(const std::string& bytes, size_t* offset) {
  double fields[kSummedFields];
  std::memcpy(fields, bytes.data() + *offset, sizeof(fields));
  *offset += sizeof(fields);
  RunStats run;
  run.iterations = fields[0];
  run.first_iterations = fields[1];
  run.guess_ms = fields[2];
  run.solve_ms = fields[3];
  run.step_ms = fields[4];
  run.inference_ms = fields[5];
  run.relative_energy_error = fields[6];
  run.relative_residual = fields[7];
  run.stretch_relative_error = fields[8];
  run.rotation_relative_error = fields[9];
  run.unconverged = static_cast<int>(fields[10]);
  run.finite = fields[11] != 0.0;
  run.outer_iterations = fields[12];
  run.kept_starts = fields[13];
  run.undone_starts = fields[14];
  run.max_violation = fields[15];
  return run;
}

// Runs measure(m), the results of model m, for the models of this rank's shard (all of them in
// a serial run) and gives rank 0 every model's results in model order (the other ranks get an
// empty list): under mpiexec the scenes of a study are shared by the ranks, and rank 0 sums them
// in the serial order, so that everything but the times is what the serial run prints.
std::vector<std::vector<RunStats>> MeasureShardedModels(
    int num_models, int results_per_model, const std::function<std::vector<RunStats>(int)>& measure) {
  const MpiWorld& world = World();
  const auto [first, end] = rod::ShardTrajectories(num_models, world.rank, world.size);
  std::vector<std::vector<RunStats>> local;
  for (int m = first; m < end; ++m) local.push_back(measure(m));
  if (world.size == 1) return local;
  std::string bytes;
  for (const auto& results : local) {
    for (const RunStats& run : results) AppendSummedFields(run, &bytes);
  }
  const std::vector<std::string> shards = GatherOnRankZero(bytes);
  std::vector<std::vector<RunStats>> all;
  for (const std::string& shard : shards) {
    for (size_t offset = 0; offset < shard.size();) {
      all.emplace_back();
      for (int k = 0; k < results_per_model; ++k) all.back().push_back(SummedFieldsAt(shard, &offset));
    }
  }
  return all;
}

void DirectRow(const Settings& settings, const std::vector<StudyCase>& models, int steps) {
  rod::SimulatorOptions options = CgOptions(settings.base, 1e-8, warmstart::StoppingPolicy::kPerStep);
  options.solver.type = rod::ProjectionSolverType::kDirect;
  const auto per_model = MeasureShardedModels(static_cast<int>(models.size()), 1, [&](int m) {
    return std::vector<RunStats>{Run(models[m], options, {"direct"}, steps, false)};
  });
  if (World().rank != 0) return;
  RunStats sum;
  for (const auto& results : per_model) Accumulate(results[0], 1.0 / models.size(), &sum);
  std::printf("\nDirect solver (block LDL^T, exact): projection %.4f ms / step, step %.4f ms.\n",
              sum.projection_ms(), sum.step_ms);
}

void GuessStudy(const Settings& settings, const std::vector<StudyCase>& models, int steps,
                const std::string& what) {
  std::printf("\n### Every guess on %s (%d steps each, Jacobi-CG, %d outer iterations, h = %g s)\n\n",
              what.c_str(), steps, settings.base.solver.outer.max_num_outer_iterations,
              settings.base.time_step_in_seconds);
  PrintGuessTableHeader();
  const std::vector<Guess> guesses = AllGuesses(settings);
  // The whole-step rows' starts, printed after the table (its rows keep their 13 columns).
  std::string starts;
  for (double rtol : settings.tolerances) {
    for (warmstart::StoppingPolicy stopping : settings.stopping) {
      const auto per_model = MeasureShardedModels(
          static_cast<int>(models.size()), static_cast<int>(guesses.size()), [&](int m) {
            std::vector<RunStats> results;
            for (const Guess& guess : guesses) {
              results.push_back(
                  Measure(models[m], CgOptions(settings.base, rtol, stopping), guess, steps));
            }
            return results;
          });
      if (World().rank != 0) continue;
      std::vector<RunStats> sums(guesses.size());
      for (const auto& results : per_model) {
        for (size_t g = 0; g < guesses.size(); ++g) {
          Accumulate(results[g], 1.0 / models.size(), &sums[g]);
        }
      }
      for (size_t g = 0; g < guesses.size(); ++g) {
        PrintGuessRow(rtol, stopping, guesses[g].label, sums[g], sums[0]);
        // The whole-step rows, and the cold-started zero and projection(4) to compare with.
        if (guesses[g].multipliers == rod::MultiplierWarmStart::kNone &&
            guesses[g].label != "zero" && guesses[g].label != "projection(4)") {
          continue;
        }
        char line[512];
        std::snprintf(line, sizeof(line), "| %.0e | %s | %s | %.2f | %.3f | %.3f | %.4f | %.2e |\n",
                      rtol, warmstart::StoppingPolicyToString(stopping), guesses[g].label.c_str(),
                      sums[g].outer_iterations, sums[g].kept_starts, sums[g].undone_starts,
                      sums[g].inference_ms, sums[g].max_violation);
        starts += line;
      }
    }
  }
  if (settings.previous_multiplier_rows || !settings.step_models.empty() ||
      settings.step_oracle_rows) {
    std::printf("\nWhole-step starts (per step: outer iterations, starts kept and undone by the "
                "merit safeguard, inference ms; the scenes' largest constraint violation "
                "max |C + alpha_tilde lambda|, mean over scenes):\n\n| rtol | stopping | guess "
                "| outer it / step | kept | undone | inference ms | max violation |\n"
                "|---:|---|---|---:|---:|---:|---:|---:|\n%s",
                starts.c_str());
  }
  DirectRow(settings, models, steps);
}

const rod::RodNetwork& FirstModel(const Settings& settings) {
  if (settings.models.empty()) throw UsageError("--models: this study needs a learned model");
  return settings.models.front();
}

rod::RodDescription PaperRod(rod::Scenario scenario, int segments) {
  rod::RodDescription rod =
      scenario == rod::Scenario::kBendingRod ? rod::PaperBendingRod() : rod::PaperHelix();
  rod.num_segments = segments;
  return rod;
}

// The single rod of the temporal, stability and pareto studies: the paper's rod of the scenario,
// N = 30 (bending rod) or 50 (helix) unless --segments gives one.
rod::RodDescription StudyRod(const Settings& settings) {
  const int default_segments = settings.scenario == rod::Scenario::kBendingRod ? 30 : 50;
  return PaperRod(settings.scenario,
                  settings.segments.empty() ? default_segments : settings.segments.front());
}

void DiscretizationStudy(const Settings& settings) {
  const rod::RodNetwork& network = FirstModel(settings);
  const int steps = settings.steps > 0 ? settings.steps : 50;
  const std::vector<int> segments =
      !settings.segments.empty() ? settings.segments
      : settings.scenario == rod::Scenario::kBendingRod ? std::vector<int>{10, 20, 30, 55, 80, 110, 165}
                                                         : std::vector<int>{45, 75, 105, 150, 210, 315};
  const Guess learned{"learned", warmstart::WarmStartType::kZero, &network, false, false,
                      warmstart::WarmStartType::kProjection};
  std::printf("\n### Discretisation (Figure 5): paper %s, %d steps, Jacobi-CG, model %s\n\n",
              rod::ScenarioToString(settings.scenario), steps, settings.model_paths[0].c_str());
  std::printf("| N | rtol | stopping | t_guess / t_CG(zero) | CG it ratio (learned / zero) | "
              "best classical it ratio | projection speed-up (inference counted) | "
              "step speed-up | direct projection ms | zero projection ms |\n");
  std::printf("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int n : segments) {
    const StudyCase model = BuildModel({PaperRod(settings.scenario, n)}, Gravity());
    rod::SimulatorOptions direct = CgOptions(settings.base, 1e-8, warmstart::StoppingPolicy::kPerStep);
    direct.solver.type = rod::ProjectionSolverType::kDirect;
    const RunStats exact = Run(model, direct, {"direct"}, steps, false);
    for (double rtol : settings.tolerances) {
      for (warmstart::StoppingPolicy stopping : settings.stopping) {
        const rod::SimulatorOptions options = CgOptions(settings.base, rtol, stopping);
        const RunStats zero = Run(model, options, {"zero"}, steps, false);
        const RunStats with = Run(model, options, learned, steps, false);
        double best = 1e300;
        for (warmstart::WarmStartType type :
             {warmstart::WarmStartType::kPrevious, warmstart::WarmStartType::kExtrapolation,
              warmstart::WarmStartType::kProjection}) {
          best = std::min(best, Run(model, options, {"classical", type}, steps, false).iterations);
        }
        std::printf("| %d | %.0e | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.4f | %.4f |\n", n,
                    rtol, warmstart::StoppingPolicyToString(stopping), with.guess_ms / zero.solve_ms,
                    with.iterations / zero.iterations, best / zero.iterations,
                    zero.projection_ms() / with.projection_ms(), zero.step_ms / with.step_ms,
                    exact.projection_ms(), zero.projection_ms());
        std::fflush(stdout);
      }
    }
  }
}

void WriteCsv(const std::string& path, const std::vector<std::string>& names,
              const std::vector<const std::vector<double>*>& columns) {
  if (path.empty()) return;
  std::ofstream out(path);
  if (!out) throw UsageError("--csv: cannot write '" + path + "'");
  out << "step";
  for (const std::string& name : names) out << "," << name;
  out << "\n";
  size_t rows = 0;
  for (const auto* column : columns) rows = std::max(rows, column->size());
  for (size_t r = 0; r < rows; ++r) {
    out << r + 1;
    for (const auto* column : columns) {
      out << ",";
      if (r < column->size()) out << (*column)[r];
    }
    out << "\n";
  }
}

std::vector<double> ToDouble(const std::vector<int>& values) {
  return std::vector<double>(values.begin(), values.end());
}

void TemporalStudy(const Settings& settings) {
  const rod::RodNetwork& network = FirstModel(settings);
  const int steps = settings.steps > 0 ? settings.steps : 1000;
  const rod::RodDescription rod = StudyRod(settings);
  const StudyCase model = BuildModel({rod}, Gravity());
  const double rtol = settings.tolerances.front();
  const warmstart::StoppingPolicy stopping = settings.stopping.front();
  const rod::SimulatorOptions options = CgOptions(settings.base, rtol, stopping);
  std::vector<Guess> guesses = ClassicalGuesses();
  guesses.push_back({"learned (later: zero)", warmstart::WarmStartType::kZero, &network});
  guesses.push_back({"learned (later: projection(4))", warmstart::WarmStartType::kZero, &network,
                     false, false, warmstart::WarmStartType::kProjection});
  std::vector<RunStats> runs;
  for (const Guess& guess : guesses) runs.push_back(Run(model, options, guess, steps, false));
  std::printf("\n### Temporal evolution (Figure 6): paper %s, N = %d, rtol %.0e, %s, mean CG "
              "iterations per step in windows of %d steps\n\n",
              rod::ScenarioToString(settings.scenario), rod.num_segments, rtol,
              warmstart::StoppingPolicyToString(stopping), std::max(1, steps / 10));
  std::printf("| steps |");
  for (const Guess& guess : guesses) std::printf(" %s |", guess.label.c_str());
  std::printf(" learned (later: projection(4)) / zero |\n|---|");
  for (size_t g = 0; g <= guesses.size(); ++g) std::printf("---:|");
  std::printf("\n");
  const int window = std::max(1, steps / 10);
  for (int first = 0; first < steps; first += window) {
    std::printf("| %d-%d |", first + 1, std::min(steps, first + window));
    std::vector<double> means;
    for (const RunStats& run : runs) {
      double sum = 0;
      int count = 0;
      for (int s = first; s < std::min<int>(first + window, run.iterations_per_step.size()); ++s) {
        sum += run.iterations_per_step[s];
        ++count;
      }
      means.push_back(count > 0 ? sum / count : 0);
      std::printf(" %.1f |", means.back());
    }
    std::printf(" %.2f |\n", means.back() / means.front());
  }
  std::printf("| all |");
  for (const RunStats& run : runs) std::printf(" %.1f |", run.iterations);
  std::printf(" %.2f |\n", runs.back().iterations / runs.front().iterations);
  std::vector<std::vector<double>> columns;
  for (const RunStats& run : runs) columns.push_back(ToDouble(run.iterations_per_step));
  std::vector<std::string> names;
  std::vector<const std::vector<double>*> pointers;
  for (size_t g = 0; g < guesses.size(); ++g) {
    names.push_back(guesses[g].label);
    pointers.push_back(&columns[g]);
  }
  WriteCsv(settings.csv_path, names, pointers);
}

void StabilityStudy(const Settings& settings) {
  const rod::RodNetwork& network = FirstModel(settings);
  const int steps = settings.steps > 0 ? settings.steps : 1000;
  const rod::RodDescription rod = StudyRod(settings);
  const StudyCase model = BuildModel({rod}, Gravity());
  const rod::SimulatorOptions options =
      CgOptions(settings.base, settings.tolerances.front(), settings.stopping.front());
  rod::SimulatorOptions end_to_end = options;
  end_to_end.solver.type = rod::ProjectionSolverType::kGuessOnly;
  const Guess learned{"learned", warmstart::WarmStartType::kZero, &network};
  struct Row {
    const char* label;
    RunStats run;
  };
  const std::vector<Row> rows = {
      {"zero guess + CG", Run(model, options, {"zero"}, steps, false)},
      {"learned guess + CG", Run(model, options, learned, steps, false)},
      {"network replaces the solver (guess_only)", Run(model, end_to_end, learned, steps, false)}};
  std::printf("\n### Long-term stability (Figure 7): paper %s, N = %d, rtol %.0e, relative rod "
              "length (polyline of segment centres / initial)\n\n",
              rod::ScenarioToString(settings.scenario), rod.num_segments, settings.tolerances.front());
  std::printf("| run | steps finite | after 1 step | after 10 | after 100 | after %d | max |1 - ratio| |\n",
              steps);
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& row : rows) {
    const auto& series = row.run.length_ratio_per_step;
    auto at = [&](int step) {
      return step <= static_cast<int>(series.size()) ? series[step - 1] : std::nan("");
    };
    double worst = 0;
    for (double value : series) worst = std::max(worst, std::abs(1 - value));
    std::printf("| %s | %zu | %.6f | %.6f | %.6f | %.6f | %.2e |%s\n", row.label, series.size(),
                at(1), at(10), at(100), at(steps), worst, row.run.finite ? "" : " NOT FINITE");
  }
  WriteCsv(settings.csv_path, {"zero_cg", "learned_cg", "guess_only"},
           {&rows[0].run.length_ratio_per_step, &rows[1].run.length_ratio_per_step,
            &rows[2].run.length_ratio_per_step});
}

void ArchitectureStudy(const Settings& settings) {
  if (settings.models.empty()) throw UsageError("--models: the architecture study needs models");
  const std::vector<StudyCase> models = HeldOutModels(settings);
  const int steps = settings.steps > 0 ? settings.steps : 50;
  const double rtol = settings.tolerances.front();
  const warmstart::StoppingPolicy stopping = settings.stopping.front();
  std::printf("\n### Architecture (Figure 4): %d held-out %s scenes (seed %llu), %d steps, rtol "
              "%.0e, %s\n\n",
              settings.num_scenes, rod::ScenarioToString(settings.scenario),
              static_cast<unsigned long long>(settings.seed), steps, rtol,
              warmstart::StoppingPolicyToString(stopping));
  std::printf("Learned guess in the first outer iteration, projection(4) in the later ones.\n\n");
  std::printf("| model | blocks | layers | width | parameters | CG it ratio (learned / zero) | "
              "energy error of guess | inference ms / step | projection ratio |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  RunStats zero, projection;
  for (const StudyCase& model : models) {
    Accumulate(Run(model, CgOptions(settings.base, rtol, stopping), {"zero"}, steps, false), 1.0 / models.size(),
               &zero);
    Accumulate(Measure(model, CgOptions(settings.base, rtol, stopping),
                       {"projection", warmstart::WarmStartType::kProjection}, steps),
               1.0 / models.size(), &projection);
  }
  std::printf("| projection(4), no network | - | - | - | - | %.2f | %.2e | - | %.2f |\n",
              projection.iterations / zero.iterations, projection.relative_energy_error,
              projection.projection_ms() / zero.projection_ms());
  for (size_t k = 0; k < settings.models.size(); ++k) {
    const Guess guess{"learned", warmstart::WarmStartType::kZero, &settings.models[k], false, false,
                      warmstart::WarmStartType::kProjection};
    RunStats sum;
    for (const StudyCase& model : models) {
      Accumulate(Measure(model, CgOptions(settings.base, rtol, stopping), guess, steps), 1.0 / models.size(), &sum);
    }
    const gnn::GraphNetworkConfig& config = settings.models[k].network->config();
    std::printf("| %s | %d | %d | %d | %lld | %.2f | %.2e | %.4f | %.2f |\n",
                settings.model_paths[k].c_str(), config.num_blocks, config.num_mlp_layers,
                config.hidden_width,
                static_cast<long long>(settings.models[k].network->parameters().NumScalars()),
                sum.iterations / zero.iterations, sum.relative_energy_error, sum.inference_ms,
                sum.projection_ms() / zero.projection_ms());
    std::fflush(stdout);
  }
}

// What accuracy costs in time: every solver x guess at a range of tolerances (CG) or fixed
// iteration budgets (Gauss-Seidel), against the direct solver's trajectory.
void ParetoStudy(const Settings& settings) {
  const int steps = settings.steps > 0 ? settings.steps : 100;
  const rod::RodDescription rod = StudyRod(settings);
  const StudyCase model = BuildModel({rod}, Gravity());
  rod::SimulatorOptions direct = CgOptions(settings.base, 1e-10, warmstart::StoppingPolicy::kPerStep);
  direct.solver.type = rod::ProjectionSolverType::kDirect;
  const RunStats exact = Run(model, direct, {"direct"}, steps, false);
  std::vector<Guess> guesses = ClassicalGuesses();
  for (size_t k = 0; k < settings.models.size(); ++k) {
    guesses.push_back({"learned " + settings.model_paths[k] + " (later: projection(4))",
                       warmstart::WarmStartType::kZero, &settings.models[k], false, false,
                       warmstart::WarmStartType::kProjection});
  }
  std::printf("\n### What accuracy costs in time: paper %s, N = %d, %d steps, h = 0.02 s, 4 outer "
              "iterations, per_step; deviation = max over steps and segments of |x - x_direct|\n\n",
              rod::ScenarioToString(settings.scenario), rod.num_segments, steps);
  std::printf("| solver | guess | rtol or budget | ms / step | CG or GS iterations / step | "
              "max violation | max deviation from direct (m) |\n|---|---|---:|---:|---:|---:|---:|\n");
  std::printf("| direct (block LDL^T) | - | exact | %.4f | 0 | %.2e | 0 |\n", exact.step_ms,
              exact.max_violation);
  std::ofstream csv;
  if (!settings.csv_path.empty()) {
    csv.open(settings.csv_path);
    if (!csv) throw UsageError("--csv: cannot write '" + settings.csv_path + "'");
    csv << "solver,guess,setting,ms_per_step,max_violation,max_deviation\n";
    csv << "direct,-,exact," << exact.step_ms << "," << exact.max_violation << ",0\n";
  }
  struct Sweep {
    const char* solver;
    rod::ProjectionSolverType type;
    std::vector<double> settings;  // rtol (CG) or iteration budget (GS)
  };
  const std::vector<Sweep> sweeps = {
      {"cg(jacobi)", rod::ProjectionSolverType::kConjugateGradient, {1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8}},
      {"gauss_seidel(6x6) fixed budget", rod::ProjectionSolverType::kGaussSeidel, {1, 2, 4, 8, 16, 32}}};
  for (const Sweep& sweep : sweeps) {
    for (const Guess& guess : guesses) {
      for (double setting : sweep.settings) {
        rod::SimulatorOptions options = CgOptions(settings.base, setting, warmstart::StoppingPolicy::kPerStep);
        options.solver.type = sweep.type;
        if (sweep.type == rod::ProjectionSolverType::kGaussSeidel) {
          options.solver.inner.relative_tolerance = 0;  // the budget decides
          options.solver.inner.max_num_iterations = static_cast<int>(setting);
        }
        const RunStats run = Run(model, options, guess, steps, false, &exact.trajectory);
        std::printf("| %s | %s | %g | %.4f | %.1f | %.2e | %.2e |%s\n", sweep.solver,
                    guess.label.c_str(), setting, run.step_ms, run.iterations, run.max_violation,
                    run.max_deviation, run.finite ? "" : " NOT FINITE");
        std::fflush(stdout);
        if (csv.is_open()) {
          csv << sweep.solver << "," << guess.label << "," << setting << "," << run.step_ms << ","
              << run.max_violation << "," << run.max_deviation << "\n";
        }
      }
    }
  }
}

// Held-out trees or nets: drawn from rodsim generate --scenario tree|net's ranges with a seed
// the training data did not use (the data sets use 1 and 2).
std::vector<StudyCase> HeldOutAssemblies(const Settings& settings) {
  std::vector<StudyCase> cases;
  rod::AssemblySampler sampler;
  std::string ranges;
  if (!AssemblySamplerByName(settings.assembly_scenario, &sampler, &ranges)) {
    throw UsageError("--scenario: '" + settings.assembly_scenario + "' is not tree or net");
  }
  for (int k = 0; k < settings.num_scenes; ++k) {
    std::seed_seq seeds{static_cast<uint32_t>(settings.seed),
                        static_cast<uint32_t>(settings.seed >> 32), static_cast<uint32_t>(k)};
    std::mt19937 random(seeds);
    std::vector<rod::RodDescription> rods;
    std::vector<rod::JunctionDescription> junctions;
    std::string error;
    if (!sampler(random, &rods, &junctions, &error)) throw UsageError(error);
    cases.push_back(BuildModel(rods, Gravity(), junctions));
  }
  return cases;
}

// The assembly study's guesses: the classical ones with plain CG, the recycled Krylov space
// (deflated CG, the classical bar) from zero and from projection(4), and per model the learned
// guess (projection(4) in the later outer iterations) with plain CG, its Galerkin combination with
// projection(4), and the learned guess with the recycled space.
std::vector<Guess> AssemblyGuesses(const Settings& settings) {
  using warmstart::WarmStartType;
  std::vector<Guess> guesses = ClassicalGuesses();
  Guess recycled{"recycled space (deflated CG, zero start)", WarmStartType::kZero};
  recycled.deflated = true;
  guesses.push_back(recycled);
  Guess recycled_projection{"recycled space + projection(4)", WarmStartType::kProjection};
  recycled_projection.deflated = true;
  guesses.push_back(recycled_projection);
  for (size_t k = 0; k < settings.models.size(); ++k) {
    const std::string& path = settings.model_paths[k];
    Guess learned{"learned " + path + " (later: projection(4))", WarmStartType::kZero,
                  &settings.models[k], false, false, WarmStartType::kProjection};
    guesses.push_back(learned);
    // The best guess in span{learned, projection(4)} in the energy norm: never worse than
    // projection(4), so it shows whether the correction carries anything useful at all.
    Guess galerkin = learned;
    galerkin.label = "galerkin(learned + projection(4)) " + path;
    galerkin.with_projection = true;
    guesses.push_back(galerkin);
    learned.label = "learned " + path + " + recycled space";
    learned.deflated = true;
    guesses.push_back(learned);
  }
  return guesses;
}

// Every guess on `cases` with CG under each preconditioner and tolerance (per_step stopping,
// ||b - S x|| <= rtol ||b||, atol 0), beside the exact solver the structure gets ("direct":
// tree LDL^T without loops, the block Cholesky with them). Times per step, the guess's own time (encoding,
// inference, decoding, safeguard) inside the projection time of every row.
void AssemblyStudy(const Settings& settings, const std::vector<StudyCase>& cases, int steps,
                   const std::string& what) {
  const std::vector<Guess> guesses = AssemblyGuesses(settings);
  rod::SimulatorOptions direct =
      CgOptions(settings.base, 1e-8, warmstart::StoppingPolicy::kPerStep);
  direct.solver.type = rod::ProjectionSolverType::kDirect;
  RunStats exact;
  int num_segments = 0;
  for (const StudyCase& study : cases) {
    Accumulate(Run(study, direct, {"direct"}, steps, false), 1.0 / cases.size(), &exact);
    num_segments += study.model.num_segments();
  }
  std::printf("\n### Every guess on %s (%.0f segments on average, %d steps each, %d outer "
              "iterations, h = %g s)\n\n",
              what.c_str(), static_cast<double>(num_segments) / cases.size(), steps,
              settings.base.solver.outer.max_num_outer_iterations,
              settings.base.time_step_in_seconds);
  std::printf("Exact solver (\"direct\": tree LDL^T, or the block Cholesky with loops): "
              "projection %.4f ms / step, "
              "step %.4f ms / step.\n\n",
              exact.projection_ms(), exact.step_ms);
  std::printf("| preconditioner | rtol | guess | CG it / step | first outer it / step | ratio to "
              "zero | energy error of guess | guess ms | projection ms (guess + solve) | "
              "speed-up vs zero | speed-up vs exact | step ms | unconverged solves |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (warmstart::PreconditionerType preconditioner : settings.preconditioners) {
    for (double rtol : settings.tolerances) {
      rod::SimulatorOptions options =
          CgOptions(settings.base, rtol, warmstart::StoppingPolicy::kPerStep);
      options.solver.preconditioner = preconditioner;
      std::vector<RunStats> sums(guesses.size());
      for (const StudyCase& study : cases) {
        for (size_t g = 0; g < guesses.size(); ++g) {
          Accumulate(Measure(study, options, guesses[g], steps), 1.0 / cases.size(), &sums[g]);
        }
      }
      for (size_t g = 0; g < guesses.size(); ++g) {
        const RunStats& run = sums[g];
        // "-" when the diagnostic pass had no exact solve (a failed factorisation).
        char energy[32] = "-";
        if (run.relative_energy_error > 0) {
          std::snprintf(energy, sizeof(energy), "%.2e", run.relative_energy_error);
        }
        std::printf("| %s | %.0e | %s | %.1f | %.1f | %.2f | %s | %.4f | %.4f | %.2f | %.2f | "
                    "%.4f | %d |%s\n",
                    warmstart::PreconditionerTypeToString(preconditioner), rtol,
                    guesses[g].label.c_str(), run.iterations, run.first_iterations,
                    run.iterations / sums[0].iterations, energy, run.guess_ms,
                    run.projection_ms(), sums[0].projection_ms() / run.projection_ms(),
                    exact.projection_ms() / run.projection_ms(), run.step_ms, run.unconverged,
                    run.finite ? "" : " NOT FINITE");
        std::fflush(stdout);
      }
    }
  }
}

// The first runs of a process are slower (first touch of memory, caches, clock ramp-up) and would
// inflate whichever configuration a study times first: a short throwaway run of each kind first.
void WarmUp(const Settings& settings) {
  const StudyCase model = BuildModel({PaperRod(rod::Scenario::kBendingRod, 30)}, Gravity());
  rod::SimulatorOptions direct = CgOptions(settings.base, 1e-8, warmstart::StoppingPolicy::kPerStep);
  direct.solver.type = rod::ProjectionSolverType::kDirect;
  Run(model, direct, {"direct"}, 50, false);
  Run(model, CgOptions(settings.base, 1e-6, warmstart::StoppingPolicy::kPerStep), {"zero"}, 50, false);
  for (const rod::RodNetwork& network : settings.models) {
    Run(model, CgOptions(settings.base, 1e-6, warmstart::StoppingPolicy::kPerStep),
        {"learned", warmstart::WarmStartType::kZero, &network}, 50, false);
  }
}

}  // namespace

int Evaluate(int argc, char** argv) {
  auto flags = ParseFlags(argc, argv, 2,
                          {"--study", "--models", "--scenario", "--scene", "--scenes", "--seed",
                           "--steps", "--segments", "--tolerances", "--stopping", "--csv",
                           "--preconditioners", "--learned-outer-iterations",
                           "--multiplier-warm-start", "--step-models", "--tolerance-reference"},
                          {"--step-oracle"});
  Settings settings;
  const std::string study = flags.count("--study") ? flags["--study"] : "";
  const std::vector<std::string> studies = {"heldout", "scene", "discretization", "temporal",
                                            "stability", "architecture", "pareto", "assemblies"};
  if (std::find(studies.begin(), studies.end(), study) == studies.end()) {
    throw UsageError("--study: '" + study +
                     "' is not one of heldout, scene, discretization, temporal, stability, "
                     "architecture, pareto, assemblies");
  }
  if (study == "assemblies") {
    if (flags.count("--scenario")) {
      if (flags["--scenario"] != "tree" && flags["--scenario"] != "net") {
        throw UsageError("--scenario: '" + flags["--scenario"] +
                         "' is not an assembly scenario (tree, net) for --study assemblies");
      }
      settings.assembly_scenario = flags["--scenario"];
    }
  } else if (flags.count("--scenario") &&
             !rod::ParseScenario(flags["--scenario"], &settings.scenario)) {
    throw UsageError("--scenario: '" + flags["--scenario"] + "' is not one of bending_rod, helix");
  }
  if (flags.count("--preconditioners")) {
    if (study != "assemblies") throw UsageError("--preconditioners belongs to --study assemblies");
    settings.preconditioners.clear();
    for (const std::string& item : SplitList(flags["--preconditioners"])) {
      warmstart::PreconditionerType type;
      if (!warmstart::ParsePreconditionerType(item, &type) ||
          (type != warmstart::PreconditionerType::kJacobi &&
           type != warmstart::PreconditionerType::kBlockJacobi)) {
        throw UsageError("--preconditioners: '" + item + "' is not one of jacobi, block_jacobi");
      }
      settings.preconditioners.push_back(type);
    }
    if (settings.preconditioners.empty()) throw UsageError("--preconditioners: empty list");
  }
  if (flags.count("--learned-outer-iterations")) {
    if (study != "heldout" && study != "scene") {
      throw UsageError("--learned-outer-iterations belongs to --study heldout and scene");
    }
    settings.learned_outer_iterations.clear();
    for (const std::string& item : SplitList(flags["--learned-outer-iterations"])) {
      rod::OuterIterationSet served;
      std::string error;
      if (!rod::ParseOuterIterationSet("--learned-outer-iterations", item, &served, &error)) {
        throw UsageError(error);
      }
      settings.learned_outer_iterations.push_back(served);
    }
    if (settings.learned_outer_iterations.empty()) {
      throw UsageError("--learned-outer-iterations: empty list");
    }
  }
  const std::string models = flags.count("--models") ? flags["--models"] : "models/bending.json";
  for (const std::string& path : SplitList(models)) {
    settings.models.push_back(LoadModelForRole("--models", path, /*step_start=*/false));
    settings.model_paths.push_back(path);
  }
  if (flags.count("--multiplier-warm-start") || flags.count("--step-models") ||
      flags.count("--tolerance-reference") || flags.count("--step-oracle")) {
    if (study != "heldout" && study != "scene") {
      throw UsageError("--multiplier-warm-start, --step-models, --step-oracle and "
                       "--tolerance-reference belong to --study heldout and scene");
    }
  }
  settings.step_oracle_rows = flags.count("--step-oracle") > 0;
  if (flags.count("--tolerance-reference")) {
    if (!flags.count("--multiplier-warm-start") && !flags.count("--step-models") &&
        !settings.step_oracle_rows) {
      throw UsageError("--tolerance-reference needs --multiplier-warm-start, --step-models or "
                       "--step-oracle");
    }
    settings.cold_tolerances.clear();
    for (const std::string& item : SplitList(flags["--tolerance-reference"])) {
      if (item != "warm" && item != "cold") {
        throw UsageError("--tolerance-reference: '" + item + "' is not one of warm, cold");
      }
      settings.cold_tolerances.push_back(item == "cold");
    }
    if (settings.cold_tolerances.empty()) throw UsageError("--tolerance-reference: empty list");
  }
  if (flags.count("--multiplier-warm-start")) {
    if (flags["--multiplier-warm-start"] != "all") {
      throw UsageError("--multiplier-warm-start: '" + flags["--multiplier-warm-start"] +
                       "' is not all (the rows without it are the default ones)");
    }
    settings.previous_multiplier_rows = true;
  }
  if (flags.count("--step-models")) {
    for (const std::string& path : SplitList(flags["--step-models"])) {
      settings.step_models.push_back(LoadModelForRole("--step-models", path, /*step_start=*/true));
      settings.step_model_paths.push_back(path);
    }
    if (settings.step_models.empty()) throw UsageError("--step-models: empty list");
  }
  if (flags.count("--scenes")) settings.num_scenes = ParseInt("--scenes", flags["--scenes"], 1, 100000);
  if (flags.count("--seed")) {
    settings.seed = static_cast<uint64_t>(ParseInt("--seed", flags["--seed"], 0, 2'000'000'000));
  }
  if (flags.count("--steps")) settings.steps = ParseInt("--steps", flags["--steps"], 1, 10'000'000);
  if (flags.count("--segments")) {
    for (const std::string& item : SplitList(flags["--segments"])) {
      settings.segments.push_back(ParseInt("--segments", item, 2, 100000));
    }
  }
  if (flags.count("--tolerances")) {
    settings.tolerances.clear();
    for (const std::string& item : SplitList(flags["--tolerances"])) {
      settings.tolerances.push_back(ParseDouble("--tolerances", item, 0, 1));
    }
    if (settings.tolerances.empty()) throw UsageError("--tolerances: empty list");
  }
  if (flags.count("--stopping")) {
    settings.stopping.clear();
    for (const std::string& item : SplitList(flags["--stopping"])) {
      warmstart::StoppingPolicy policy;
      if (!warmstart::ParseStoppingPolicy(item, &policy)) {
        throw UsageError("--stopping: '" + item + "' is not one of per_step, per_system, "
                         "eisenstat_walker");
      }
      settings.stopping.push_back(policy);
    }
    if (settings.stopping.empty()) throw UsageError("--stopping: empty list");
  }
  if (flags.count("--csv")) settings.csv_path = flags["--csv"];
  // Under mpiexec the held-out scenes are shared by the ranks (MeasureShardedModels) and rank 0
  // alone prints; the other studies run one scene at a time and stay serial.
  if (World().size > 1) {
    if (study != "heldout") {
      throw UsageError("mpiexec -n " + std::to_string(World().size) + " rodsim evaluate --study " +
                       study + ": only --study heldout runs over several ranks");
    }
    if (World().rank != 0 && std::freopen("/dev/null", "w", stdout) == nullptr) {
      throw UsageError("cannot silence the standard output of rank " + std::to_string(World().rank));
    }
  }
  WarmUp(settings);
  if (study == "heldout") {
    const int steps = settings.steps > 0 ? settings.steps : 50;
    GuessStudy(settings, HeldOutModels(settings), steps,
               std::to_string(settings.num_scenes) + " held-out " +
                   rod::ScenarioToString(settings.scenario) + " scenes (Table 1, seed " +
                   std::to_string(settings.seed) + ")");
  } else if (study == "scene") {
    if (!flags.count("--scene")) throw UsageError("--scene FILE is required for study scene");
    rod::Scene scene;
    std::string error;
    if (!rod::LoadSceneFile(flags["--scene"], &scene, &error)) throw UsageError(error);
    const int steps = settings.steps > 0 ? settings.steps : scene.num_steps;
    settings.base = scene.simulator;  // the scene's time step and outer iterations
    // The scene as it is (its contacts too); each run takes the study's projection options.
    std::vector<StudyCase> cases(1);
    cases[0] = BuildModel(scene.rods, scene.effects, scene.junctions);
    cases[0].scene = scene;
    GuessStudy(settings, cases, steps, flags["--scene"]);
  } else if (study == "discretization") {
    DiscretizationStudy(settings);
  } else if (study == "temporal") {
    TemporalStudy(settings);
  } else if (study == "stability") {
    StabilityStudy(settings);
  } else if (study == "pareto") {
    ParetoStudy(settings);
  } else if (study == "assemblies") {
    const int steps = settings.steps > 0 ? settings.steps : 50;
    if (flags.count("--scene")) {
      rod::Scene scene;
      std::string error;
      if (!rod::LoadSceneFile(flags["--scene"], &scene, &error)) throw UsageError(error);
      // The scene's time step, the study's 4 outer iterations (those of the training data).
      settings.base.time_step_in_seconds = scene.simulator.time_step_in_seconds;
      std::vector<StudyCase> cases(1);
      cases[0] = BuildModel(scene.rods, scene.effects, scene.junctions);
      cases[0].scene = scene;
      AssemblyStudy(settings, cases, steps, flags["--scene"]);
    } else {
      AssemblyStudy(settings, HeldOutAssemblies(settings), steps,
                    std::to_string(settings.num_scenes) + " held-out " +
                        settings.assembly_scenario + "s (seed " + std::to_string(settings.seed) +
                        ")");
    }
  } else {
    ArchitectureStudy(settings);
  }
  return 0;
}

}  // namespace rodsim
