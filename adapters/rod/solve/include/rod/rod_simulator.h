// The XPBD step of the paper's Algorithm 1 for Cosserat rods, as a Stepper: the projection system
// solved by any warmstart::LinearSolver from any warmstart::WarmStart's guess (or per-joint
// nonlinear Gauss-Seidel), contacts through a ContactHandler.
//
// Design note. Step runs the stages of stepper.h (with substeps, all but measure once per substep
// of h / substeps):
//   predict          PredictSegments (symplectic Euler of v, x, w, q of the free segments);
//   detect           ContactHandler::GenerateCandidates(p, p*)      (Algorithm 1, line 6);
//   project          the ProjectionStrategy (projection_strategies.h): by default the linearised
//                    projection, i.e. warmstart's generic outer loop over this rod's
//                    LinearizedProblem (assemble S and b = -C - alpha_tilde lambda, predict the
//                    guess, solve to the inner stopping policy's target, apply the correction,
//                    then ContactHandler::Project, Algorithm 1 line 13); or classic XPBD's
//                    per-joint nonlinear Gauss-Seidel;
//   velocity         v = (x - x_old) / h, w = 2 Im(q conj(q_old)) / h, then damping;
//   post_stabilize   ContactHandler::AfterVelocityUpdate (restitution);
//   measure          one pass over the joints: max |C + alpha_tilde lambda| and max |C_stretch|.
// The inner stopping policies (warmstart/inner_stopping.h) decide the target of each solve;
// docs/rod_simulator.md has what each costs and keeps. The warm start is one per outer
// iteration (warmstart::OuterIterationWarmStart), so "previous" means the previous step's solve
// of the same outer iteration; a learned warm start reads the rod state it needs from the system
// it is asked about (RodContextOf).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rod/contact_handler.h"
#include "rod/projection_system.h"
#include "rod/rod_model.h"
#include "rod/rod_state.h"
#include "rod/step_options.h"
#include "rod/stepper.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/inner_stopping.h"
#include "warmstart/linear_solver.h"
#include "warmstart/outer_loop.h"
#include "warmstart/preconditioner.h"
#include "warmstart/warm_start.h"

namespace rod {

/// The linear solver of a linear projection type (cg, deflated_cg, gauss_seidel, cholmod, direct,
/// guess_only); nullptr for xpbd_gauss_seidel and ceres. Options that fail IsValid give a
/// solver whose solves report kInvalidInput (check them first: CheckSimulatorOptions).
std::unique_ptr<warmstart::LinearSolver> CreateProjectionSolver(
    const ProjectionSolverOptions& options);
/// The same for the systems of `model`: "direct" picks the exact solver for the model's
/// structure (docs/assemblies.md): the chain solver for chains, TreeLdltSolver for loop-free
/// assemblies, the block Cholesky (warmstart::BlockCholeskySolver, symbolic analysis once per
/// structure) for assemblies with loops; with coupled contacts a dispatch per system (chain or
/// tree solver while no contact row is in S, otherwise the block Cholesky for loop-free
/// assemblies and simplicial CHOLMOD for chains). The other types as above.
std::unique_ptr<warmstart::LinearSolver> CreateProjectionSolver(
    const ProjectionSolverOptions& options, const RodModel& model);

/// SimulatorOptions::IsValid and what only a solver knows: a matrix-free operator for a solver
/// that needs the entries of S is refused, the solver named. False with the key named in *error.
bool CheckSimulatorOptions(const SimulatorOptions& options, std::string* error);

/// The step context of `op` if it is a rod ProjectionSystem driven by a step, else nullptr (for
/// warm starts that need the rod state behind a system).
const RodStepContext* RodContextOf(const warmstart::LinearOperator& op);

class ProjectionStrategy;
class LinearizedProjection;

/// What a sparse factorisation of the projection systems cost (the block Cholesky: the
/// assemblies with loops; CHOLMOD: the coupled contact rows, or type cholmod): the fill of L under its fill-reducing ordering and the
/// numeric factorisations' time. Symbolic analyses run once per structure.
/// A factorising projection solver's counters (warmstart::LinearSolver::factorization).
using FactorizationStatistics = warmstart::FactorizationStatistics;

class RodSimulator final : public Stepper {
 public:
  /// Keeps a reference to `model` (must outlive the simulator). nullptr with `error` naming the
  /// option if the options are invalid.
  static std::unique_ptr<RodSimulator> Create(const RodModel& model,
                                              const SimulatorOptions& options,
                                              std::string* error);
  ~RodSimulator() override;

