// Runs a scene's stepper for a number of steps and records what a run reports: per-step series
// (iterations, violations, stage times, contacts), totals, the rods' length change and,
// optionally, trajectory frames; and writes them as the summary and trajectory JSON documented
// in docs/rod_simulator.md. The loop of `rodsim simulate`, usable by any caller.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "rod/rod_state.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "rod/stepper.h"

namespace rod {

/// A step that ends with a scaled residual (StepSummary::violation) of at least this has diverged
/// rather than missed its tolerance: a constraint is off by as much as its segment's length (or
/// by a rotation of about a radian), so the state has left the model. Counted in the summary
/// with or without a tolerance (a fixed count claims no convergence, but a state this far off
/// is still reported).
inline constexpr double kDivergedResidual = 1.0;

struct SceneRunOptions {
  int num_steps = 100;      ///< >= 0.
  bool keep_frames = false;  ///< Record trajectory frames (the initial state is frame 0).
  int frame_every = 1;      ///< >= 1: keep every k-th step's frame (and the last one).
  /// Called about every `progress_interval_seconds` with (steps done, steps total, seconds).
  std::function<void(int, int, double)> progress;
  double progress_interval_seconds = 0.5;
};

/// One recorded instant.
struct SceneFrame {
  RodState state;  ///< Positions, orientations and time (the rest as the step left it).
  /// Contacts that pushed in the step that ended here: (a, b) global segments, b = -1 the ground.
  std::vector<std::pair<int, int>> contacts;
};

struct SceneRun {
  int num_steps = 0;    ///< Steps run (fewer than asked if the state became non-finite).
  bool finite = true;
  double total_seconds = 0;  ///< Wall time of the stepping loop.
  StageSeconds seconds;      ///< Summed over the steps.
  long long num_inner_iterations = 0;
  int num_unconverged_solves = 0;
  int num_failed_solves = 0;
  int num_failed_local_solves = 0;  ///< xpbd_gauss_seidel joints skipped in a sweep.
  double max_constraint_violation = 0;
  double max_stretch_violation = 0;
  std::vector<double> max_relative_length_change;  ///< Per rod, polyline through joint points.
  /// Convergence (StepSummary::violation, converged): steps that ended above the tolerance, the
  /// worst final scaled residual of any step and the step (0-based) it came from.
  bool has_tolerance = false;
  int num_unconverged_steps = 0;
  int first_unconverged_step = -1;
  /// Steps whose final scaled residual is at least kDivergedResidual (or not a number), with or
  /// without a tolerance, and the first of them (-1: none).
  int num_diverged_steps = 0;
  int first_diverged_step = -1;
  double worst_violation = 0;
  int worst_violation_step = -1;
  int num_line_search_halvings = 0;
  int num_failed_line_searches = 0;
  int num_limited_corrections = 0;
  int num_best_iterate_endings = 0;  ///< StepSummary::num_best_iterate_endings, summed.
  /// StepSummary::num_multiplier_warm_starts and num_rejected_multiplier_warm_starts, summed.
  int num_multiplier_warm_starts = 0, num_rejected_multiplier_warm_starts = 0;
  int num_multiplier_warm_start_retries = 0;  ///< StepSummary's, summed.
  /// max_substeps: steps that ran with more substeps than the scene's `substeps` (they were
  /// split), and their abandoned attempts (StepSummary::num_abandoned_attempts, summed).
  int num_split_steps = 0, num_abandoned_attempts = 0;
  /// Of those attempts' projections, the ones that stopped early because they stalled
  /// (StepSummary::num_stalled_projections, summed).
  int num_stalled_projections = 0;
  int num_missed_contact_endings = 0;  ///< StepSummary's, summed.
  /// solver.contact_solver "contact_space": StepSummary's contact-space counts and seconds,
  /// summed.
  long long num_contact_space_solves = 0, num_contact_space_sweeps = 0;
  int num_unconverged_contact_space_solves = 0;
  double contact_space_forming_seconds = 0, contact_space_sweep_seconds = 0;
  /// No step ended above the tolerance (always true without one).
  bool Converged() const { return !has_tolerance || num_unconverged_steps == 0; }
  // Per step.
  std::vector<int> inner_iterations, outer_iterations, active_contacts;
  std::vector<double> constraint_violation, stretch_violation;
  std::vector<double> residual;  ///< StepSummary::violation: the scaled residual at the end.
  std::vector<std::vector<double>> residuals;  ///< StepSummary::violations (per iterate).
  std::vector<int> line_search_halvings, failed_line_searches, limited_corrections;
  std::vector<int> substeps;  ///< StepSummary::num_substeps: what each step ran with.
  std::vector<bool> converged;
  std::vector<StageSeconds> stage_seconds;
  std::vector<SceneFrame> frames;
};

/// Records a run step by step, as RunScene does around each step: for callers that step the
/// stepper themselves (the Python module), so that their summary and trajectory are those RunScene
/// would give. total_seconds is the caller's to set.
class SceneRunRecorder {
 public:
  /// Starts a run at `state`: the rods' initial lengths (for the length change) and, with
  /// keep_frames, frame 0.
  SceneRunRecorder(const SceneStepper& stepper, const RodState& state, bool keep_frames);
  /// Adds the step that just ended in `state` with `summary`: series, totals, length change, and
  /// the frame if `record_frame` (and keep_frames).
  void AddStep(const StepSummary& summary, const SceneStepper& stepper, const RodState& state,
               bool record_frame);
  /// Adds `state` as a frame with the contacts of the stepper's last step (if keep_frames).
  void AddFrame(const SceneStepper& stepper, const RodState& state);

  SceneRun& run() { return run_; }
  const SceneRun& run() const { return run_; }
  bool keep_frames() const { return keep_frames_; }

 private:
  SceneRun run_;
  std::vector<double> initial_lengths_;  // per rod, m
  bool keep_frames_ = false;
};

/// Steps `state` with `stepper` (stops early once the state is non-finite, keeping that frame).
SceneRun RunScene(SceneStepper& stepper, RodState* state, const SceneRunOptions& options);

/// The run summary (docs/rod_simulator.md, "Summary JSON"). `model_fallback` is why a learned
/// model was replaced by the scene's guess (empty: it was not).
nlohmann::json SceneRunSummaryJson(const Scene& scene, SceneStepper& stepper, const SceneRun& run,
                                   const std::string& model_fallback);

/// The trajectory (docs/rod_simulator.md, "Trajectory JSON") of the run's frames.
nlohmann::json SceneRunTrajectoryJson(const Scene& scene, const RodModel& model,
                                      const SceneRun& run);

}  // namespace rod
