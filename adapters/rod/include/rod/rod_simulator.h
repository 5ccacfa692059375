// The XPBD step of the paper's Algorithm 1 for Cosserat rods, with the projection system solved by
// any warmstart::LinearSolver (or by per-joint nonlinear Gauss-Seidel) and its initial guess formed
// by any warmstart::WarmStart.
//
// Design note. One step runs these stages, each timed separately in the StepSummary:
//   predict   symplectic Euler for v, x, w, q of free segments (effects: gravity, forces);
//   contacts  ContactHandler::GenerateCandidates(p, p*)            (Algorithm 1, line 6);
//   for each outer iteration j (fixed count, or until the violation is below a tolerance):
//     assemble  C, J per joint, M^-1 per segment, S and b = -C - alpha_tilde lambda;
//     guess     the warm start of slot j predicts dlambda (one warm start per outer-iteration
//               slot, so "previous" means the previous step's solve of the same slot);
//     solve     S dlambda = b with the inner stopping policy; then lambda += dlambda,
//               dp = M^-1 J^T dlambda, x += dx, q <- normalize(q + G(q) dphi);
//     contacts  ContactHandler::Project(state)                       (Algorithm 1, line 13);
//   velocity  v = (x - x_old) / h, w = 2 Im(q conj(q_old)) / h, then damping.
// The inner stopping policy decides the target of each solve: per_system uses rtol ||b_j|| (the
// paper's setting); per_step (the default) uses rtol ||b_0|| for j = 0 and keeps that absolute
// target for the later outer iterations, whose right-hand sides are corrections of the first, so
// no iterations are spent on corrections already below the step's accuracy; eisenstat_walker uses
// the forcing term eta_j = gamma (||b_j|| / ||b_{j-1}||)^2 (Eisenstat-Walker choice 2,
// safeguarded, eta_0 = eta_max), floored by the per_step target. docs/rod_simulator.md has what
// each costs and keeps. A warm start that implements RodContextConsumer receives the
// model, the current state and the outer-iteration index before every prediction (the hook for a
// learned warm start); others see only the operator and the right-hand side.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "rod/block_tridiagonal_solver.h"
#include "rod/projection_system.h"
#include "rod/rod_model.h"
#include "rod/rod_state.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/linear_solver.h"
#include "warmstart/preconditioner.h"
#include "warmstart/warm_start.h"

