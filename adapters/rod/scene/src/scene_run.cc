// The run loop of a scene and its summary and trajectory JSON (see scene_run.h).
#include "rod/scene_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "warmstart/inner_stopping.h"

namespace rod {
namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

Json ToJson(const Vector3& v) { return Json::array({v.x(), v.y(), v.z()}); }

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The stages by the names of the summary's "seconds" (the older keys first: contacts is the sum
// of detect, contact_projection and post_stabilize).
std::vector<std::pair<const char*, double>> NamedStages(const StageSeconds& s) {
  return {{"predict", s.predict},
          {"guess", s.guess},
          {"assemble", s.assemble},
          {"solve", s.solve},
          {"contacts", s.contacts()},
          {"velocity", s.velocity},
          {"measure", s.measure},
          {"detect", s.detect},
          {"contact_projection", s.contact_projection},
          {"post_stabilize", s.post_stabilize}};
}

// The contact stage split into detection, projection and restitution (totals over the run), with
// the candidate and active-contact counts; null when the scene has no contacts.
Json ContactsJson(const RodContactHandler* contacts) {
  if (contacts == nullptr) return nullptr;
  const ContactStatistics& s = contacts->statistics();
  return {{"seconds", {{"detection", s.total_detection_seconds},
                       {"projection", s.total_projection_seconds},
                       {"restitution", s.total_restitution_seconds}}},
          {"ground_candidates", s.total_ground_candidates},
          {"rod_candidates", s.total_rod_candidates},
          {"active_ground_contacts", s.total_active_ground_contacts},
          {"active_rod_contacts", s.total_active_rod_contacts},
          // Coupled: contacts (rod pairs, ground end points) that pushed at the end of a step,
          // those of them that pushed at the end of the step before (same contact by key), and
          // the candidates started from a previous value (solver.multiplier_warm_start).
          {"final_contacts", s.total_final_contacts},
          {"persistent_contacts", s.total_persistent_contacts},
          {"recalled_contacts", s.total_recalled_contacts}};
}

}  // namespace

SceneRunRecorder::SceneRunRecorder(const SceneStepper& stepper, const RodState& state,
                                   bool keep_frames)
    : keep_frames_(keep_frames) {
  const RodModel& model = stepper.model();
  initial_lengths_.resize(model.num_rods());
  for (int r = 0; r < model.num_rods(); ++r) {
    initial_lengths_[r] = PolylineLength(RodPolyline(model, state, r));
  }
  run_.max_relative_length_change.assign(model.num_rods(), 0.0);
  AddFrame(stepper, state);
}

void SceneRunRecorder::AddFrame(const SceneStepper& stepper, const RodState& state) {
  if (!keep_frames_) return;
  SceneFrame frame;
  frame.state = state;
  if (stepper.contacts() != nullptr) frame.contacts = stepper.contacts()->ActiveContacts();
  run_.frames.push_back(std::move(frame));
}

