// The XPBD step (Algorithm 1) with a pluggable projection solver, inner stopping policy and warm
// start; see the design note in rod/rod_simulator.h.
#include "rod/rod_simulator.h"

#include "warmstart/enum_names.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "rod/rod_kernels.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/solve_with_warm_start.h"

namespace rod {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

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

// Gauss-Seidel, incomplete Cholesky and CHOLMOD need the entries of S.
bool NeedsMatrix(const ProjectionSolverOptions& options) {
  return options.type == ProjectionSolverType::kGaussSeidel ||
         options.type == ProjectionSolverType::kCholmod ||
         (options.type == ProjectionSolverType::kConjugateGradient &&
          options.preconditioner == warmstart::PreconditionerType::kIncompleteCholesky);
}

// The end-to-end mode's "solver": keeps the initial guess as the answer and says so.
class GuessOnlySolver final : public warmstart::LinearSolver {
 public:
  warmstart::SolveSummary Solve(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                                warmstart::Vector* x) override {
    warmstart::SolveSummary summary;
    summary.solver = Name();
    if (x->size() != rhs.size()) x->setZero(rhs.size());
    warmstart::Vector residual(rhs.size());
    op.Apply(*x, residual);
    residual = rhs - residual;
    summary.num_iterations = 0;
    summary.initial_residual_norm = summary.final_residual_norm = residual.norm();
    summary.rhs_norm = rhs.norm();
    summary.termination_type = x->allFinite() ? warmstart::TerminationType::kMaxIterations
                                              : warmstart::TerminationType::kNumericalFailure;
    summary.message = "guess_only: the guess is the answer (no solve)";
    return summary;
  }
  std::string Name() const override { return "guess_only"; }
  bool UsesInitialGuess() const override { return true; }
  warmstart::StoppingCriteria stopping_criteria() const override { return criteria_; }
  void SetStoppingCriteria(const warmstart::StoppingCriteria& criteria) override {
    criteria_ = criteria;
  }

