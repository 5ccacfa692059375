// The XPBD step (Algorithm 1) as a pipeline of stages with a pluggable projection strategy; see
// the design note in rod/rod_simulator.h.
#include "rod/rod_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "rod/block_tridiagonal_solver.h"
#include "rod/projection_strategies.h"
#include "rod/rod_kernels.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/enum_names.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/scoped_timer.h"

namespace rod {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// Always-on check for programming errors (a state that does not belong to the model): aborts
// with file, line and message.
#define ROD_CHECK(condition, message)                                                   \
  do {                                                                                  \
    if (!(condition)) {                                                                 \
      std::fprintf(stderr, "%s:%d: check failed: %s (%s)\n", __FILE__, __LINE__, #condition, \
                   message);                                                            \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

// The end-to-end mode's "solver": keeps the initial guess as the answer and says so.
class GuessOnlySolver final : public warmstart::LinearSolver {
 public:
  std::string Name() const override { return "guess_only"; }
  warmstart::SolverRequirements requirements() const override {
    warmstart::SolverRequirements requirements;
    requirements.needs_symmetric_positive_definite = false;
    return requirements;
  }

 protected:
  void DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::StoppingCriteria&, const warmstart::Bounds*, warmstart::Vector* x,
               warmstart::SolveSummary* summary) override {
    residual_.resize(rhs.size());
    op.Apply(*x, residual_);
    residual_ = rhs - residual_;
    summary->initial_residual_norm = summary->final_residual_norm = residual_.norm();
    summary->SetTermination(warmstart::TerminationType::kMaxIterations,
                            "guess_only: the guess is the answer (no solve)", 0);
  }

 private:
  warmstart::Vector residual_;
};

}  // namespace

const std::vector<std::string>& RodCeresTrustRegionNames() {
  static const std::vector<std::string> names = {"levenberg_marquardt", "dogleg"};
  return names;
}

const std::vector<std::string>& RodCeresLinearSolverNames() {
  static const std::vector<std::string> names = {"dense_qr", "dense_normal_cholesky",
                                                 "sparse_normal_cholesky", "iterative_schur",
                                                 "cgnr"};
  return names;
}

const char* ProjectionSolverTypeToString(ProjectionSolverType type) {
  switch (type) {
    case ProjectionSolverType::kConjugateGradient: return "cg";
    case ProjectionSolverType::kGaussSeidel: return "gauss_seidel";
    case ProjectionSolverType::kCholmod: return "cholmod";
    case ProjectionSolverType::kDirect: return "direct";
    case ProjectionSolverType::kXpbdGaussSeidel: return "xpbd_gauss_seidel";
    case ProjectionSolverType::kCeres: return "ceres";
    case ProjectionSolverType::kGuessOnly: return "guess_only";
  }
  return "unknown";
}

const std::vector<ProjectionSolverType>& SelectableProjectionSolverTypes() {
  static const std::vector<ProjectionSolverType> types = {
      ProjectionSolverType::kConjugateGradient, ProjectionSolverType::kGaussSeidel,
      ProjectionSolverType::kCholmod,           ProjectionSolverType::kDirect,
      ProjectionSolverType::kXpbdGaussSeidel,   ProjectionSolverType::kCeres};
  return types;
}

bool ParseProjectionSolverType(const std::string& name, ProjectionSolverType* type) {
  for (ProjectionSolverType candidate : SelectableProjectionSolverTypes()) {
    if (name == ProjectionSolverTypeToString(candidate)) {
      *type = candidate;
      return true;
    }
  }
  return false;
}

const char* RodCeresStartToString(RodCeresStart start) {
  switch (start) {
    case RodCeresStart::kInertialPrediction: return "inertial";
    case RodCeresStart::kPreviousSolution: return "previous";
    case RodCeresStart::kExtrapolation: return "extrapolation";
    case RodCeresStart::kPreviousCorrection: return "previous_correction";
    case RodCeresStart::kPredictedCorrection: return "predicted_correction";
  }
  return "unknown";
}

const std::vector<RodCeresStart>& AllRodCeresStarts() {
  static const std::vector<RodCeresStart> starts = {
      RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousSolution,
      RodCeresStart::kExtrapolation, RodCeresStart::kPreviousCorrection,
      RodCeresStart::kPredictedCorrection};
  return starts;
}

bool ParseRodCeresStart(const std::string& name, RodCeresStart* start) {
  for (RodCeresStart candidate : AllRodCeresStarts()) {
    if (name == RodCeresStartToString(candidate)) {
      *start = candidate;
      return true;
    }
  }
  return false;
}

std::unique_ptr<warmstart::LinearSolver> CreateProjectionSolver(
    const ProjectionSolverOptions& options) {
  switch (options.type) {
    case ProjectionSolverType::kConjugateGradient: {
      warmstart::ConjugateGradientOptions cg;
      cg.preconditioner = options.preconditioner;
      cg.block_size = 6;
      return std::make_unique<warmstart::ConjugateGradientSolver>(cg);
    }
    case ProjectionSolverType::kGaussSeidel: {
      warmstart::GaussSeidelOptions gs;
      gs.block_size = 6;
      return std::make_unique<warmstart::GaussSeidelSolver>(gs);
    }
    case ProjectionSolverType::kCholmod: {
      warmstart::CholmodOptions cholmod;
      cholmod.factorization = warmstart::CholmodFactorization::kSimplicial;
      return std::make_unique<warmstart::CholmodSolver>(cholmod);
    }
    case ProjectionSolverType::kDirect:
      return std::make_unique<BlockTridiagonalSolver>();
    case ProjectionSolverType::kGuessOnly:
      return std::make_unique<GuessOnlySolver>();
    case ProjectionSolverType::kXpbdGaussSeidel:
    case ProjectionSolverType::kCeres:
      return nullptr;
  }
  return nullptr;
}

bool ProjectionSolverOptions::IsValid(std::string* error) const {
  std::string message;
  if (!outer.IsValid(&message)) return Fail(error, "solver: " + message);
  if (type == ProjectionSolverType::kCeres) {
    // A Ceres choice by name: one of `names`, or an error listing them.
    auto check_name = [&](const char* key, const std::string& name,
                          const std::vector<std::string>& names) {
      if (std::find(names.begin(), names.end(), name) != names.end()) return true;
      std::string allowed;
      for (const std::string& known : names) allowed += (allowed.empty() ? "" : ", ") + known;
      return Fail(error, std::string("solver.ceres.") + key + ": value \"" + name +
                             "\" is not allowed (allowed: " + allowed + ")");
    };
    if (!check_name("trust_region", ceres.trust_region, RodCeresTrustRegionNames()) ||
        !check_name("linear_solver", ceres.linear_solver, RodCeresLinearSolverNames())) {
      return false;
    }
    if (ceres.max_iterations < 1) {
      return Fail(error, "solver.ceres.max_iterations: value " +
                             std::to_string(ceres.max_iterations) + " is out of range (>= 1)");
    }
    if (!(ceres.function_tolerance > 0 && ceres.function_tolerance < 1)) {
      return Fail(error, "solver.ceres.function_tolerance: value " +
                             std::to_string(ceres.function_tolerance) +
                             " is out of range ((0, 1))");
    }
    return true;
  }
  if (!inner.IsValid(&message)) return Fail(error, "solver: " + message);
  if (const auto solver = CreateProjectionSolver(*this); solver != nullptr) {
    if (operator_form == OperatorForm::kMatrixFree && solver->requirements().needs_matrix_entries) {
      return Fail(error, std::string("solver.operator: value \"matrix_free\" is not allowed with ") +
                             solver->Name() +
                             ", which needs the entries of S (allowed: assembled, blocks)");
    }
  }
  return true;
}

bool SimulatorOptions::IsValid(std::string* error) const {
  if (!(time_step_in_seconds > 0) || !std::isfinite(time_step_in_seconds)) {
    return Fail(error, "time_step: value " + std::to_string(time_step_in_seconds) +
                           " is out of range (> 0 s)");
  }
  if (!solver.IsValid(error)) return false;
  std::string message;
  if (!warm_start.IsValid(&message)) return Fail(error, "warm_start: " + message);
  return true;
}

double StageSeconds::Total() const {
  return predict + detect + assemble + guess + solve + contact_projection + velocity +
         post_stabilize + measure;
}

void StageSeconds::Add(const StageSeconds& other) {
  predict += other.predict;
  detect += other.detect;
  assemble += other.assemble;
  guess += other.guess;
  solve += other.solve;
  contact_projection += other.contact_projection;
  velocity += other.velocity;
  post_stabilize += other.post_stabilize;
  measure += other.measure;
}

const RodStepContext* RodContextOf(const warmstart::LinearOperator& op) {
  const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
  if (system == nullptr || system->context().model == nullptr) return nullptr;
  return &system->context();
}

RodSimulator::RodSimulator(const RodModel& model, const SimulatorOptions& options)
    : model_(model), options_(options) {}

RodSimulator::~RodSimulator() = default;

std::unique_ptr<RodSimulator> RodSimulator::Create(const RodModel& model,
                                                   const SimulatorOptions& options,
                                                   std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  const ProjectionSolverOptions& solver = options.solver;
  if (solver.type == ProjectionSolverType::kCeres) {
    Fail(error, "solver.type = ceres is run by RodCeresStepper (rod_ceres_step.h), not by "
                "RodSimulator");
    return nullptr;
  }
  std::unique_ptr<RodSimulator> simulator(new RodSimulator(model, options));
  if (solver.type == ProjectionSolverType::kXpbdGaussSeidel) {
    simulator->projection_ = std::make_unique<NonlinearGaussSeidelProjection>(model, solver.outer);
  } else {
    std::string message;
    auto warm_start = warmstart::CreateOuterIterationWarmStart(
        options.warm_start, solver.outer.max_num_outer_iterations, &message);
    auto stopping = warmstart::CreateInnerStopping(solver.inner, &message);
    if (warm_start == nullptr || stopping == nullptr) {
      Fail(error, message);
      return nullptr;
    }
    auto linearized = std::make_unique<LinearizedProjection>(
        model, CreateProjectionSolver(solver), std::move(stopping), std::move(warm_start),
        solver.outer, solver.operator_form);
    simulator->linearized_ = linearized.get();
    simulator->projection_ = std::move(linearized);
  }
  GatherExternalForces(model, &simulator->segment_forces_, &simulator->segment_torques_);
  return simulator;
}

std::vector<std::string> RodSimulator::EffectNames() const {
  std::vector<std::string> names = model_.EffectNames();
  if (contact_handler_ != nullptr) {
    for (const std::string& name : contact_handler_->EffectNames()) names.push_back(name);
  }
  return names;
}

std::string RodSimulator::SolverName() const { return projection_->SolverName(); }

std::string RodSimulator::WarmStartName() const { return projection_->WarmStartName(); }

void RodSimulator::set_contact_handler(ContactHandler* handler) {
  contact_handler_ = handler;
  projection_->set_contact_handler(handler);
}

void RodSimulator::set_warm_start(warmstart::WarmStart* warm_start) {
  if (linearized_ != nullptr) linearized_->set_warm_start(warm_start);
}

const ProjectionSystem* RodSimulator::system() const {
  return linearized_ != nullptr ? &linearized_->projection_system() : nullptr;
}

const warmstart::SolveSummary& RodSimulator::last_solve_summary() const {
  static const warmstart::SolveSummary kNone;
  return linearized_ != nullptr ? linearized_->last_solve_summary() : kNone;
}

void RodSimulator::UpdateVelocities(RodState* state) const {
  const double h = options_.time_step_in_seconds;
  const double linear_factor = std::max(0.0, 1.0 - h * model_.effects().linear_damping);
  const double angular_factor = std::max(0.0, 1.0 - h * model_.effects().angular_damping);
  for (int s = 0; s < model_.num_segments(); ++s) {
    if (model_.segments()[s].fixed) {
      state->velocities[s].setZero();
      state->angular_velocities[s].setZero();
      continue;
    }
    state->velocities[s] = (state->positions[s] - old_state_.positions[s]) / h;
    Quaternion delta = state->orientations[s] * old_state_.orientations[s].conjugate();
    if (delta.w() < 0) delta.coeffs() *= -1.0;
    state->angular_velocities[s] = (2.0 / h) * delta.vec();
    state->velocities[s] *= linear_factor;
    state->angular_velocities[s] *= angular_factor;
  }
}

void RodSimulator::Measure(const RodState& state, StepSummary* summary) const {
  const double inverse_h2 = 1.0 / (options_.time_step_in_seconds * options_.time_step_in_seconds);
  double max_violation = 0.0, max_stretch = 0.0;
  Vector6 value;
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value, nullptr, nullptr);
    const Vector6 residual =
        value + (joint.compliance * inverse_h2).cwiseProduct(state.multipliers.segment<6>(6 * j));
    max_violation = std::max(max_violation, residual.lpNorm<Eigen::Infinity>());
    max_stretch = std::max(max_stretch, value.head<3>().lpNorm<Eigen::Infinity>());
  }
  summary->max_constraint_violation = max_violation;
  summary->max_stretch_violation = max_stretch;
  summary->finite = IsFinite(state) && std::isfinite(max_violation);
}