void SceneRunRecorder::AddStep(const StepSummary& summary, const SceneStepper& stepper,
                               const RodState& state, bool record_frame) {
  SceneRun& run = run_;
  const RodModel& model = stepper.model();
  const int step = run.num_steps;
  ++run.num_steps;
  run.seconds.Add(summary.seconds);
  run.inner_iterations.push_back(summary.num_inner_iterations);
  run.outer_iterations.push_back(summary.num_outer_iterations);
  run.num_inner_iterations += summary.num_inner_iterations;
  run.num_unconverged_solves += summary.num_unconverged_solves;
  run.num_failed_solves += summary.num_failed_solves;
  run.num_failed_local_solves += summary.num_failed_local_solves;
  run.has_tolerance = summary.has_tolerance;
  if (summary.has_tolerance && !summary.converged) {
    if (run.num_unconverged_steps == 0) run.first_unconverged_step = step;
    ++run.num_unconverged_steps;
  }
  if (!(summary.violation < kDivergedResidual)) {
    if (run.num_diverged_steps == 0) run.first_diverged_step = step;
    ++run.num_diverged_steps;
  }
  if (run.worst_violation_step < 0 || summary.violation > run.worst_violation) {
    run.worst_violation = summary.violation;
    run.worst_violation_step = step;
  }
  run.num_line_search_halvings += summary.num_line_search_halvings;
  run.num_failed_line_searches += summary.num_failed_line_searches;
  run.num_limited_corrections += summary.num_limited_corrections;
  run.num_best_iterate_endings += summary.num_best_iterate_endings;
  run.num_multiplier_warm_starts += summary.num_multiplier_warm_starts;
  run.num_rejected_multiplier_warm_starts += summary.num_rejected_multiplier_warm_starts;
  run.num_multiplier_warm_start_retries += summary.num_multiplier_warm_start_retries;
  if (summary.num_abandoned_attempts > 0) ++run.num_split_steps;
  run.num_abandoned_attempts += summary.num_abandoned_attempts;
  run.num_stalled_projections += summary.num_stalled_projections;
  run.num_missed_contact_endings += summary.num_missed_contact_endings;
  run.num_contact_space_solves += summary.num_contact_space_solves;
  run.num_contact_space_sweeps += summary.num_contact_space_sweeps;
  run.num_unconverged_contact_space_solves += summary.num_unconverged_contact_space_solves;
  run.contact_space_forming_seconds += summary.contact_space_forming_seconds;
  run.contact_space_sweep_seconds += summary.contact_space_sweep_seconds;
  run.substeps.push_back(summary.num_substeps);
  run.residual.push_back(summary.violation);
  run.residuals.push_back(summary.violations);
  run.line_search_halvings.push_back(summary.num_line_search_halvings);
  run.failed_line_searches.push_back(summary.num_failed_line_searches);
  run.limited_corrections.push_back(summary.num_limited_corrections);
  run.converged.push_back(!summary.has_tolerance || summary.converged);
  run.max_constraint_violation =
      std::max(run.max_constraint_violation, summary.max_constraint_violation);
  run.max_stretch_violation = std::max(run.max_stretch_violation, summary.max_stretch_violation);
  run.constraint_violation.push_back(summary.max_constraint_violation);
  run.stretch_violation.push_back(summary.max_stretch_violation);
  run.stage_seconds.push_back(summary.seconds);
  if (stepper.contacts() != nullptr) {
    run.active_contacts.push_back(static_cast<int>(stepper.contacts()->ActiveContacts().size()));
  }
  for (int r = 0; r < model.num_rods(); ++r) {
    const double length = PolylineLength(RodPolyline(model, state, r));
    run.max_relative_length_change[r] =
        std::max(run.max_relative_length_change[r], std::abs(length / initial_lengths_[r] - 1));
  }
  if (!summary.finite) run.finite = false;
  if (record_frame) AddFrame(stepper, state);
}

SceneRun RunScene(SceneStepper& stepper, RodState* state, const SceneRunOptions& options) {
  SceneRunRecorder recorder(stepper, *state, options.keep_frames);
  const Clock::time_point start = Clock::now();
  Clock::time_point last_progress = start;
  const int frame_every = std::max(1, options.frame_every);
  for (int step = 0; step < options.num_steps; ++step) {
    const StepSummary summary = stepper.Step(state);
    // A non-finite state ends the run and is kept; otherwise every k-th step and the last.
    recorder.AddStep(summary, stepper, *state,
                     !summary.finite || (step + 1) % frame_every == 0 ||
                         step + 1 == options.num_steps);
    if (!summary.finite) break;
    if (options.progress && SecondsSince(last_progress) > options.progress_interval_seconds) {
      options.progress(step + 1, options.num_steps, SecondsSince(start));
      last_progress = Clock::now();
    }
  }
  SceneRun run = std::move(recorder.run());
  run.total_seconds = SecondsSince(start);
  return run;
}

namespace {

// The sparse factorisation's fill and time (CHOLMOD only; null for the other solvers).
Json FactorizationJson(SceneStepper& stepper) {
  FactorizationStatistics statistics;
  if (stepper.xpbd() == nullptr || !stepper.xpbd()->Factorization(&statistics)) return nullptr;
  return {{"factor_nonzeros", statistics.factor_nonzeros},
          {"symbolic_analyses", statistics.num_symbolic_analyses},
          {"factorizations", statistics.num_numeric_factorizations},
          {"reused_factorizations", statistics.num_reused_factorizations},
          {"seconds", statistics.factorization_seconds},
          {"analysis_seconds", statistics.analysis_seconds}};
}

// The most substeps a step can run, over all its attempts: substeps, and when a step is split
// (max_substeps) 2, 4, ... times that, the last attempt with max_substeps.
int AttemptedSubsteps(const SimulatorOptions& options) {
  int total = options.num_substeps;
  for (int k = options.num_substeps; k < options.max_substeps;) {
    k = std::min(2 * k, options.max_substeps);
    total += k;
  }
  return total;
}

}  // namespace