  StepSummary Step(RodState* state) override;
  const RodModel& model() const override { return model_; }
  std::string SolverName() const override;
  std::string WarmStartName() const override;
  /// The model's effects, then the contact handler's.
  std::vector<std::string> EffectNames() const override;

  /// Optional; not owned.
  void set_contact_handler(ContactHandler* handler);
  /// Replaces the per-outer-iteration classical warm start by `warm_start` (not owned; e.g. an
  /// OuterIterationWarmStart with a learned guess in slot 0); nullptr restores the classical one.
  /// Ignored by the nonlinear Gauss-Seidel strategy, which forms no system.
  void set_warm_start(warmstart::WarmStart* warm_start);
  /// The learned whole-step start (LinearizedProjection::set_step_start_predictor; not owned,
  /// nullptr: the previous step's multipliers). Acts only with solver.multiplier_warm_start
  /// "all" and without coupled contacts; ignored by the nonlinear Gauss-Seidel strategy.
  void set_step_start_predictor(warmstart::WarmStart* predictor);
  /// LinearizedProjection::set_tolerance_from_cold_start (default false).
  void set_tolerance_from_cold_start(bool cold);

  const SimulatorOptions& options() const { return options_; }
  /// The substeps of the steps that follow (SimulatorOptions::num_substeps), for a driver that
  /// chooses them step by step (the split-step tests take a split run's choices with it, warm
  /// starts carried over). False with SimulatorOptions::IsValid's `error` (the key named) and
  /// nothing changed if the options would not be valid with it (substeps out of
  /// [1, kMaxNumSubsteps], or max_substeps not above it).
  bool set_num_substeps(int num_substeps, std::string* error);
  /// With `keep`, each step keeps the state after every substep of the attempt it kept
  /// (substep_states(); the last one is the step's end), for callers that judge the motion
  /// substep by substep (bench/contacts/impact_trials: a crossing between two substeps is not
  /// on the straight sweep from the step's start to its end). Off by default: no copies.
  void set_keep_substep_states(bool keep) { keep_substep_states_ = keep; }
  const std::vector<RodState>& substep_states() const { return substep_states_; }
  /// The last assembled system, or nullptr for the nonlinear Gauss-Seidel strategy.
  const ProjectionSystem* system() const;
  /// The last linear solve (empty for the nonlinear Gauss-Seidel strategy).
  const warmstart::SolveSummary& last_solve_summary() const;
  /// The sparse factorisation's statistics when the projection solver is (or dispatched to)
  /// the block Cholesky or CHOLMOD and has factorised at least once; false otherwise.
  bool Factorization(FactorizationStatistics* statistics) const;

 private:
  RodSimulator(const RodModel& model, const SimulatorOptions& options);
  // Split steps: the projection's and the handler's SaveStepStart / RestoreStepStart.
  void SaveStepStart();
  void RestoreStepStart();
  // The step's substeps of h / num_substeps, without the measure stage.
  // One attempt of a step. `may_split_again`: the attempt is not the last one a split step may
  // take, so it stops at its first unconverged substep, and its projections stop once they
  // stall (kStalledLineSearches); the step then runs again with more substeps.
  StepSummary RunSubsteps(int num_substeps, bool may_split_again, RodState* state);
  // Line searches in a row without decrease after which an attempt that can still split gives
  // up. Converging steps have had at most 2 failed line searches (in 41 outer iterations) in the
  // 1,680-segment pile at 2 and 4 substeps; the step that did not converge failed 43 of 50.
  static constexpr int kStalledLineSearches = 3;
  // One (sub)step of h: predict, detect, project, velocity, post-stabilise.
  void Substep(double time_step_in_seconds, RodState* state, StepSummary* summary);
  void UpdateVelocities(double time_step_in_seconds, RodState* state) const;
  void Measure(double time_step_in_seconds, const RodState& state, StepSummary* summary) const;

  const RodModel& model_;
  SimulatorOptions options_;
  std::unique_ptr<ProjectionStrategy> projection_;
  LinearizedProjection* linearized_ = nullptr;  // projection_, when it is the linearised one
  const warmstart::LinearSolver* linear_solver_ = nullptr;  // owned by linearized_
  ContactHandler* contact_handler_ = nullptr;
  RodState old_state_;
  RodState step_start_;  // the state a split step (options_.max_substeps) runs again from
  bool keep_substep_states_ = false;
  std::vector<RodState> substep_states_;  // of the last attempt, when keep_substep_states_
  std::vector<Vector3> segment_forces_, segment_torques_;  // external force effect, world
};

}  // namespace rod