StepSummary RodSimulator::Step(RodState* state) {
  const size_t num_segments = static_cast<size_t>(model_.num_segments());
  ROD_CHECK(state != nullptr && state->positions.size() == num_segments &&
                state->orientations.size() == num_segments &&
                state->velocities.size() == num_segments &&
                state->angular_velocities.size() == num_segments &&
                state->multipliers.size() == model_.num_constraint_rows(),
            "the state does not match the model; make it with MakeInitialState(model)");
  StepSummary summary;
  const double h = options_.time_step_in_seconds;
  old_state_ = *state;
  {
    warmstart::ScopedTimer timer(&summary.seconds.predict);
    PredictSegments(model_, h, segment_forces_, segment_torques_, state);
  }
  if (contact_handler_ != nullptr) {
    warmstart::ScopedTimer timer(&summary.seconds.detect);
    contact_handler_->GenerateCandidates(model_, old_state_, *state);
  }
  state->multipliers.setZero();
  RodStepContext context;
  context.model = &model_;
  context.previous_state = &old_state_;
  context.time_step_in_seconds = h;
  projection_->Project(context, state, &summary);
  {
    warmstart::ScopedTimer timer(&summary.seconds.velocity);
    UpdateVelocities(state);
    state->time += h;
  }
  if (contact_handler_ != nullptr) {
    warmstart::ScopedTimer timer(&summary.seconds.post_stabilize);
    contact_handler_->AfterVelocityUpdate(model_, old_state_, h, state);
  }
  {
    warmstart::ScopedTimer timer(&summary.seconds.measure);
    Measure(*state, &summary);
  }
  return summary;
}

}  // namespace rod