Json SceneRunSummaryJson(const Scene& scene, SceneStepper& stepper, const SceneRun& run,
                         const std::string& model_fallback) {
  const RodModel& model = stepper.model();
  const ProjectionSolverOptions& solver = scene.simulator.solver;
  Json seconds = {{"total", run.total_seconds}};
  for (const auto& [name, value] : NamedStages(run.seconds)) seconds[name] = value;
  std::map<std::string, std::vector<double>> stage_series;
  for (const StageSeconds& step : run.stage_seconds) {
    for (const auto& [name, value] : NamedStages(step)) stage_series[name].push_back(value);
  }
  // 1 / 0 rather than true / false: every series is numeric, so plots and the viewer read it.
  std::vector<int> converged_series(run.converged.begin(), run.converged.end());
  return {
      {"scene", scene.source},
      {"steps", run.num_steps},
      {"time_step", scene.simulator.time_step_in_seconds},
      {"solver", stepper.SolverName()},
      {"solver_type", ProjectionSolverTypeToString(solver.type)},
      {"relative_tolerance", solver.inner.relative_tolerance},
      {"stopping", warmstart::StoppingPolicyToString(solver.inner.policy)},
      {"operator", OperatorFormToString(solver.operator_form)},
      {"warm_start", stepper.WarmStartName()},
      {"model_fallback", model_fallback.empty() ? Json(nullptr) : Json(model_fallback)},
      {"effects", stepper.EffectNames()},
      {"finite", run.finite},
      {"strict", scene.strict},
      {"substeps", scene.simulator.num_substeps},
      {"max_substeps", scene.simulator.max_substeps},
      {"num_rods", model.num_rods()},
      {"num_segments", model.num_segments()},
      {"num_joints", model.num_joints()},
      {"iterations", {{"total", run.num_inner_iterations}, {"per_step", run.inner_iterations}}},
      {"outer_iterations", {{"max_per_step", solver.outer.max_num_outer_iterations *
                                                 AttemptedSubsteps(scene.simulator)},
                            {"per_step", run.outer_iterations}}},
      {"unconverged_solves", run.num_unconverged_solves},
      {"failed_solves", run.num_failed_solves},
      {"failed_local_solves", run.num_failed_local_solves},
      {"convergence",
       {{"constraint_tolerance",
         run.has_tolerance ? Json(solver.outer.violation_tolerance) : Json(nullptr)},
        {"converged", run.Converged()},
        {"unconverged_steps", run.num_unconverged_steps},
        {"first_unconverged_step",
         run.first_unconverged_step >= 0 ? Json(run.first_unconverged_step) : Json(nullptr)},
        {"worst_residual", run.worst_violation},
        // Steps that ended with a scaled residual >= kDivergedResidual (1): diverged, not only
        // unconverged; counted with a fixed count too.
        {"diverged_steps", run.num_diverged_steps},
        {"first_diverged_step",
         run.first_diverged_step >= 0 ? Json(run.first_diverged_step) : Json(nullptr)},
        {"worst_residual_step",
         run.worst_violation_step >= 0 ? Json(run.worst_violation_step) : Json(nullptr)},
        {"line_search_halvings", run.num_line_search_halvings},
        {"failed_line_searches", run.num_failed_line_searches},
        {"limited_corrections", run.num_limited_corrections},
        // Unconverged steps that ended at their best iterate, not their last.
        {"best_iterate_endings", run.num_best_iterate_endings},
        // solver.multiplier_warm_start: steps (substeps) started from the previous step's
        // multipliers, those whose start was undone by the merit safeguard, and steps that did
        // not converge and ran again from the other start.
        {"multiplier_warm_starts", run.num_multiplier_warm_starts},
        {"rejected_multiplier_warm_starts", run.num_rejected_multiplier_warm_starts},
        {"multiplier_warm_start_retries", run.num_multiplier_warm_start_retries},
        // max_substeps: steps that did not converge and ran again with more substeps (the
        // series' "substeps" has what each step ran with), and the attempts they abandoned.
        {"split_steps", run.num_split_steps},
        {"abandoned_attempts", run.num_abandoned_attempts},
        // Projections of those attempts that stopped before their cap because their line
        // search found no decrease 3 times in a row (the attempt gave up early).
        {"stalled_projections", run.num_stalled_projections},
        // Projections that converged on their rows but ended with a contact that was never a
        // candidate overlapping (reported unconverged).
        {"missed_contact_endings", run.num_missed_contact_endings},
        // Per step, the scaled residual of each iterate: the start, then after every correction.
        {"residual_per_iterate", run.residuals}}},
      {"seconds", seconds},
      {"factorization", FactorizationJson(stepper)},
      // solver.contact_solver "contact_space": the projected solves of the contact rows (one
      // per outer iteration with candidates), their Gauss-Seidel sweeps, those stopped at the
      // sweep cap, and the CPU seconds of forming W (S_jj's factor included) and of the sweeps
      // (both inside seconds.solve); null with the active-set loop.
      {"contact_space",
       solver.contact_solver == ContactSolver::kContactSpace
           ? Json{{"solves", run.num_contact_space_solves},
                  {"sweeps", run.num_contact_space_sweeps},
                  {"unconverged_solves", run.num_unconverged_contact_space_solves},
                  {"forming_seconds", run.contact_space_forming_seconds},
                  {"sweep_seconds", run.contact_space_sweep_seconds}}
           : Json(nullptr)},
      {"contacts", ContactsJson(stepper.contacts())},
      {"max_constraint_violation", run.max_constraint_violation},
      {"max_stretch_violation", run.max_stretch_violation},
      {"max_relative_length_change", run.max_relative_length_change},
      // One entry per step: what each step cost and how accurate it ended.
      {"series", {{"inner_iterations", run.inner_iterations},
                  {"outer_iterations", run.outer_iterations},
                  {"residual", run.residual},
                  {"converged", converged_series},
                  {"line_search_halvings", run.line_search_halvings},
                  {"failed_line_searches", run.failed_line_searches},
                  {"limited_corrections", run.limited_corrections},
                  {"substeps", run.substeps},
                  {"max_constraint_violation", run.constraint_violation},
                  {"max_stretch_violation", run.stretch_violation},
                  {"seconds", stage_series},
                  {"active_contacts", stepper.contacts() != nullptr ? Json(run.active_contacts)
                                                                    : Json(nullptr)}}},
  };
}

