// The backward Euler step with Newton iterations over warmstart's outer loop (see the design
// note in springs/spring_simulator.h).
#include "springs/spring_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "springs/spring_kernels.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/enum_names.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/scoped_timer.h"

namespace springs {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

// Always-on check for programming errors (a state that does not belong to the model): aborts
// with file, line and message.
#define SPRINGS_CHECK(condition, message)                                                   \
  do {                                                                                      \
    if (!(condition)) {                                                                     \
      std::fprintf(stderr, "%s:%d: check failed: %s (%s)\n", __FILE__, __LINE__, #condition, \
                   message);                                                                \
      std::abort();                                                                         \
    }                                                                                       \
  } while (false)

// r(v) = h f(x_n + h v, v) - M (v - v_n) over the free particles (the kernel of
// BackwardEulerResidual and of the step); positions and forces are workspaces (3 per particle).
double Residual(const SpringModel& model, double h, const Eigen::VectorXd& old_positions,
                const Eigen::VectorXd& old_velocities, const Eigen::VectorXd& velocities,
                Eigen::VectorXd* positions, Eigen::VectorXd* forces, Eigen::VectorXd* residual) {
  const int n = model.num_particles();
  const double damping = model.mass_damping();
  positions->resize(3 * n);
  forces->resize(3 * n);
  for (int i = 0; i < n; ++i) {
    const double mass = model.particles()[i].mass;
    if (model.particles()[i].pinned) {
      positions->segment<3>(3 * i) = old_positions.segment<3>(3 * i);
      forces->segment<3>(3 * i).setZero();
      continue;
    }
    positions->segment<3>(3 * i) =
        old_positions.segment<3>(3 * i) + h * velocities.segment<3>(3 * i);
    forces->segment<3>(3 * i) = mass * (model.gravity() - damping * velocities.segment<3>(3 * i));
  }
  for (const Spring& spring : model.springs()) {
    const Vector3 force_on_b =
        SpringForceOnB(positions->segment<3>(3 * spring.a), positions->segment<3>(3 * spring.b),
                       spring.stiffness, spring.rest_length);
    forces->segment<3>(3 * spring.b) += force_on_b;
    forces->segment<3>(3 * spring.a) -= force_on_b;
  }
  residual->resize(3 * model.num_free_particles());
  double violation = 0;
  for (int p = 0; p < model.num_free_particles(); ++p) {
    const int i = model.free_particles()[p];
    const double mass = model.particles()[i].mass;
    const Vector3 r = h * forces->segment<3>(3 * i) -
                      mass * (velocities.segment<3>(3 * i) - old_velocities.segment<3>(3 * i));
    residual->segment<3>(3 * p) = r;
    // NaN propagates (std::max would drop it), so a diverged iterate is never "converged".
    const double scaled = r.norm() / mass;
    if (!(scaled <= violation)) violation = scaled;
  }
  return violation;
}

// Phi(v) (see the design note of spring_simulator.h); *scale the sum of its terms' magnitudes.
// positions is a workspace (3 per particle).
double Potential(const SpringModel& model, double h, const Eigen::VectorXd& old_positions,
                 const Eigen::VectorXd& old_velocities, const Eigen::VectorXd& velocities,
                 Eigen::VectorXd* positions, double* scale) {
  const double damping = model.mass_damping();
  positions->resize(old_positions.size());
  double potential = 0, magnitude = 0;
  for (int i = 0; i < model.num_particles(); ++i) {
    if (model.particles()[i].pinned) {
      positions->segment<3>(3 * i) = old_positions.segment<3>(3 * i);
      continue;
    }
    const double mass = model.particles()[i].mass;
    const auto v = velocities.segment<3>(3 * i);
    positions->segment<3>(3 * i) = old_positions.segment<3>(3 * i) + h * v;
    const double inertia = 0.5 * mass * (v - old_velocities.segment<3>(3 * i)).squaredNorm();
    const double dissipation = 0.5 * h * damping * mass * v.squaredNorm();
    const double work = h * mass * model.gravity().dot(v);
    potential += inertia + dissipation - work;
    magnitude += inertia + dissipation + std::abs(work);
  }
  for (const Spring& spring : model.springs()) {
    const double energy = SpringEnergy(positions->segment<3>(3 * spring.a),
                                       positions->segment<3>(3 * spring.b), spring.stiffness,
                                       spring.rest_length);
    potential += energy;
    magnitude += energy;
  }
  if (scale != nullptr) *scale = magnitude;
  return potential;
}


}  // namespace