namespace rod {

enum class ProjectionSolverType {
  kConjugateGradient,  ///< "cg"
  kGaussSeidel,        ///< "gauss_seidel" (block 6x6, forward sweeps)
  kCholmod,            ///< "cholmod" (simplicial)
  kDirect,             ///< "direct": BlockTridiagonalSolver
  kXpbdGaussSeidel,    ///< "xpbd_gauss_seidel": per-joint nonlinear Gauss-Seidel, no S
  /// "ceres": the whole step as nonlinear least squares (RodCeresStepper, target rod_ceres);
  /// RodSimulator rejects it, rodsim runs the Ceres stepper instead.
  kCeres,
  /// "guess_only": no solve; the warm start's guess is applied as the correction (reported as
  /// unconverged, 0 iterations). Only for the paper's end-to-end comparison (Figure 7 b, rodsim
  /// evaluate --study stability), where a network replaces the solver; never a way to simulate,
  /// so scenes and --solver cannot select it (ParseProjectionSolverType does not accept it).
  kGuessOnly,
};
const char* ProjectionSolverTypeToString(ProjectionSolverType type);
bool ParseProjectionSolverType(const std::string& name, ProjectionSolverType* type);

/// Where each Ceres solve of the "ceres" step starts (RodCeresStepper, rod_ceres_step.h).
enum class RodCeresStart {
  kInertialPrediction,  ///< "inertial": p* (the cold start).
  kPreviousSolution,    ///< "previous": the last step's solution (PreviousSolutionWarmStart).
  kExtrapolation,       ///< "extrapolation": 2 p_n - p_{n-1} (ExtrapolationWarmStart, order 1).
  kPreviousCorrection,  ///< "previous_correction": p* + the last step's correction p - p*.
  /// "predicted_correction": p* + the dp given by set_predicted_correction (e.g. a network);
  /// falls back to p* when none was given for this step.
  kPredictedCorrection,
};
const char* RodCeresStartToString(RodCeresStart start);
bool ParseRodCeresStart(const std::string& name, RodCeresStart* start);

enum class StoppingPolicy { kPerSystem, kPerStep, kEisenstatWalker };
const char* StoppingPolicyToString(StoppingPolicy policy);
bool ParseStoppingPolicy(const std::string& name, StoppingPolicy* policy);

/// Type "ceres" only (scene object "solver": {"ceres": {...}}): the nonlinear solver's options by
/// name, so that the rod library needs no Ceres headers; rodsim converts them for
/// RodCeresStepper (the names are warmstart_ceres's, checked by a rod_ceres test).
struct RodCeresSolverOptions {
  std::string trust_region = "levenberg_marquardt";
  std::string linear_solver = "sparse_normal_cholesky";
  int max_iterations = 50;            ///< >= 1.
  double function_tolerance = 1e-10;  ///< in (0, 1).
};
/// The names the scene accepts for RodCeresSolverOptions.
const std::vector<std::string>& RodCeresTrustRegionNames();
const std::vector<std::string>& RodCeresLinearSolverNames();

struct ProjectionSolverOptions {
  ProjectionSolverType type = ProjectionSolverType::kConjugateGradient;
  warmstart::PreconditionerType preconditioner = warmstart::PreconditionerType::kJacobi;
  double relative_tolerance = 1e-6;  ///< rtol of the inner solves, in [0, 1).
  int max_num_iterations = 1000;     ///< Inner iterations per solve, >= 1.
  int max_num_outer_iterations = 4;  ///< K of Algorithm 1, in [1, 1000].
  /// > 0: stop the outer loop once max |C + alpha_tilde lambda| is below it (checked after each
  /// outer iteration, at most max_num_outer_iterations); 0: always run all of them.
  double constraint_tolerance = 0.0;
  StoppingPolicy stopping = StoppingPolicy::kPerStep;
  /// kBlocks: the 6x6 block SpMV is 3.7x faster than CSR at N = 1000 (bench/rod) and the CSR
  /// matrix is still there for solvers that need entries.
  OperatorForm operator_form = OperatorForm::kBlocks;
  double eisenstat_walker_gamma = 0.9;         ///< in (0, 1].
  double eisenstat_walker_max_forcing = 1e-1;  ///< eta_max in (0, 1).
  /// Type "ceres" only: the start of each solve (scene key "start").
  RodCeresStart ceres_start = RodCeresStart::kPreviousCorrection;
  RodCeresSolverOptions ceres;
  bool IsValid(std::string* error) const;
};

struct SimulatorOptions {
  double time_step_in_seconds = 0.02;  ///< h > 0.
  ProjectionSolverOptions solver;
  warmstart::ClassicalWarmStartOptions warm_start;
  bool IsValid(std::string* error) const;
};

/// What the step gives a state-aware (learned) warm start before each prediction.
struct RodStepContext {
  const RodModel* model = nullptr;
  const RodState* state = nullptr;  ///< The current iterate p_j, lambda_j (not yet corrected).
  const RodState* previous_state = nullptr;  ///< The state at the start of the step.
  int outer_iteration = 0;
  double time_step_in_seconds = 0;
};

/// Mix-in for warm starts that need the rod state (e.g. a graph network): the simulator calls
/// SetRodContext right before PredictGuess. The pointers stay valid, and the state unchanged,
/// until the ObserveSolution of the same solve returns (the correction is applied after it).
class RodContextConsumer {
 public:
  virtual ~RodContextConsumer() = default;
  virtual void SetRodContext(const RodStepContext& context) = 0;
};

/// Contacts slot in here (Algorithm 1, lines 6 and 13). Not implemented in this issue.
class ContactHandler {
 public:
  virtual ~ContactHandler() = default;
  /// Line 6: collision candidates from the old and the predicted state.
  virtual void GenerateCandidates(const RodModel& model, const RodState& old_state,
                                  const RodState& predicted_state) = 0;
  /// Line 13: projects the contact constraints on the current iterate.
  virtual void Project(const RodModel& model, double time_step_in_seconds, RodState* state) = 0;
  /// After the velocity update of the same step (e.g. restitution, which changes v and w only).
  /// `old_state` is the state at the start of the step. Default: nothing.
  virtual void AfterVelocityUpdate(const RodModel& model, const RodState& old_state,
                                   double time_step_in_seconds, RodState* state) {
    (void)model, (void)old_state, (void)time_step_in_seconds, (void)state;
  }
  /// The effect names the simulator summary lists for this handler.
  virtual std::vector<std::string> EffectNames() const { return {"contacts"}; }
};

struct StageSeconds {
  double predict = 0, guess = 0, assemble = 0, solve = 0, contacts = 0, velocity = 0;
  /// The end-of-step constraint evaluation for the summary (and the outer-loop test).
  double measure = 0;
  double Total() const {
    return predict + guess + assemble + solve + contacts + velocity + measure;
  }
  void Add(const StageSeconds& other);
};

struct StepSummary {
  int num_outer_iterations = 0;
  int num_inner_iterations = 0;  ///< Summed over outer iterations.
  std::vector<int> inner_iterations_per_outer;
  std::vector<double> rhs_norms;  ///< ||b_j|| per outer iteration.
  int num_failed_solves = 0;      ///< Solves whose result was not usable (dlambda set to 0).
  int num_unconverged_solves = 0;
  /// max over rows of |C + alpha_tilde lambda| at the end of the step (stretch rows m,
  /// bend-twist rows 1/m); the nonlinear XPBD residual.
  double max_constraint_violation = 0;
  double max_stretch_violation = 0;  ///< m, max |C_stretch| at the end of the step.
  bool finite = true;
  StageSeconds seconds;
};

class RodSimulator {
 public:
  /// Keeps a reference to `model` (must outlive the simulator). Options must be valid (checked
  /// with Create).
  static std::unique_ptr<RodSimulator> Create(const RodModel& model,
                                              const SimulatorOptions& options,
                                              std::string* error);