Json SceneRunTrajectoryJson(const Scene& scene, const RodModel& model, const SceneRun& run) {
  Json rods = Json::array();
  for (int r = 0; r < model.num_rods(); ++r) {
    const RodRange& range = model.rods()[r];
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
  Json frames = Json::array();
  for (const SceneFrame& recorded : run.frames) {
    const RodState& state = recorded.state;
    Json positions = Json::array(), orientations = Json::array();
    for (int r = 0; r < model.num_rods(); ++r) {
      const RodRange& range = model.rods()[r];
      Json rod_positions = Json::array(), rod_orientations = Json::array();
      for (int s = range.first_segment; s < range.first_segment + range.num_segments; ++s) {
        rod_positions.push_back(ToJson(state.positions[s]));
        const Quaternion& q = state.orientations[s];
        rod_orientations.push_back(Json::array({q.w(), q.x(), q.y(), q.z()}));
      }
      positions.push_back(rod_positions);
      orientations.push_back(rod_orientations);
    }
    Json frame = {{"time", state.time}, {"positions", positions}, {"orientations", orientations}};
    if (scene.HasContacts()) {
      Json active = Json::array();
      for (const auto& [a, b] : recorded.contacts) active.push_back(Json::array({a, b}));
      frame["contacts"] = active;
    }
    frames.push_back(std::move(frame));
  }
  Json trajectory = {{"time_step", scene.simulator.time_step_in_seconds},
                     {"rods", rods},
                     {"frames", frames},
                     {"converged", run.Converged()}};
  if (scene.ground) {
    trajectory["ground"] = {{"height", scene.ground->height},
                            {"normal", ToJson(scene.ground->normal.normalized())}};
  }
  return trajectory;
}

}  // namespace rod