const char* SpringSolverTypeToString(SpringSolverType type) {
  switch (type) {
    case SpringSolverType::kConjugateGradient: return "cg";
    case SpringSolverType::kGaussSeidel: return "gauss_seidel";
    case SpringSolverType::kCholmod: return "cholmod";
    case SpringSolverType::kDeflatedConjugateGradient: return "deflated_cg";
  }
  return "unknown";
}

bool ParseSpringSolverType(const std::string& name, SpringSolverType* type) {
  return warmstart::ParseEnumName(name,
                                  {SpringSolverType::kConjugateGradient,
                                   SpringSolverType::kGaussSeidel, SpringSolverType::kCholmod,
                                   SpringSolverType::kDeflatedConjugateGradient},
                                  SpringSolverTypeToString, type);
}

warmstart::InnerStoppingOptions SpringSolverOptions::DefaultInner() {
  warmstart::InnerStoppingOptions inner;
  inner.policy = warmstart::StoppingPolicy::kPerStep;
  inner.relative_tolerance = 1e-8;
  inner.max_num_iterations = 1000;
  return inner;
}

warmstart::OuterLoopOptions SpringSolverOptions::DefaultOuter() {
  warmstart::OuterLoopOptions outer;
  outer.max_num_outer_iterations = 10;
  outer.violation_tolerance = 1e-6;
  return outer;
}

bool SpringSolverOptions::IsValid(std::string* error) const {
  if (type == SpringSolverType::kGaussSeidel && gauss_seidel_block_size != 1 &&
      gauss_seidel_block_size != 3) {
    return Fail(error, "solver.gauss_seidel_block_size: value " +
                           std::to_string(gauss_seidel_block_size) + " is out of range (1 or 3)");
  }
  // The library's schemas name the keys; the prefix says where they sit.
  if (!warmstart::OuterLoopSchema().Validate(outer, "solver.", error) ||
      !warmstart::InnerStoppingSchema().Validate(inner, "solver.", error)) {
    return false;
  }
  if (type == SpringSolverType::kDeflatedConjugateGradient &&
      !warmstart::RecycledSpaceSchema().Validate(deflated, "solver.", error)) {
    return false;
  }
  return true;
}

bool SpringSimulatorOptions::IsValid(std::string* error) const {
  if (!(time_step_in_seconds > 0) || !std::isfinite(time_step_in_seconds)) {
    std::ostringstream out;
    out << "time_step_in_seconds: value " << time_step_in_seconds << " is out of range (> 0 s)";
    return Fail(error, out.str());
  }
  if (!solver.IsValid(error)) return false;
  if (!warmstart::ClassicalWarmStartSchema().Validate(warm_start, "warm_start.", error)) {
    return false;
  }
  return true;
}

std::unique_ptr<warmstart::LinearSolver> CreateSpringSolver(const SpringSolverOptions& options) {
  switch (options.type) {
    case SpringSolverType::kConjugateGradient: {
      warmstart::ConjugateGradientOptions cg;
      cg.preconditioner = options.preconditioner;
      cg.block_size = 3;
      return std::make_unique<warmstart::ConjugateGradientSolver>(cg);
    }
    case SpringSolverType::kDeflatedConjugateGradient: {
      warmstart::DeflatedConjugateGradientOptions deflated = options.deflated;
      deflated.preconditioner = options.preconditioner;
      deflated.block_size = 3;
      deflated.record_residual_history = false;
      return std::make_unique<warmstart::DeflatedConjugateGradientSolver>(deflated);
    }
    case SpringSolverType::kGaussSeidel: {
      warmstart::GaussSeidelOptions gs;
      gs.block_size = options.gauss_seidel_block_size;
      return std::make_unique<warmstart::GaussSeidelSolver>(gs);
    }
    case SpringSolverType::kCholmod: {
      // Simplicial: on the 20x20 and 50x50 cloths it factors in 2.1 and 36 ms against 4.7 and
      // 42 ms supernodal (and automatic picks supernodal).
      warmstart::CholmodOptions cholmod;
      cholmod.factorization = warmstart::CholmodFactorization::kSimplicial;
      return std::make_unique<warmstart::CholmodSolver>(cholmod);
    }
  }
  return nullptr;
}

double BackwardEulerResidual(const SpringModel& model, double time_step_in_seconds,
                             const SpringState& start, const Eigen::VectorXd& velocities,
                             Eigen::VectorXd* residual) {
  Eigen::VectorXd positions, forces;
  return Residual(model, time_step_in_seconds, start.positions, start.velocities, velocities,
                  &positions, &forces, residual);
}

