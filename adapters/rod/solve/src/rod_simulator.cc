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
#include "rod/tree_ldlt_solver.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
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

// "direct" with coupled contacts: the chain solver while S is block tridiagonal (no active
// contact row), the tree solver while it is a loop-free structure of joints (an assembly without
// loops and without contact rows), otherwise (contact rows make S a general sparse SPD matrix)
// the block Cholesky for assemblies (their loops and contact rows; measured on net.json in
// docs/assemblies.md) and CHOLMOD for chains. All are exact, so the choice changes the cost of a
// step, not its result beyond round-off.
class StructureDispatchSolver final : public warmstart::LinearSolver {
 public:
  explicit StructureDispatchSolver(bool with_tree) : with_tree_(with_tree) {
    if (with_tree) {
      general_ = std::make_unique<warmstart::BlockCholeskySolver>();
    } else {
      warmstart::CholmodOptions cholmod;
      cholmod.factorization = warmstart::CholmodFactorization::kSimplicial;
      general_ = std::make_unique<warmstart::CholmodSolver>(cholmod);
    }
  }
  std::string Name() const override {
    return "direct(" + (with_tree_ ? tree_.Name() : chain_.Name()) + ", " + general_->Name() +
           " with contact rows)";
  }
  warmstart::SolverRequirements requirements() const override {
    warmstart::SolverRequirements requirements;
    requirements.needs_matrix_entries = true;
    requirements.uses_initial_guess = false;
    return requirements;
  }
  /// The general solver's (the chain and tree solvers factorise without fill or analysis).
  const warmstart::FactorizationStatistics* factorization() const override {
    return general_->factorization();
  }

 protected:
  void DoSolve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::StoppingCriteria& criteria, const warmstart::Bounds* bounds,
               warmstart::Vector* x, warmstart::SolveSummary* summary) override {
    const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
    warmstart::LinearSolver* solver = general_.get();
    if (system != nullptr && system->IsBlockTridiagonal()) {
      solver = &chain_;
    } else if (with_tree_ && system != nullptr) {
      if (system->pattern_version() != checked_version_ || system != checked_system_) {
        checked_system_ = system;
        checked_version_ = system->pattern_version();
        loop_free_ = TreeLdltSolver::IsLoopFree(*system);
      }
      if (loop_free_) solver = &tree_;
    }
    *summary = solver->Solve(op, rhs, criteria, x, bounds);
  }

 private:
  bool with_tree_ = false;
  BlockTridiagonalSolver chain_;
  TreeLdltSolver tree_;
  std::unique_ptr<warmstart::LinearSolver> general_;
  const ProjectionSystem* checked_system_ = nullptr;
  int checked_version_ = -1;
  bool loop_free_ = false;
};

}  // namespace