 private:
  warmstart::StoppingCriteria criteria_;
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

bool ParseProjectionSolverType(const std::string& name, ProjectionSolverType* type) {
  return warmstart::ParseEnumName(
      name,
      {ProjectionSolverType::kConjugateGradient, ProjectionSolverType::kGaussSeidel,
       ProjectionSolverType::kCholmod, ProjectionSolverType::kDirect,
       ProjectionSolverType::kXpbdGaussSeidel, ProjectionSolverType::kCeres},
      ProjectionSolverTypeToString, type);
}

const char* StoppingPolicyToString(StoppingPolicy policy) {
  switch (policy) {
    case StoppingPolicy::kPerSystem: return "per_system";
    case StoppingPolicy::kPerStep: return "per_step";
    case StoppingPolicy::kEisenstatWalker: return "eisenstat_walker";
  }
  return "unknown";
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

bool ParseRodCeresStart(const std::string& name, RodCeresStart* start) {
  return warmstart::ParseEnumName(
      name,
      {RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousSolution,
       RodCeresStart::kExtrapolation, RodCeresStart::kPreviousCorrection,
       RodCeresStart::kPredictedCorrection},
      RodCeresStartToString, start);
}

bool ParseStoppingPolicy(const std::string& name, StoppingPolicy* policy) {
  return warmstart::ParseEnumName(
      name, {StoppingPolicy::kPerSystem, StoppingPolicy::kPerStep, StoppingPolicy::kEisenstatWalker},
      StoppingPolicyToString, policy);
}

bool ProjectionSolverOptions::IsValid(std::string* error) const {
  // A Ceres choice by name: one of `names`, or an error listing them.
  auto check_name = [&](const char* key, const std::string& name,
                        const std::vector<std::string>& names) {
    if (std::find(names.begin(), names.end(), name) != names.end()) return true;
    std::string allowed;
    for (const std::string& known : names) allowed += (allowed.empty() ? "" : ", ") + known;
    return Fail(error, std::string("solver.ceres.") + key + " = \"" + name + "\" is not one of " +
                           allowed);
  };
  if (!check_name("trust_region", ceres.trust_region, RodCeresTrustRegionNames()) ||
      !check_name("linear_solver", ceres.linear_solver, RodCeresLinearSolverNames())) {
    return false;
  }
  if (ceres.max_iterations < 1) {
    return Fail(error, "solver.ceres.max_iterations = " + std::to_string(ceres.max_iterations) +
                           " is out of range ([1, ...))");
  }
  if (!(ceres.function_tolerance > 0 && ceres.function_tolerance < 1)) {
    return Fail(error, "solver.ceres.function_tolerance = " +
                           std::to_string(ceres.function_tolerance) + " is out of range ((0, 1))");
  }
  if (!(relative_tolerance >= 0 && relative_tolerance < 1)) {
    return Fail(error, "solver.relative_tolerance = " + std::to_string(relative_tolerance) +
                           " is out of range ([0, 1))");
  }
  if (max_num_iterations < 1) {
    return Fail(error, "solver.max_iterations = " + std::to_string(max_num_iterations) +
                           " is out of range (>= 1)");
  }
  if (max_num_outer_iterations < 1 || max_num_outer_iterations > 1000) {
    return Fail(error, "solver.outer_iterations = " + std::to_string(max_num_outer_iterations) +
                           " is out of range ([1, 1000])");
  }
  if (!(constraint_tolerance >= 0) || !std::isfinite(constraint_tolerance)) {
    return Fail(error, "solver.constraint_tolerance must be finite and >= 0");
  }
  if (!(eisenstat_walker_gamma > 0 && eisenstat_walker_gamma <= 1)) {
    return Fail(error, "solver.eisenstat_walker_gamma must be in (0, 1]");
  }
  if (!(eisenstat_walker_max_forcing > 0 && eisenstat_walker_max_forcing < 1)) {
    return Fail(error, "solver.eisenstat_walker_max_forcing must be in (0, 1)");
  }
  if (operator_form == OperatorForm::kMatrixFree && NeedsMatrix(*this)) {
    return Fail(error, std::string("solver.operator = \"matrix_free\" cannot be used with ") +
                           ProjectionSolverTypeToString(type) +
                           " (it needs the entries of S); use \"assembled\" or \"blocks\"");
  }
  return true;
}

bool SimulatorOptions::IsValid(std::string* error) const {
  if (!(time_step_in_seconds > 0) || !std::isfinite(time_step_in_seconds)) {
    return Fail(error, "time_step = " + std::to_string(time_step_in_seconds) +
                           " is out of range (> 0 s)");
  }
  if (!solver.IsValid(error)) return false;
  std::string message;
  if (!warm_start.IsValid(&message)) return Fail(error, "warm_start: " + message);
  return true;
}

void StageSeconds::Add(const StageSeconds& other) {
  predict += other.predict;
  guess += other.guess;
  assemble += other.assemble;
  solve += other.solve;
  contacts += other.contacts;
  velocity += other.velocity;
  measure += other.measure;
}

RodSimulator::RodSimulator(const RodModel& model, const SimulatorOptions& options)
    : model_(model), options_(options) {}

std::unique_ptr<RodSimulator> RodSimulator::Create(const RodModel& model,
                                                   const SimulatorOptions& options,
                                                   std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  std::unique_ptr<RodSimulator> simulator(new RodSimulator(model, options));
  const ProjectionSolverOptions& solver = options.solver;
  switch (solver.type) {
    case ProjectionSolverType::kConjugateGradient: {
      warmstart::ConjugateGradientOptions cg;
      cg.max_num_iterations = solver.max_num_iterations;
      cg.relative_tolerance = solver.relative_tolerance;
      cg.preconditioner = solver.preconditioner;
      cg.block_size = 6;
      simulator->solver_ = std::make_unique<warmstart::ConjugateGradientSolver>(cg);
      break;
    }
    case ProjectionSolverType::kGaussSeidel: {
      warmstart::GaussSeidelOptions gs;
      gs.max_num_iterations = solver.max_num_iterations;
      gs.relative_tolerance = solver.relative_tolerance;
      gs.block_size = 6;
      simulator->solver_ = std::make_unique<warmstart::GaussSeidelSolver>(gs);
      break;
    }
    case ProjectionSolverType::kCholmod: {
      warmstart::CholmodOptions cholmod;
      cholmod.factorization = warmstart::CholmodFactorization::kSimplicial;
      cholmod.relative_tolerance = std::max(solver.relative_tolerance, 1e-12);
      simulator->solver_ = std::make_unique<warmstart::CholmodSolver>(cholmod);
      break;
    }
    case ProjectionSolverType::kDirect: {
      BlockTridiagonalOptions direct;
      direct.relative_tolerance = solver.relative_tolerance;
      simulator->solver_ = std::make_unique<BlockTridiagonalSolver>(direct);
      break;
    }
    case ProjectionSolverType::kXpbdGaussSeidel:
      break;
    case ProjectionSolverType::kGuessOnly:
      simulator->solver_ = std::make_unique<GuessOnlySolver>();
      break;
    case ProjectionSolverType::kCeres:
      Fail(error, "solver.type = ceres is run by RodCeresStepper (rod_ceres_step.h), not by "
                  "RodSimulator");
      return nullptr;
  }
  for (int j = 0; j < solver.max_num_outer_iterations; ++j) {
    std::string message;
    std::unique_ptr<warmstart::WarmStart> warm_start =
        warmstart::CreateClassicalWarmStart(options.warm_start, &message);
    if (warm_start == nullptr) {
      Fail(error, "warm_start: " + message);
      return nullptr;
    }
    simulator->warm_starts_.push_back(std::move(warm_start));
  }
  const int num_segments = model.num_segments();
  const int num_joints = model.num_joints();
  simulator->system_.Initialize(model, solver.operator_form);
  simulator->values_.assign(num_joints, Vector6::Zero());
  simulator->jacobians_a_.assign(num_joints, Matrix6::Zero());
  simulator->jacobians_b_.assign(num_joints, Matrix6::Zero());
  simulator->inverse_masses_.assign(num_segments, Matrix6::Zero());
  simulator->segment_corrections_.assign(num_segments, Vector6::Zero());
  simulator->rhs_ = warmstart::Vector::Zero(6 * num_joints);
  simulator->delta_lambda_ = warmstart::Vector::Zero(6 * num_joints);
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

std::string RodSimulator::SolverName() const {
  if (solver_ == nullptr) return "xpbd_gauss_seidel";
  return solver_->Name();
}

std::string RodSimulator::WarmStartName() const {
  if (solver_ == nullptr || !solver_->UsesInitialGuess()) return "none";
  if (external_warm_start_ != nullptr) return external_warm_start_->Name();
  return warm_starts_.front()->Name();
}

warmstart::WarmStart* RodSimulator::WarmStartForSlot(int outer_iteration) {
  if (external_warm_start_ != nullptr) return external_warm_start_;
  return warm_starts_[std::min<int>(outer_iteration, static_cast<int>(warm_starts_.size()) - 1)]
      .get();
}

void RodSimulator::Predict(RodState* state) {
  PredictSegments(model_, options_.time_step_in_seconds, segment_forces_, segment_torques_, state);
}

void RodSimulator::Linearize(const RodState& state) {
  const double inverse_h2 = 1.0 / (options_.time_step_in_seconds * options_.time_step_in_seconds);
  for (int s = 0; s < model_.num_segments(); ++s) {
    inverse_masses_[s] = InverseMassMatrix(model_.segments()[s], state.orientations[s]);
  }
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &values_[j],
                  &jacobians_a_[j], &jacobians_b_[j]);
    rhs_.segment<6>(6 * j) =
        -values_[j] - (joint.compliance * inverse_h2).cwiseProduct(state.multipliers.segment<6>(6 * j));
  }
}

void RodSimulator::ApplyCorrection(const warmstart::Vector& delta_lambda, RodState* state) {
  state->multipliers += delta_lambda;
  for (Vector6& correction : segment_corrections_) correction.setZero();
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    segment_corrections_[joint.a].noalias() += jacobians_a_[j].transpose() * delta_lambda.segment<6>(6 * j);
    segment_corrections_[joint.b].noalias() += jacobians_b_[j].transpose() * delta_lambda.segment<6>(6 * j);
  }
  for (int s = 0; s < model_.num_segments(); ++s) {
    if (model_.segments()[s].fixed) continue;
    const Vector6 dp = inverse_masses_[s] * segment_corrections_[s];
    state->positions[s] += dp.head<3>();
    ApplyRotation(dp.tail<3>(), &state->orientations[s]);
  }
}

int RodSimulator::XpbdGaussSeidelSweep(RodState* state) {
  const double inverse_h2 = 1.0 / (options_.time_step_in_seconds * options_.time_step_in_seconds);
  Vector6 value;
  Matrix6 jacobian_a, jacobian_b;
  for (int j = 0; j < model_.num_joints(); ++j) {
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state->positions[joint.a], state->orientations[joint.a],
                  state->positions[joint.b], state->orientations[joint.b], &value, &jacobian_a,
                  &jacobian_b);
    const Matrix6 inverse_mass_a = InverseMassMatrix(model_.segments()[joint.a], state->orientations[joint.a]);
    const Matrix6 inverse_mass_b = InverseMassMatrix(model_.segments()[joint.b], state->orientations[joint.b]);
    const Vector6 alpha = joint.compliance * inverse_h2;
    // Products one at a time: Eigen evaluates a fixed-size triple product lazily, 2-5x slower.
    const Matrix6 weighted_a = jacobian_a * inverse_mass_a;
    const Matrix6 weighted_b = jacobian_b * inverse_mass_b;
    Matrix6 local;
    local.noalias() = weighted_a * jacobian_a.transpose();
    local.noalias() += weighted_b * jacobian_b.transpose();
    local.diagonal() += alpha;
    const Vector6 rhs = -value - alpha.cwiseProduct(state->multipliers.segment<6>(6 * j));
    const Eigen::LLT<Matrix6> factor(local);
    if (factor.info() != Eigen::Success) continue;
    const Vector6 delta = factor.solve(rhs);
    if (!delta.allFinite()) continue;
    state->multipliers.segment<6>(6 * j) += delta;
    if (!model_.segments()[joint.a].fixed) {
      const Vector6 dp = weighted_a.transpose() * delta;
      state->positions[joint.a] += dp.head<3>();
      ApplyRotation(dp.tail<3>(), &state->orientations[joint.a]);
    }
    if (!model_.segments()[joint.b].fixed) {
      const Vector6 dp = weighted_b.transpose() * delta;
      state->positions[joint.b] += dp.head<3>();
      ApplyRotation(dp.tail<3>(), &state->orientations[joint.b]);
    }
  }
  return 1;
}