double IncrementalPotential(const SpringModel& model, double time_step_in_seconds,
                            const SpringState& start, const Eigen::VectorXd& velocities,
                            double* scale) {
  Eigen::VectorXd positions;
  return springs::Potential(model, time_step_in_seconds, start.positions, start.velocities,
                            velocities, &positions, scale);
}

void StageSeconds::Add(const StageSeconds& other) {
  predict += other.predict;
  assemble += other.assemble;
  guess += other.guess;
  solve += other.solve;
  update += other.update;
  measure += other.measure;
}

SpringSimulator::SpringSimulator(const SpringModel& model, const SpringSimulatorOptions& options)
    : model_(model), options_(options) {}

SpringSimulator::~SpringSimulator() = default;

bool SpringSimulator::MakeParts(const SpringSimulatorOptions& options,
                                std::unique_ptr<warmstart::LinearSolver>* solver,
                                std::unique_ptr<warmstart::InnerStopping>* stopping,
                                std::unique_ptr<warmstart::WarmStart>* warm_start,
                                std::string* error) const {
  if (!options.IsValid(error)) return false;
  std::string message;
  *solver = CreateSpringSolver(options.solver);
  *stopping = warmstart::CreateInnerStopping(options.solver.inner, &message);
  *warm_start = warmstart::CreateOuterIterationWarmStart(
      options.warm_start, options.solver.outer.max_num_outer_iterations, &message);
  if (*solver == nullptr || *stopping == nullptr || *warm_start == nullptr) {
    return Fail(error, "solver: " + message);
  }
  return true;
}

std::unique_ptr<SpringSimulator> SpringSimulator::Create(const SpringModel& model,
                                                         const SpringSimulatorOptions& options,
                                                         std::string* error) {
  std::unique_ptr<SpringSimulator> simulator(new SpringSimulator(model, options));
  if (!simulator->MakeParts(options, &simulator->solver_, &simulator->stopping_,
                            &simulator->warm_start_, error)) {
    return nullptr;
  }
  simulator->system_.SetStructure(model);
  simulator->hessians_.assign(model.num_springs(), Matrix3::Zero());
  simulator->rhs_ = warmstart::Vector::Zero(simulator->system_.rows());
  return simulator;
}

bool SpringSimulator::SetOptions(const SpringSimulatorOptions& options, std::string* error) {
  std::unique_ptr<warmstart::LinearSolver> solver;
  std::unique_ptr<warmstart::InnerStopping> stopping;
  std::unique_ptr<warmstart::WarmStart> warm_start;
  if (!MakeParts(options, &solver, &stopping, &warm_start, error)) return false;
  options_ = options;
  solver_ = std::move(solver);
  stopping_ = std::move(stopping);
  warm_start_ = std::move(warm_start);
  return true;
}

std::string SpringSimulator::WarmStartName() const {
  if (!solver_->requirements().uses_initial_guess) return "none";
  return (external_warm_start_ != nullptr ? external_warm_start_ : warm_start_.get())->Name();
}

double SpringSimulator::ComputeResidual() {
  return Residual(model_, options_.time_step_in_seconds, old_positions_, old_velocities_,
                  velocities_, &positions_, &forces_, &rhs_);
}

void SpringSimulator::Evaluate(int) { violation_ = ComputeResidual(); }

double SpringSimulator::InnerToleranceCap(double violation_tolerance) const {
  // Violation() < tol holds once every |r_p| < m_p tol, which ||r|| <= m_min tol guarantees;
  // half of that is left to the linear solve, half to the nonlinear remainder. Without the cap,
  // per_step's later targets rtol ||r(v^0)|| (and eisenstat_walker's floor) can exceed m_min tol:
  // the solve then reports convergence after 0 iterations with a zero correction and Newton
  // stalls just above the tolerance until K runs out (measured on a 6x6 cloth at 1e-10 m/s: 35
  // of 40 iterations did nothing). With the cap, a violation above tol always means
  // ||r|| > m_min tol > target, so every solve makes progress.
  double min_mass = 0;
  for (int i : model_.free_particles()) {
    const double mass = model_.particles()[i].mass;
    if (min_mass == 0 || mass < min_mass) min_mass = mass;
  }
  return 0.5 * min_mass * violation_tolerance;
}

void SpringSimulator::Linearize(int outer_iteration) {
  for (int s = 0; s < model_.num_springs(); ++s) {
    const Spring& spring = model_.springs()[s];
    hessians_[s] = ProjectedSpringHessian(positions_.segment<3>(3 * spring.a),
                                          positions_.segment<3>(3 * spring.b), spring.stiffness,
                                          spring.rest_length);
  }
  const double h = options_.time_step_in_seconds;
  system_.Assemble(model_, hessians_, 1.0 + h * model_.mass_damping(), h);
  // positions_ stays x^j until the correction (the line search reuses it only after the solve).
  system_.set_context({&model_, &positions_, &velocities_, h, outer_iteration});
}