std::unique_ptr<warmstart::LinearSolver> CreateProjectionSolver(
    const ProjectionSolverOptions& options) {
  switch (options.type) {
    case ProjectionSolverType::kConjugateGradient: {
      warmstart::ConjugateGradientOptions cg;
      cg.preconditioner = options.preconditioner;
      cg.block_size = 6;
      return std::make_unique<warmstart::ConjugateGradientSolver>(cg);
    }
    case ProjectionSolverType::kDeflatedConjugateGradient: {
      // The recycled space's fields from the options, the preconditioner as for cg. The solver
      // object lives as long as the simulator, so its space carries over outer iterations and
      // steps; its safeguard drops a space of another size (coupled contact rows).
      warmstart::DeflatedConjugateGradientOptions deflated = options.deflated;
      deflated.preconditioner = options.preconditioner;
      deflated.block_size = 6;
      deflated.record_residual_history = false;
      return std::make_unique<warmstart::DeflatedConjugateGradientSolver>(deflated);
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
    case ProjectionSolverType::kBlockCholesky:
      return std::make_unique<warmstart::BlockCholeskySolver>();
    case ProjectionSolverType::kDirect:
      if (options.contact_projection == ContactProjection::kCoupled) {
        return std::make_unique<StructureDispatchSolver>(/*with_tree=*/false);
      }
      return std::make_unique<BlockTridiagonalSolver>();
    case ProjectionSolverType::kGuessOnly:
      return std::make_unique<GuessOnlySolver>();
    case ProjectionSolverType::kXpbdGaussSeidel:
    case ProjectionSolverType::kCeres:
      return nullptr;
  }
  return nullptr;
}

std::unique_ptr<warmstart::LinearSolver> CreateProjectionSolver(
    const ProjectionSolverOptions& options, const RodModel& model) {
  if (options.type != ProjectionSolverType::kDirect || model.num_junction_joints() == 0) {
    return CreateProjectionSolver(options);
  }
  // The structure of the joints' system decides (SetStructure is cheap next to a step).
  ProjectionSystem system;
  system.Initialize(model, OperatorForm::kBlocks);
  const bool loop_free = TreeLdltSolver::IsLoopFree(system);
  if (options.contact_projection == ContactProjection::kCoupled && loop_free) {
    return std::make_unique<StructureDispatchSolver>(/*with_tree=*/true);
  }
  if (system.IsBlockTridiagonal()) return std::make_unique<BlockTridiagonalSolver>();
  if (loop_free) return std::make_unique<TreeLdltSolver>();
  // Contact rows add couplings but never remove a loop, so an assembly with loops takes the
  // block Cholesky for every system, with or without coupled contact rows, and the summary names
  // the one solver it uses.
  // Loops: the block Cholesky (6x6 kernels, AMD on the block graph; its partition is the
  // system's layout, one block per joint) factorises the nets 4.5-7x faster than simplicial
  // CHOLMOD and 7-20x faster than supernodal from 3,800 to 137,000 rows (docs/assemblies.md,
  // assembly_bench --block).
  return std::make_unique<warmstart::BlockCholeskySolver>();
}

bool CheckSimulatorOptions(const SimulatorOptions& options, std::string* error) {
  if (!options.IsValid(error)) return false;
  const ProjectionSolverOptions& solver = options.solver;
  if (solver.contact_projection == ContactProjection::kCoupled &&
      (solver.type == ProjectionSolverType::kXpbdGaussSeidel ||
       solver.type == ProjectionSolverType::kCeres)) {
    return Fail(error, std::string("solver.contact_projection: value \"coupled\" is not allowed "
                                   "with ") +
                           ProjectionSolverTypeToString(solver.type) +
                           ", which forms no projection system (allowed: alternating)");
  }
  if (solver.multiplier_warm_start == MultiplierWarmStart::kContacts &&
      solver.contact_projection != ContactProjection::kCoupled) {
    return Fail(error, "solver.multiplier_warm_start: value \"contacts\" needs "
                       "solver.contact_projection \"coupled\" (the alternating pass keeps no "
                       "contact multipliers in the system; allowed: none, all)");
  }
  if (solver.contact_solver == ContactSolver::kContactSpace &&
      (solver.contact_projection != ContactProjection::kCoupled ||
       solver.type != ProjectionSolverType::kDirect)) {
    return Fail(error, std::string("solver.contact_solver: value \"contact_space\" needs "
                                   "solver.contact_projection \"coupled\" and solver.type "
                                   "\"direct\" (it factorises the joints' rows exactly; got ") +
                           ContactProjectionToString(solver.contact_projection) + " and " +
                           ProjectionSolverTypeToString(solver.type) +
                           "; allowed otherwise: active_set)");
  }
  if (const auto linear = CreateProjectionSolver(solver); linear != nullptr) {
    if (solver.operator_form == OperatorForm::kMatrixFree &&
        linear->requirements().needs_matrix_entries) {
      return Fail(error, std::string("solver.operator: value \"matrix_free\" is not allowed with ") +
                             linear->Name() +
                             ", which needs the entries of S (allowed: assembled, blocks)");
    }
  }
  return true;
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
  if (!CheckSimulatorOptions(options, error)) return nullptr;
  const ProjectionSolverOptions& solver = options.solver;
  if (solver.type == ProjectionSolverType::kCeres) {
    Fail(error, "solver.type = ceres is run by RodCeresStepper (rod_ceres_step.h), not by "
                "RodSimulator");
    return nullptr;
  }
  if (solver.contact_solver == ContactSolver::kContactSpace && model.num_junction_joints() > 0) {
    Fail(error, "solver.contact_solver: value \"contact_space\" needs a model without junctions "
                "(its solves restricted to one rod use the chain factorisation; this model has " +
                    std::to_string(model.num_junction_joints()) +
                    " junction joints; allowed: active_set)");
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
    auto linear = CreateProjectionSolver(solver, model);
    simulator->linear_solver_ = linear.get();
    auto linearized = std::make_unique<LinearizedProjection>(
        model, std::move(linear), std::move(stopping), std::move(warm_start), solver.outer,
        solver.operator_form);
    // guess_only applies the guess as it is, to measure it: never back to a better iterate.
    linearized->set_end_at_best_iterate(solver.type != ProjectionSolverType::kGuessOnly);
    linearized->set_multiplier_warm_start(solver.multiplier_warm_start);
    linearized->set_contact_solver(solver.contact_solver);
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
  if (linearized_ != nullptr && handler != nullptr &&
      options_.solver.contact_projection == ContactProjection::kCoupled) {
    // A handler that cannot hand out rows keeps its alternating pass.
    linearized_->set_coupled_contacts(handler->SetCoupledContacts(true));
  }
}

bool RodSimulator::set_num_substeps(int num_substeps, std::string* error) {
  SimulatorOptions options = options_;
  options.num_substeps = num_substeps;
  if (!options.IsValid(error)) return false;
  options_.num_substeps = num_substeps;
  return true;
}

void RodSimulator::set_warm_start(warmstart::WarmStart* warm_start) {
  if (linearized_ != nullptr) linearized_->set_warm_start(warm_start);
}

void RodSimulator::set_step_start_predictor(warmstart::WarmStart* predictor) {
  if (linearized_ != nullptr) linearized_->set_step_start_predictor(predictor);
}

void RodSimulator::set_tolerance_from_cold_start(bool cold) {
  if (linearized_ != nullptr) linearized_->set_tolerance_from_cold_start(cold);
}

const ProjectionSystem* RodSimulator::system() const {
  return linearized_ != nullptr ? &linearized_->projection_system() : nullptr;
}

const warmstart::SolveSummary& RodSimulator::last_solve_summary() const {
  static const warmstart::SolveSummary kNone;
  return linearized_ != nullptr ? linearized_->last_solve_summary() : kNone;
}

bool RodSimulator::Factorization(FactorizationStatistics* statistics) const {
  const warmstart::FactorizationStatistics* counters =
      linear_solver_ != nullptr ? linear_solver_->factorization() : nullptr;
  if (counters == nullptr || counters->num_numeric_factorizations == 0) return false;
  *statistics = *counters;
  return true;
}

void RodSimulator::UpdateVelocities(double h, RodState* state) const {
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

void RodSimulator::Measure(double h, const RodState& state, StepSummary* summary) const {
  const double inverse_h2 = 1.0 / (h * h);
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
  int num_substeps = options_.num_substeps;
  const bool may_split = options_.max_substeps > num_substeps;
  if (may_split) {
    step_start_ = *state;
    SaveStepStart();
  }
  StepSummary summary =
      RunSubsteps(num_substeps, may_split && num_substeps < options_.max_substeps, state);
  // A step that did not converge runs again from its start with twice the substeps (the last
  // attempt with max_substeps), until one converges; the step keeps its last attempt, whose
  // handler and warm-start state are the current ones. Small steps converge where one large step
  // does not (Macklin et al. 2019): the prediction is closer to the constraint manifold and a
  // fast contact moves less within each.
  // Each attempt starts from the state and from the memory the first one started from
  // (RestoreStepStart: the multipliers solver.multiplier_warm_start recalls, the coupled
  // contacts' structure), never from an abandoned attempt's: a split step is bit for bit the step
  // a simulator with that many substeps takes from the same state and memory (with an iterative
  // solver, up to its own warm start's guesses, which see every solve; see
  // LinearizedProjection::SaveStepStart). Within an attempt substep k > 1 recalls substep
  // k - 1's multipliers, as every substep of such a simulator does (a substep of h / K is a step
  // of h / K); the first recalls the previous step's last substep, whatever its length (the
  // safeguard undoes a recalled start that is worse than the cold one).
  StepSummary spent;  // the abandoned attempts' counts and times
  while (may_split && summary.has_tolerance && !summary.converged &&
         num_substeps < options_.max_substeps) {
    AddAbandonedAttempt(summary, &spent);
    num_substeps = std::min(2 * num_substeps, options_.max_substeps);
    *state = step_start_;
    RestoreStepStart();
    summary = RunSubsteps(num_substeps, num_substeps < options_.max_substeps, state);
  }
  if (spent.num_abandoned_attempts > 0) {
    AddAbandonedAttempt(spent, &summary);  // the work of every attempt in the kept one's counts
    summary.num_abandoned_attempts = spent.num_abandoned_attempts;
  }
  summary.num_substeps = num_substeps;
  {
    warmstart::ScopedTimer timer(&summary.seconds.measure);
    Measure(options_.time_step_in_seconds / num_substeps, *state, &summary);
  }
  return summary;
}

void RodSimulator::SaveStepStart() {
  projection_->SaveStepStart();
  if (contact_handler_ != nullptr) contact_handler_->SaveStepStart();
}

void RodSimulator::RestoreStepStart() {
  projection_->RestoreStepStart();
  if (contact_handler_ != nullptr) contact_handler_->RestoreStepStart();
}

StepSummary RodSimulator::RunSubsteps(int num_substeps, bool may_split_again, RodState* state) {
  const double h = options_.time_step_in_seconds / num_substeps;
  substep_states_.clear();
  projection_->set_stop_when_stalled(may_split_again ? kStalledLineSearches : 0);
  StepSummary summary;
  Substep(h, state, &summary);
  if (keep_substep_states_) substep_states_.push_back(*state);
  for (int k = 1; k < num_substeps; ++k) {
    // An unconverged substep dooms the attempt: the step runs again with more substeps.
    if (may_split_again && summary.has_tolerance && !summary.converged) break;
    StepSummary substep;
    Substep(h, state, &substep);
    AddSubstep(substep, &summary);
    if (keep_substep_states_) substep_states_.push_back(*state);
  }
  projection_->set_stop_when_stalled(0);
  return summary;
}

void RodSimulator::Substep(double h, RodState* state, StepSummary* summary) {
  old_state_ = *state;
  {
    warmstart::ScopedTimer timer(&summary->seconds.predict);
    PredictSegments(model_, h, segment_forces_, segment_torques_, state);
  }
  if (contact_handler_ != nullptr) {
    warmstart::ScopedTimer timer(&summary->seconds.detect);
    contact_handler_->GenerateCandidates(model_, old_state_, *state);
  }
  state->multipliers.setZero();
  RodStepContext context;
  context.model = &model_;
  context.previous_state = &old_state_;
  context.time_step_in_seconds = h;
  projection_->Project(context, state, summary);
  if (contact_handler_ != nullptr && summary->has_tolerance && summary->converged) {
    // A projection converges on the rows it has: a contact that was never a candidate can still
    // overlap at its end, and then the substep is not a solution of the scene.
    warmstart::ScopedTimer timer(&summary->seconds.detect);
    const double missed = contact_handler_->MissedContactViolation(model_, *state);
    if (missed > options_.solver.outer.violation_tolerance) {
      summary->converged = false;
      summary->violation = std::max(summary->violation, missed);
      ++summary->num_missed_contact_endings;
    }
  }
  {
    warmstart::ScopedTimer timer(&summary->seconds.velocity);
    UpdateVelocities(h, state);
    state->time += h;
  }
  if (contact_handler_ != nullptr) {
    warmstart::ScopedTimer timer(&summary->seconds.post_stabilize);
    contact_handler_->AfterVelocityUpdate(model_, old_state_, h, state);
  }
}

}  // namespace rod