void RodSimulator::UpdateVelocities(RodState* state) {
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

void RodSimulator::ConstraintResidual(const RodModel& model, const RodState& state,
                                      double time_step_in_seconds, Eigen::VectorXd* residual) {
  const double inverse_h2 = 1.0 / (time_step_in_seconds * time_step_in_seconds);
  residual->resize(model.num_constraint_rows());
  Vector6 value;
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value, nullptr, nullptr);
    residual->segment<6>(6 * j) =
        value + (joint.compliance * inverse_h2).cwiseProduct(state.multipliers.segment<6>(6 * j));
  }
}

StepSummary RodSimulator::Step(RodState* state) {
  StepSummary summary;
  const ProjectionSolverOptions& solver_options = options_.solver;
  const double h = options_.time_step_in_seconds;
  const int num_outer = solver_options.max_num_outer_iterations;
  const bool check_violation = solver_options.constraint_tolerance > 0;

  const size_t num_segments = static_cast<size_t>(model_.num_segments());
  ROD_CHECK(state != nullptr && state->positions.size() == num_segments &&
                state->orientations.size() == num_segments &&
                state->velocities.size() == num_segments &&
                state->angular_velocities.size() == num_segments &&
                state->multipliers.size() == model_.num_constraint_rows(),
            "the state does not match the model; make it with MakeInitialState(model)");
  Clock::time_point start = Clock::now();
  old_state_ = *state;
  Predict(state);
  summary.seconds.predict = SecondsSince(start);

  if (contact_handler_ != nullptr) {
    start = Clock::now();
    contact_handler_->GenerateCandidates(model_, old_state_, *state);
    summary.seconds.contacts += SecondsSince(start);
  }
  state->multipliers.setZero();

  double first_rhs_norm = -1;
  double previous_rhs_norm = -1;
  double previous_forcing = solver_options.eisenstat_walker_max_forcing;
  for (int j = 0; j < num_outer && model_.num_joints() > 0; ++j) {
    if (solver_ == nullptr) {
      if (check_violation && j > 0) {
        start = Clock::now();
        ConstraintResidual(model_, *state, h, &residual_);
        summary.seconds.measure += SecondsSince(start);
        if (residual_.lpNorm<Eigen::Infinity>() < solver_options.constraint_tolerance) break;
      }
      start = Clock::now();
      const int sweeps = XpbdGaussSeidelSweep(state);
      summary.seconds.solve += SecondsSince(start);
      summary.num_inner_iterations += sweeps;
      summary.inner_iterations_per_outer.push_back(sweeps);
      ++summary.num_outer_iterations;
    } else {
      start = Clock::now();
      Linearize(*state);
      system_.Assemble(model_, jacobians_a_, jacobians_b_, inverse_masses_, h);
      summary.seconds.assemble += SecondsSince(start);
      const double rhs_norm = rhs_.norm();
      // -b is the residual C + alpha_tilde lambda of the current iterate.
      if (check_violation && rhs_.lpNorm<Eigen::Infinity>() < solver_options.constraint_tolerance) {
        break;
      }
      summary.rhs_norms.push_back(rhs_norm);

      warmstart::StoppingCriteria criteria;
      criteria.max_num_iterations = solver_options.max_num_iterations;
      const double rtol = solver_options.relative_tolerance;
      if (j == 0) first_rhs_norm = rhs_norm;
      switch (solver_options.stopping) {
        case StoppingPolicy::kPerSystem:
          criteria.relative_tolerance = rtol;
          criteria.absolute_tolerance = 0;
          break;
        case StoppingPolicy::kPerStep:
          criteria.relative_tolerance = j == 0 ? rtol : 0.0;
          criteria.absolute_tolerance = j == 0 ? 0.0 : rtol * first_rhs_norm;
          break;
        case StoppingPolicy::kEisenstatWalker: {
          // Choice 2 of Eisenstat & Walker (1996) with their safeguard, capped at eta_max and
          // floored by the per_step target (no solve is asked for more than rtol ||b_0||).
          const double eta_max = solver_options.eisenstat_walker_max_forcing;
          double forcing = eta_max;
          if (j > 0 && previous_rhs_norm > 0) {
            const double ratio = rhs_norm / previous_rhs_norm;
            forcing = solver_options.eisenstat_walker_gamma * ratio * ratio;
            const double safeguard =
                solver_options.eisenstat_walker_gamma * previous_forcing * previous_forcing;
            if (safeguard > 0.1) forcing = std::max(forcing, safeguard);
            forcing = std::min(forcing, eta_max);
          }
          previous_forcing = forcing;
          criteria.relative_tolerance = std::max(forcing, rtol);
          criteria.absolute_tolerance = rtol * first_rhs_norm;
          break;
        }
      }
      previous_rhs_norm = rhs_norm;
      solver_->SetStoppingCriteria(criteria);

      warmstart::WarmStart* warm_start = WarmStartForSlot(j);
      if (auto* consumer = dynamic_cast<RodContextConsumer*>(warm_start)) {
        RodStepContext context;
        context.model = &model_;
        context.state = state;
        context.previous_state = &old_state_;
        context.outer_iteration = j;
        context.time_step_in_seconds = h;
        consumer->SetRodContext(context);
      }
      delta_lambda_.setZero(rhs_.size());
      start = Clock::now();
      last_summary_ = warmstart::SolveWithWarmStart(*solver_, *warm_start, system_, rhs_, &delta_lambda_);
      const double elapsed = SecondsSince(start);
      const double guess_seconds = std::max(0.0, last_summary_.guess_time_in_seconds);
      summary.seconds.guess += guess_seconds;
      const int iterations = std::max(0, last_summary_.num_iterations);
      summary.num_inner_iterations += iterations;
      summary.inner_iterations_per_outer.push_back(iterations);
      ++summary.num_outer_iterations;
      if (!last_summary_.IsConverged()) ++summary.num_unconverged_solves;
      start = Clock::now();
      const bool usable =
          last_summary_.termination_type != warmstart::TerminationType::kInvalidInput &&
          delta_lambda_.size() == rhs_.size() && delta_lambda_.allFinite();
      if (usable) {
        ApplyCorrection(delta_lambda_, state);
      } else {
        ++summary.num_failed_solves;
      }
      summary.seconds.solve += std::max(0.0, elapsed - guess_seconds) + SecondsSince(start);
    }
    if (contact_handler_ != nullptr) {
      start = Clock::now();
      contact_handler_->Project(model_, h, state);
      summary.seconds.contacts += SecondsSince(start);
    }
  }

  start = Clock::now();
  UpdateVelocities(state);
  state->time += h;
  summary.seconds.velocity = SecondsSince(start);
  if (contact_handler_ != nullptr) {
    start = Clock::now();
    contact_handler_->AfterVelocityUpdate(model_, old_state_, h, state);
    summary.seconds.contacts += SecondsSince(start);
  }

  start = Clock::now();
  ConstraintResidual(model_, *state, h, &residual_);
  summary.max_constraint_violation = residual_.size() > 0 ? residual_.lpNorm<Eigen::Infinity>() : 0.0;
  for (int j = 0; j < model_.num_joints(); ++j) {
    Vector6 value;
    const Joint& joint = model_.joints()[j];
    EvaluateJoint(joint, state->positions[joint.a], state->orientations[joint.a],
                  state->positions[joint.b], state->orientations[joint.b], &value, nullptr, nullptr);
    summary.max_stretch_violation =
        std::max(summary.max_stretch_violation, value.head<3>().lpNorm<Eigen::Infinity>());
  }
  summary.finite = IsFinite(*state) && std::isfinite(summary.max_constraint_violation);
  summary.seconds.measure += SecondsSince(start);
  return summary;
}

}  // namespace rod