double SpringSimulator::Potential(const Eigen::VectorXd& velocities, double* scale) {
  return springs::Potential(model_, options_.time_step_in_seconds, old_positions_,
                            old_velocities_, velocities, &positions_, scale);
}

void SpringSimulator::ApplyCorrection(const warmstart::Vector& correction) {
  // Armijo's sufficient-decrease constant (Nocedal and Wright's 1e-4) and the halvings allowed
  // (a step of 2^-30 moves nothing that matters).
  constexpr double kArmijo = 1e-4;
  constexpr int kMaxHalvings = 30;
  // Phi is a sum of terms of size `scale`; differences below this fraction of it are rounding.
  constexpr double kPotentialRoundOff = 1e-13;
  auto set_trial = [&](double step) {
    trial_velocities_ = velocities_;
    for (int p = 0; p < model_.num_free_particles(); ++p) {
      trial_velocities_.segment<3>(3 * model_.free_particles()[p]) +=
          step * correction.segment<3>(3 * p);
    }
  };
  // The decrease of Phi along dv predicted by its gradient -r: r' dv, positive for a descent
  // direction (always for an exact solve; a poor guess with an early stop could break it, and
  // then there is nothing to backtrack against, so the step is taken whole).
  const double slope = rhs_.dot(correction);
  if (!options_.solver.line_search || !(slope > 0)) {
    set_trial(1.0);
    velocities_.swap(trial_velocities_);
    return;
  }
  double scale = 0;
  const double start = Potential(velocities_, &scale);
  double step = 1.0;
  for (int halving = 0;; ++halving) {
    set_trial(step);
    const double trial = Potential(trial_velocities_, nullptr);
    if (trial <= start - kArmijo * step * slope + kPotentialRoundOff * scale ||
        halving == kMaxHalvings) {
      break;
    }
    step *= 0.5;
    ++summary_->num_line_search_halvings;
  }
  velocities_.swap(trial_velocities_);
}

StepSummary SpringSimulator::Step(SpringState* state) {
  SPRINGS_CHECK(state != nullptr, "state is null");
  SPRINGS_CHECK(state->positions.size() == 3 * model_.num_particles() &&
                    state->velocities.size() == 3 * model_.num_particles(),
                "the state does not belong to the model (3 positions and velocities per particle)");
  StepSummary summary;
  summary_ = &summary;
  const double h = options_.time_step_in_seconds;
  {
    warmstart::ScopedTimer timer(&summary.seconds.predict);
    old_positions_ = state->positions;
    old_velocities_ = state->velocities;
    velocities_ = state->velocities;
    for (int i = 0; i < model_.num_particles(); ++i) {
      if (model_.particles()[i].pinned) velocities_.segment<3>(3 * i).setZero();
    }
  }
  if (model_.num_free_particles() > 0) {
    warmstart::WarmStart& warm_start =
        external_warm_start_ != nullptr ? *external_warm_start_ : *warm_start_;
    const warmstart::OuterLoopSummary loop =
        loop_.Run(*this, *solver_, warm_start, *stopping_, options_.solver.outer);
    last_solve_ = loop.last_solve;
    summary.num_outer_iterations = loop.num_outer_iterations;
    summary.num_inner_iterations = loop.num_inner_iterations;
    summary.inner_iterations_per_outer = loop.inner_iterations_per_outer;
    summary.rhs_norms = loop.rhs_norms;
    summary.num_failed_solves = loop.num_failed_solves;
    summary.num_unconverged_solves = loop.num_unconverged_solves;
    summary.reached_violation_tolerance = loop.reached_violation_tolerance;
    summary.violations = loop.violations;
    summary.seconds.assemble += loop.linearize_seconds;
    summary.seconds.guess += loop.guess_seconds;
    summary.seconds.solve += loop.solve_seconds;
  }
  {
    warmstart::ScopedTimer timer(&summary.seconds.update);
    state->velocities = velocities_;
    state->positions = old_positions_ + h * velocities_;
    state->time += h;
  }
  {
    warmstart::ScopedTimer timer(&summary.seconds.measure);
    summary.violation = summary.violations.empty() ? 0.0 : summary.violations.back();
    summary.finite = IsFinite(*state);
  }
  summary_ = nullptr;
  return summary;
}

}  // namespace springs