  /// Advances `state` by one time step. Never throws; numerical trouble is in the summary.
  StepSummary Step(RodState* state);

  /// Optional; not owned. Adds "contacts" to the effects.
  void set_contact_handler(ContactHandler* handler) { contact_handler_ = handler; }
  /// Replaces the warm start of every outer-iteration slot by one shared instance (not owned);
  /// for warm starts that are not classical (e.g. learned). nullptr restores the classical ones.
  void set_warm_start(warmstart::WarmStart* warm_start) { external_warm_start_ = warm_start; }

  const RodModel& model() const { return model_; }
  const SimulatorOptions& options() const { return options_; }
  /// The effects that run in each step ("gravity", "damping", "external_forces", "contacts").
  std::vector<std::string> EffectNames() const;
  std::string SolverName() const;
  std::string WarmStartName() const;
  /// The last assembled system (for tests and adapters).
  const ProjectionSystem& system() const { return system_; }
  const warmstart::SolveSummary& last_solve_summary() const { return last_summary_; }

  /// The residual vector C(p) + alpha_tilde lambda of the state (6 per joint) for time step h.
  static void ConstraintResidual(const RodModel& model, const RodState& state,
                                 double time_step_in_seconds, Eigen::VectorXd* residual);

 private:
  RodSimulator(const RodModel& model, const SimulatorOptions& options);
  void Predict(RodState* state);
  void Linearize(const RodState& state);  // C, J, M^-1 and b
  void ApplyCorrection(const warmstart::Vector& delta_lambda, RodState* state);
  int XpbdGaussSeidelSweep(RodState* state);
  void UpdateVelocities(RodState* state);
  warmstart::WarmStart* WarmStartForSlot(int outer_iteration);

  const RodModel& model_;
  SimulatorOptions options_;
  std::unique_ptr<warmstart::LinearSolver> solver_;
  std::vector<std::unique_ptr<warmstart::WarmStart>> warm_starts_;
  warmstart::WarmStart* external_warm_start_ = nullptr;
  ContactHandler* contact_handler_ = nullptr;
  ProjectionSystem system_;
  warmstart::SolveSummary last_summary_;
  RodState old_state_;
  std::vector<Vector6> values_;
  std::vector<Matrix6> jacobians_a_, jacobians_b_, inverse_masses_;
  warmstart::Vector rhs_, delta_lambda_, residual_;
  std::vector<Vector6> segment_corrections_;
  std::vector<Vector3> segment_forces_, segment_torques_;  // external force effect, world
};

}  // namespace rod
