// Checks the backward Euler step against theory (hanging chain extension, the period and decay of
// a mass on a spring, free fall, Newton's quadratic convergence, mirror symmetry of a cloth), that
// every solver and classical warm start gives CHOLMOD's trajectory, that hard cases stay finite
// and bounded, and that bad options are rejected with the field named and nothing changed.
#include "springs/spring_simulator.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "springs/spring_kernels.h"

namespace springs {
namespace {

constexpr double kGravity = 9.81;  // m/s^2

struct Simulation {
  SpringModel model;
  std::unique_ptr<SpringSimulator> simulator;
  SpringState state;
};

std::unique_ptr<Simulation> MakeSimulation(const SpringModelDescription& description,
                                           const SpringSimulatorOptions& options) {
  auto simulation = std::make_unique<Simulation>();
  std::string error;
  EXPECT_TRUE(SpringModel::Build(description, &simulation->model, &error)) << error;
  simulation->simulator = SpringSimulator::Create(simulation->model, options, &error);
  EXPECT_NE(simulation->simulator, nullptr) << error;
  simulation->state = MakeInitialState(simulation->model);
  return simulation;
}

SpringModelDescription Chain(const ChainOptions& options) {
  SpringModelDescription description;
  std::string error;
  EXPECT_TRUE(MakeChainDescription(options, &description, &error)) << error;
  return description;
}

SpringModelDescription Cloth(const ClothOptions& options) {
  SpringModelDescription description;
  std::string error;
  EXPECT_TRUE(MakeClothDescription(options, &description, &error)) << error;
  return description;
}

SpringSimulatorOptions CholmodOptions(double time_step) {
  SpringSimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = SpringSolverType::kCholmod;
  return options;
}

// Records a measured value in the test's XML output (--gtest_output=xml), where the docs read it.
void RecordMeasurement(const std::string& key, double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3e", value);
  ::testing::Test::RecordProperty(key, text);
}

Vector3 Position(const SpringState& state, int particle) {
  return state.positions.segment<3>(3 * particle);
}

TEST(SpringSimulatorTest, HangingChainStretchesEachSpringByTheWeightBelowIt) {
  // At rest every spring carries the particles below it: l_s = l0 + (N - 1 - s) m g / k, exactly
  // (a Hookean spring's force is linear in its length). The chain starts 30 degrees off the
  // vertical and swings to rest under mass damping near critical for the pendulum mode; what
  // is left after 40 s is the damped approach (e^-80 of the swing) and the Newton tolerance,
  // which bounds the residual force per particle by m * 1e-9 m/s / h = 5e-10 N; the spring
  // nearest the pin sums nine of them: 9e-11 m of length over k (measured 8e-13 m).
  constexpr double kStaticTolerance = 1e-10;  // m
  ChainOptions chain;
  chain.num_particles = 10;
  chain.length = 0.9;
  chain.particle_mass = 0.01;
  chain.stiffness = 50;
  chain.direction = Vector3(std::sin(0.5236), -std::cos(0.5236), 0);
  chain.mass_damping = 4;
  SpringSimulatorOptions options = CholmodOptions(0.02);
  options.solver.outer.violation_tolerance = 1e-9;
  auto simulation = MakeSimulation(Chain(chain), options);
  for (int step = 0; step < 2000; ++step) {
    ASSERT_TRUE(simulation->simulator->Step(&simulation->state).finite);
  }
  const double rest_length = chain.length / (chain.num_particles - 1);
  const int n = chain.num_particles;
  double max_error = 0;
  for (int s = 0; s + 1 < n; ++s) {
    const double expected = rest_length + (n - 1 - s) * chain.particle_mass * kGravity / chain.stiffness;
    const Vector3 link = Position(simulation->state, s + 1) - Position(simulation->state, s);
    max_error = std::max(max_error, std::abs(link.norm() - expected));
    EXPECT_NEAR(link.norm(), expected, kStaticTolerance) << "spring " << s;
    EXPECT_NEAR(link.x(), 0.0, kStaticTolerance) << "spring " << s;  // vertical
  }
  RecordMeasurement("max_length_error_m", max_error);
}

// A particle of mass m hanging from a pinned one by a spring of stiffness k, displaced by
// `amplitude` below its equilibrium: a linear oscillator along y with omega = sqrt(k / m).
struct Oscillator {
  static constexpr double kMass = 0.1;        // kg
  static constexpr double kStiffness = 100;   // N/m
  static constexpr double kRestLength = 0.1;  // m
  static constexpr double kAmplitude = 0.01;  // m, well inside the stretched range
  static double Omega() { return std::sqrt(kStiffness / kMass); }
  static double Equilibrium() { return -(kRestLength + kMass * kGravity / kStiffness); }
  static SpringModelDescription Description() {
    SpringModelDescription description;
    description.particles.resize(2);
    description.particles[0].pinned = true;
    description.particles[1].position = Vector3(0, Equilibrium() - kAmplitude, 0);
    description.particles[1].mass = kMass;
    description.springs.push_back({0, 1, kStiffness, kRestLength});
    return description;
  }
};

TEST(SpringSimulatorTest, MassOnASpringHasTheBackwardEulerPeriodAndDecay) {
  // Backward Euler on u'' = -w^2 u is, in the plane (u, v / w), the inverse of
  // [[1, -w h], [w h, 1]] = sqrt(1 + (w h)^2) R(atan(w h)): a rotation by atan(w h) and a
  // contraction by (1 + (w h)^2)^(-1/2) per step, exactly. So the period is
  // T_h = 2 pi h / atan(w h) (longer than 2 pi / w by (w h)^2 / 3) and the radius after n steps
  // is A (1 + (w h)^2)^(-n/2). The period is measured from linearly interpolated upward zero
  // crossings averaged over 7 periods: interpolation misplaces a crossing by at most
  // |ln |lambda|| / 4 = (w h)^2 / 8 of a step (5e-4), 1e-6 of the averaged period (measured
  // 3e-8); the radius only accumulates rounding (800 steps of a few ulps, measured 8e-15).
  constexpr double kPeriodTolerance = 1e-5;      // relative
  constexpr double kAmplitudeTolerance = 1e-12;  // relative
  const double period = 2 * std::numbers::pi / Oscillator::Omega();
  const double h = period / 100;
  const double wh = Oscillator::Omega() * h;
  auto simulation = MakeSimulation(Oscillator::Description(), CholmodOptions(h));
  std::vector<double> crossings;
  double previous = Position(simulation->state, 1).y() - Oscillator::Equilibrium();
  const int num_steps = 800;
  double radius = 0;
  for (int step = 1; step <= num_steps; ++step) {
    ASSERT_TRUE(simulation->simulator->Step(&simulation->state).finite);
    const double u = Position(simulation->state, 1).y() - Oscillator::Equilibrium();
    if (previous < 0 && u >= 0) crossings.push_back(step - 1 + previous / (previous - u));
    previous = u;
    radius = std::hypot(u, simulation->state.velocities[4] / Oscillator::Omega());
  }
  ASSERT_GE(crossings.size(), 7u);
  const double measured =
      h * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  const double backward_euler = 2 * std::numbers::pi * h / std::atan(wh);
  EXPECT_NEAR(measured / backward_euler, 1.0, kPeriodTolerance);
  // Not the continuous period: the scheme's lengthening is 100 times the tolerance.
  EXPECT_NEAR(measured / period - 1, wh * wh / 3, 0.01 * wh * wh);
  const double decay = std::pow(1 + wh * wh, -0.5 * num_steps);
  EXPECT_NEAR(radius / (Oscillator::kAmplitude * decay), 1.0, kAmplitudeTolerance);
  RecordMeasurement("period_relative_error", measured / backward_euler - 1);
  RecordMeasurement("radius_relative_error", radius / (Oscillator::kAmplitude * decay) - 1);
}

TEST(SpringSimulatorTest, MassOnASpringNeverGainsEnergy) {
  // The energy drop per step is 1/2 m |v_{n+1} - v_n|^2 plus the convex gap 1/2 k |x_{n+1} -
  // x_n|^2, together 1/2 h^2 k w^2 R^2 (R the radius of (u, v / w)): 8e-5 J at the start, 3e-8 J
  // after the 500 steps' decay. Rounding of E (about 0.1 J) is 1e-17 J, and the converged Newton
  // residual (1e-12 m/s) changes E by m v 1e-12 = 3e-14 J.
  constexpr double kEnergyRoundOff = 1e-12;  // J
  const double h = 2 * std::numbers::pi / Oscillator::Omega() / 50;
  SpringSimulatorOptions options = CholmodOptions(h);
  options.solver.outer.violation_tolerance = 1e-12;
  auto simulation = MakeSimulation(Oscillator::Description(), options);
  double energy = MechanicalEnergy(simulation->model, simulation->state);
  const double initial = energy;
  for (int step = 0; step < 500; ++step) {
    ASSERT_TRUE(simulation->simulator->Step(&simulation->state).finite);
    const double next = MechanicalEnergy(simulation->model, simulation->state);
    ASSERT_LE(next, energy + kEnergyRoundOff) << "step " << step;
    energy = next;
  }
  EXPECT_LT(energy, initial);  // and it does dissipate
}

TEST(SpringSimulatorTest, FreeFallingParticleFollowsTheBackwardEulerRecurrence) {
  // With a constant force backward Euler is v += h g, x += h v; the step reaches it in one
  // Newton iteration, whose solve (m dv = h m g) may round dv by an ulp: 200 steps accumulate a
  // few hundred ulps of |x|.
  constexpr double kRecurrenceTolerance = 1e-12;  // relative
  SpringModelDescription description;
  description.particles.resize(1);
  description.particles[0].position = Vector3(0.3, 2.0, -1.0);
  const double h = 0.01;
  SpringSimulatorOptions options;
  options.time_step_in_seconds = h;
  auto simulation = MakeSimulation(description, options);
  Vector3 v(1.0, 2.0, -0.5);
  simulation->state.velocities.segment<3>(0) = v;
  Vector3 x = description.particles[0].position;
  for (int step = 0; step < 200; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite);
    ASSERT_EQ(summary.num_outer_iterations, 1);
    v += h * Vector3(0, -kGravity, 0);
    x += h * v;
  }
  EXPECT_LT((Position(simulation->state, 0) - x).norm(), kRecurrenceTolerance * x.norm());
  RecordMeasurement("position_relative_error", (Position(simulation->state, 0) - x).norm() / x.norm());
  EXPECT_LT((simulation->state.velocities - v).norm(), kRecurrenceTolerance * v.norm());
  EXPECT_NEAR(simulation->state.time, 200 * h, 1e-12);
}

TEST(SpringSimulatorTest, NewtonConvergesQuadraticallyOnAStretchedChain) {
  // A chain released horizontally and swinging: every spring is stretched, the projected
  // Hessian is the exact one, and Newton with exact (CHOLMOD) solves converges quadratically,
  // e_{j+1} <= C e_j^2. Measured on a large step (h = 0.05 s) whose first iterates are far from
  // the solution: the order log(e_{j+1} / e_j) / log(e_j / e_{j-1}) of the best triple above
  // round-off is 2.7; 1.8 fails a Newton that lost its quadratic rate (a wrong or lagged
  // Jacobian gives about 1).
  constexpr double kMinimumOrder = 1.8;
  // Rounding of the residual: eps k |x| h / m = 1e-16 * 1e3 N/m * 2 m * 0.05 s / 0.01 kg =
  // 1e-12 m/s (measured 1e-12 to 2e-12); ten times that is the floor below which a value says
  // nothing about the order.
  constexpr double kRoundOffFloor = 1e-11;  // m/s
  ChainOptions chain;
  chain.num_particles = 20;
  chain.direction = Vector3(1, 0, 0);
  chain.stiffness = 1e3;
  SpringSimulatorOptions options = CholmodOptions(0.01);
  auto simulation = MakeSimulation(Chain(chain), options);
  for (int step = 0; step < 30; ++step) simulation->simulator->Step(&simulation->state);
  options.time_step_in_seconds = 0.05;
  options.solver.outer.violation_tolerance = 0;
  options.solver.outer.max_num_outer_iterations = 10;
  std::string error;
  ASSERT_TRUE(simulation->simulator->SetOptions(options, &error)) << error;
  for (const Spring& spring : simulation->model.springs()) {
    ASSERT_GT((Position(simulation->state, spring.b) - Position(simulation->state, spring.a)).norm(),
              spring.rest_length);
  }
  const StepSummary summary = simulation->simulator->Step(&simulation->state);
  const std::vector<double>& e = summary.violations;
  ASSERT_EQ(e.size(), 11u);
  double best_order = 0;
  for (size_t j = 1; j + 1 < e.size(); ++j) {
    if (e[j + 1] <= kRoundOffFloor) break;
    best_order = std::max(best_order, std::log(e[j + 1] / e[j]) / std::log(e[j] / e[j - 1]));
  }
  EXPECT_GT(best_order, kMinimumOrder);
  EXPECT_LT(e.back(), kRoundOffFloor);
  RecordMeasurement("newton_order", best_order);
}

TEST(SpringSimulatorTest, NewtonStillConvergesOnACompressedCloth) {
  // A sagging cloth compresses many springs; their projected Hessians make Newton linear (the
  // violation falls by a factor 0.2-0.45 per iteration in a 20x20 cloth, against three quadratic
  // iterations with the exact Hessian: docs/adding_an_adapter.md). It must still reach the
  // tolerance within the default K.
  ClothOptions cloth;
  cloth.num_rows = 8;
  cloth.num_columns = 8;
  auto simulation = MakeSimulation(Cloth(cloth), CholmodOptions(0.01));
  int num_compressed = 0;
  for (int step = 0; step < 60; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.reached_violation_tolerance) << "step " << step;
    for (size_t j = 1; j < summary.violations.size(); ++j) {
      EXPECT_LT(summary.violations[j], summary.violations[j - 1]) << "step " << step;
    }
  }
  for (const Spring& spring : simulation->model.springs()) {
    num_compressed +=
        (Position(simulation->state, spring.b) - Position(simulation->state, spring.a)).norm() <
        spring.rest_length;
  }
  EXPECT_GT(num_compressed, 0);
}

TEST(SpringSimulatorTest, ClothPinnedAtSymmetricCornersStaysSymmetric) {
  // The model is symmetric under x -> width - x (column c <-> num_columns - 1 - c); the step's
  // arithmetic is not (CHOLMOD's ordering, sums in particle order), so the mirror images drift
  // apart by rounding only: a few ulps of the 1 m positions (measured 2e-16 to 4e-16 m after
  // 100 steps), with a factor 100 for growth through the cloth's modes on other platforms.
  constexpr double kSymmetryTolerance = 1e-13;  // m
  ClothOptions cloth;
  cloth.num_rows = 9;
  cloth.num_columns = 9;
  cloth.bending_stiffness = 10;
  for (SpringSolverType type : {SpringSolverType::kCholmod, SpringSolverType::kConjugateGradient}) {
    SpringSimulatorOptions options = CholmodOptions(0.01);
    options.solver.type = type;
    // Tight solves: CG's truncation error is mirror-symmetric too (the Krylov space of a
    // symmetric rhs under a commuting mirror is symmetric), but tight is what a reader expects.
    options.solver.outer.violation_tolerance = 1e-10;
    options.solver.inner.relative_tolerance = 1e-10;
    auto simulation = MakeSimulation(Cloth(cloth), options);
    for (int step = 0; step < 100; ++step) {
      ASSERT_TRUE(simulation->simulator->Step(&simulation->state).finite);
    }
    double asymmetry = 0;
    for (int r = 0; r < cloth.num_rows; ++r) {
      for (int c = 0; c < cloth.num_columns; ++c) {
        const Vector3 x = Position(simulation->state, ClothParticle(cloth, r, c));
        const Vector3 mirror =
            Position(simulation->state, ClothParticle(cloth, r, cloth.num_columns - 1 - c));
        asymmetry = std::max(asymmetry, (x - Vector3(cloth.width - mirror.x(), mirror.y(),
                                                     mirror.z())).norm());
      }
    }
    EXPECT_LT(asymmetry, kSymmetryTolerance) << SpringSolverTypeToString(type);
    RecordMeasurement(std::string("asymmetry_m_") + SpringSolverTypeToString(type), asymmetry);
    // It did move: the far edge has fallen (a symmetric cloth at rest would prove nothing).
    EXPECT_LT(Position(simulation->state, ClothParticle(cloth, 8, 4)).y(), -0.3);
  }
}

// The cloth the solver and warm-start comparisons run: 6x6, pinned at two corners, 30 steps.
struct ComparisonRun {
  Eigen::VectorXd positions;
  int num_inner_iterations = 0;
  int num_failed_or_unconverged = 0;
  std::string solver, warm_start;
};

ClothOptions ComparisonCloth() {
  ClothOptions cloth;
  cloth.num_rows = 6;
  cloth.num_columns = 6;
  cloth.bending_stiffness = 10;
  return cloth;
}

SpringSimulatorOptions ComparisonOptions(SpringSolverType type) {
  SpringSimulatorOptions options = CholmodOptions(0.01);
  options.solver.type = type;
  // Newton to 1e-10 m/s, each solve to 1e-10 of its first rhs (per_step): far below what the
  // trajectory comparison below resolves.
  options.solver.outer.violation_tolerance = 1e-10;
  // Newton is linear once springs compress (0.2-0.45 per iteration): room for 1e-10.
  options.solver.outer.max_num_outer_iterations = 40;
  options.solver.inner.relative_tolerance = 1e-10;
  options.solver.inner.max_num_iterations = 5000;
  return options;
}

ComparisonRun RunComparison(const SpringSimulatorOptions& options, int num_steps = 30) {
  auto simulation = MakeSimulation(Cloth(ComparisonCloth()), options);
  ComparisonRun run;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_TRUE(summary.finite);
    EXPECT_TRUE(summary.reached_violation_tolerance) << "step " << step;
    run.num_inner_iterations += summary.num_inner_iterations;
    run.num_failed_or_unconverged += summary.num_failed_solves + summary.num_unconverged_solves;
  }
  run.positions = simulation->state.positions;
  run.solver = simulation->simulator->SolverName();
  run.warm_start = simulation->simulator->WarmStartName();
  return run;
}

// Each step's velocities solve the backward Euler equations to 1e-10 m/s per particle (the outer
// tolerance), so two runs differ by at most about h * 1e-10 = 1e-12 m per step and particle:
// 3e-11 m over 30 steps, with a factor 3 for the growth of differences in a cloth far from rest
// (measured 6e-13 to 3e-12 m).
constexpr double kTrajectoryTolerance = 1e-10;  // m

TEST(SpringSimulatorTest, EverySolverGivesTheCholmodTrajectory) {
  const ComparisonRun reference = RunComparison(ComparisonOptions(SpringSolverType::kCholmod));
  ASSERT_LT(reference.positions.minCoeff(), -0.05);  // it fell
  std::vector<SpringSimulatorOptions> variants;
  for (warmstart::PreconditionerType preconditioner :
       {warmstart::PreconditionerType::kNone, warmstart::PreconditionerType::kJacobi,
        warmstart::PreconditionerType::kBlockJacobi,
        warmstart::PreconditionerType::kIncompleteCholesky}) {
    SpringSimulatorOptions options = ComparisonOptions(SpringSolverType::kConjugateGradient);
    options.solver.preconditioner = preconditioner;
    variants.push_back(options);
  }
  for (int block_size : {1, 3}) {
    SpringSimulatorOptions options = ComparisonOptions(SpringSolverType::kGaussSeidel);
    options.solver.gauss_seidel_block_size = block_size;
    variants.push_back(options);
  }
  for (warmstart::PreconditionerType preconditioner :
       {warmstart::PreconditionerType::kJacobi, warmstart::PreconditionerType::kBlockJacobi}) {
    SpringSimulatorOptions options =
        ComparisonOptions(SpringSolverType::kDeflatedConjugateGradient);
    options.solver.preconditioner = preconditioner;
    variants.push_back(options);
  }
  for (const SpringSimulatorOptions& options : variants) {
    const ComparisonRun run = RunComparison(options);
    const double difference = (run.positions - reference.positions).lpNorm<Eigen::Infinity>();
    EXPECT_LT(difference, kTrajectoryTolerance) << run.solver;
    RecordMeasurement("difference_m_" + run.solver, difference);
    EXPECT_EQ(run.num_failed_or_unconverged, 0) << run.solver;
    EXPECT_GT(run.num_inner_iterations, 0) << run.solver;
  }
}

TEST(SpringSimulatorTest, EveryClassicalWarmStartPlugsInAndKeepsTheTrajectory) {
  const ComparisonRun reference = RunComparison(ComparisonOptions(SpringSolverType::kCholmod));
  int zero_iterations = -1;
  for (warmstart::WarmStartType type :
       {warmstart::WarmStartType::kZero, warmstart::WarmStartType::kPrevious,
        warmstart::WarmStartType::kExtrapolation, warmstart::WarmStartType::kProjection}) {
    for (bool scaled : {false, true}) {
      SpringSimulatorOptions options = ComparisonOptions(SpringSolverType::kConjugateGradient);
      options.warm_start.type = type;
      options.warm_start.extrapolation_order = 2;
      options.warm_start.safeguard.energy_optimal_scaling = scaled;
      const ComparisonRun run = RunComparison(options);
      const std::string name = run.warm_start + (scaled ? " scaled" : "");
      const double difference = (run.positions - reference.positions).lpNorm<Eigen::Infinity>();
      EXPECT_LT(difference, kTrajectoryTolerance) << name;
      RecordMeasurement("difference_m_" + name, difference);
      RecordMeasurement("iterations_" + name, run.num_inner_iterations);
      EXPECT_EQ(run.num_failed_or_unconverged, 0) << name;
      if (type == warmstart::WarmStartType::kZero && !scaled) zero_iterations = run.num_inner_iterations;
      // A history of the same Newton iteration of the last step must pay on this smooth fall.
      if (type != warmstart::WarmStartType::kZero) {
        EXPECT_LT(run.num_inner_iterations, zero_iterations) << name;
      }
    }
  }
}

TEST(SpringSimulatorTest, DeflatedConjugateGradientKeepsItsSpaceAcrossNewtonIterationsAndSteps) {
  // The same cloth, the same stopping rule, with and without the recycled space: the space
  // harvested in one Newton iteration deflates the next and survives into the next step (one
  // solver object per simulator), which must save CG iterations, with a guess or without.
  for (warmstart::WarmStartType type :
       {warmstart::WarmStartType::kZero, warmstart::WarmStartType::kProjection}) {
    SpringSimulatorOptions cg = ComparisonOptions(SpringSolverType::kConjugateGradient);
    cg.warm_start.type = type;
    SpringSimulatorOptions deflated = cg;
    deflated.solver.type = SpringSolverType::kDeflatedConjugateGradient;
    const ComparisonRun plain = RunComparison(cg);
    auto simulation = MakeSimulation(Cloth(ComparisonCloth()), deflated);
    EXPECT_EQ(simulation->simulator->SolverName(), "deflated_conjugate_gradient(block_jacobi,3,8)");
    int iterations = 0;
    for (int step = 0; step < 30; ++step) {
      const StepSummary summary = simulation->simulator->Step(&simulation->state);
      ASSERT_TRUE(summary.finite);
      EXPECT_EQ(summary.num_failed_solves + summary.num_unconverged_solves, 0) << step;
      iterations += summary.num_inner_iterations;
      if (step > 0) {
        // The first solve of this step was deflated by a space from an earlier step (the last
        // solve's summary is the only one kept; any solve but the very first may be deflated).
        EXPECT_GT(simulation->simulator->last_solve_summary().recycled_dimension, 0)
            << step << ": " << simulation->simulator->last_solve_summary().recycled_space_note;
      }
    }
    const std::string name = warmstart::WarmStartTypeToString(type);
    RecordMeasurement("iterations_cg_" + name, plain.num_inner_iterations);
    RecordMeasurement("iterations_deflated_" + name, iterations);
    EXPECT_LT(iterations, plain.num_inner_iterations) << name;
    const double difference =
        (simulation->state.positions - plain.positions).lpNorm<Eigen::Infinity>();
    EXPECT_LT(difference, kTrajectoryTolerance) << name;
  }
}

TEST(SpringSimulatorTest, SystemLayoutIsValidAndKeyedByParticle) {
  auto simulation = MakeSimulation(Cloth(ComparisonCloth()),
                                   ComparisonOptions(SpringSolverType::kConjugateGradient));
  simulation->simulator->Step(&simulation->state);
  const SpringSystem& system = simulation->simulator->spring_system();
  const warmstart::UnknownLayout* layout = system.layout();
  ASSERT_NE(layout, nullptr);
  std::string error;
  EXPECT_TRUE(layout->IsValid(system.rows(), &error)) << error;
  EXPECT_EQ(layout->num_blocks(), simulation->model.num_free_particles());
  for (int p = 0; p < layout->num_blocks(); ++p) {
    EXPECT_EQ(layout->block_keys[p],
              static_cast<std::uint64_t>(simulation->model.free_particles()[p]));
  }
  // The keys are what the previous-solution guess matched on: every block carried over.
  warmstart::PreviousSolutionWarmStart previous;
  warmstart::Vector guess;
  previous.ObserveSolution(system, warmstart::Vector::Zero(system.rows()),
                           warmstart::Vector::Ones(system.rows()));
  previous.PredictGuess(system, warmstart::Vector::Ones(system.rows()), &guess);
  EXPECT_EQ(previous.last_num_matched_blocks(), layout->num_blocks());
}

TEST(SpringSimulatorTest, ConvergedStepSolvesTheBackwardEulerEquations) {
  // The summary's violation is the residual of the equations the step claims to solve,
  // recomputed here from the start and end states by the public kernel.
  auto simulation = MakeSimulation(Cloth(ComparisonCloth()),
                                   ComparisonOptions(SpringSolverType::kConjugateGradient));
  for (int step = 0; step < 5; ++step) {
    const SpringState start = simulation->state;
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    Eigen::VectorXd residual;
    const double violation = BackwardEulerResidual(simulation->model, 0.01, start,
                                                   simulation->state.velocities, &residual);
    EXPECT_DOUBLE_EQ(violation, summary.violation);
    EXPECT_LT(violation, 1e-10);
    EXPECT_EQ(summary.violations.size(), static_cast<size_t>(summary.num_outer_iterations + 1));
    EXPECT_EQ(summary.inner_iterations_per_outer.size(),
              static_cast<size_t>(summary.num_outer_iterations));
    EXPECT_GT(summary.seconds.Total(), 0);
  }
}

// Finite, bounded (no particle further than `max_distance` from the origin, where the pins
// are) and never above the initial energy: every run starts at rest, so a dissipative step can
// only lose energy; 1e-6 J allows for Newton's inexactness (1e-6 m/s on gram particles moving
// at m/s is 1e-9 J per particle).
void ExpectFiniteAndBounded(Simulation* simulation, int num_steps, double max_distance) {
  constexpr double kEnergySlack = 1e-6;  // J
  const double initial_energy = MechanicalEnergy(simulation->model, simulation->state);
  double max_energy = initial_energy;
  int num_failed = 0;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite) << "step " << step;
    num_failed += summary.num_failed_solves;
    max_energy = std::max(max_energy, MechanicalEnergy(simulation->model, simulation->state));
  }
  EXPECT_EQ(num_failed, 0);
  const Eigen::Map<const Eigen::Matrix3Xd> positions(simulation->state.positions.data(), 3,
                                                     simulation->model.num_particles());
  EXPECT_LT(positions.colwise().norm().maxCoeff(), max_distance);
  EXPECT_LE(max_energy, initial_energy + kEnergySlack);
}

TEST(SpringSimulatorTest, StiffSpringsWithGramMassesStayFiniteAndBounded) {
  // k = 1e8 N/m on 1 g particles: w h = 3000 at h = 0.01 s, a condition number of 1e11 for
  // M + h^2 K.
  ClothOptions cloth;
  cloth.num_rows = 6;
  cloth.num_columns = 6;
  cloth.particle_mass = 1e-3;
  cloth.structural_stiffness = 1e8;
  cloth.shear_stiffness = 1e8;
  cloth.bending_stiffness = 1e8;
  for (SpringSolverType type : {SpringSolverType::kCholmod, SpringSolverType::kConjugateGradient}) {
    SpringSimulatorOptions options;
    options.solver.type = type;
    auto simulation = MakeSimulation(Cloth(cloth), options);
    ExpectFiniteAndBounded(simulation.get(), 100, 3.0);
    // Stiff springs barely change length: the weight of the cloth (0.35 N) over k = 1e8 N/m is
    // a strain of 2e-8; 1e-4 allows for what an unconverged Newton leaves.
    double max_strain = 0;
    for (const Spring& spring : simulation->model.springs()) {
      const double length =
          (Position(simulation->state, spring.b) - Position(simulation->state, spring.a)).norm();
      max_strain = std::max(max_strain, std::abs(length / spring.rest_length - 1));
    }
    EXPECT_LT(max_strain, 1e-4) << SpringSolverTypeToString(type);
    RecordMeasurement(std::string("max_strain_") + SpringSolverTypeToString(type), max_strain);
  }
  ChainOptions chain;
  chain.particle_mass = 1e-3;
  chain.stiffness = 1e8;
  chain.direction = Vector3(1, 0, 0);
  auto simulation = MakeSimulation(Chain(chain), SpringSimulatorOptions{});
  ExpectFiniteAndBounded(simulation.get(), 200, chain.length * 1.01);
}

TEST(SpringSimulatorTest, StiffClothWithAOneSecondStepGainsNoEnergy) {
  // k h^2 / m = 1e11: Newton is far from its quadratic regime for all K = 10 iterations. Full
  // steps gained 600 J from rest here (measured); the line search keeps every step's
  // incremental potential decreasing and the energy at or below the start.
  ClothOptions cloth;
  cloth.num_rows = 8;
  cloth.num_columns = 8;
  cloth.particle_mass = 1e-3;
  cloth.structural_stiffness = 1e8;
  cloth.shear_stiffness = 1e8;
  SpringSimulatorOptions options;
  options.time_step_in_seconds = 1.0;
  auto simulation = MakeSimulation(Cloth(cloth), options);
  ExpectFiniteAndBounded(simulation.get(), 30, 3.0);
}

TEST(SpringSimulatorTest, BigTimeStepsStayFiniteAndBounded) {
  ClothOptions cloth;
  cloth.num_rows = 8;
  cloth.num_columns = 8;
  for (double h : {0.1, 1.0}) {
    SpringSimulatorOptions options;
    options.time_step_in_seconds = h;
    options.solver.outer.max_num_outer_iterations = 20;
    auto simulation = MakeSimulation(Cloth(cloth), options);
    // The cloth hangs from its corners: no particle gets further than the stretched diagonal.
    ExpectFiniteAndBounded(simulation.get(), 20, 3.0);
  }
}

TEST(SpringSimulatorTest, FiftyByFiftyClothStaysFiniteAndConverges) {
  ClothOptions cloth;
  cloth.num_rows = 50;
  cloth.num_columns = 50;
  SpringSimulatorOptions options;
  options.warm_start.type = warmstart::WarmStartType::kPrevious;
  auto simulation = MakeSimulation(Cloth(cloth), options);
  for (int step = 0; step < 3; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite);
    EXPECT_TRUE(summary.reached_violation_tolerance) << "step " << step;
    EXPECT_EQ(summary.num_unconverged_solves, 0);
  }
}

TEST(SpringSimulatorTest, LongRunStaysFiniteAndBounded) {
  ChainOptions chain;
  chain.num_particles = 20;
  chain.direction = Vector3(1, 0, 0);
  chain.stiffness = 1e3;
  auto simulation = MakeSimulation(Chain(chain), SpringSimulatorOptions{});
  ExpectFiniteAndBounded(simulation.get(), 5000, chain.length * 1.2);
}

TEST(SpringSimulatorTest, BadOptionsAreRejectedWithTheFieldNamed) {
  SpringModelDescription description = Chain({});
  SpringModel model;
  std::string error;
  ASSERT_TRUE(SpringModel::Build(description, &model, &error)) << error;
  struct Case {
    SpringSimulatorOptions options;
    std::string expected;
  };
  std::vector<Case> cases(8);
  cases[0].options.time_step_in_seconds = 0;
  cases[0].expected = "time_step_in_seconds: value 0 is out of range (> 0 s)";
  cases[1].options.solver.type = SpringSolverType::kGaussSeidel;
  cases[1].options.solver.gauss_seidel_block_size = 2;
  cases[1].expected = "solver.gauss_seidel_block_size: value 2 is out of range (1 or 3)";
  cases[2].options.solver.outer.max_num_outer_iterations = 0;
  cases[2].expected = "solver.outer_iterations: value 0 is out of range";
  cases[3].options.solver.inner.relative_tolerance = 1.5;
  cases[3].expected = "solver.relative_tolerance";
  cases[4].options.warm_start.projection_num_vectors = 0;
  cases[4].options.warm_start.type = warmstart::WarmStartType::kProjection;
  cases[4].expected = "warm_start.projection_num_vectors";
  cases[5].options.time_step_in_seconds = std::numeric_limits<double>::infinity();
  cases[5].expected = "time_step_in_seconds: value inf";
  cases[6].options.solver.type = SpringSolverType::kDeflatedConjugateGradient;
  cases[6].options.solver.deflated.recycled_dimension = 0;
  cases[6].expected = "solver.recycled_dimension: value 0 is out of range ([1, 256], an integer)";
  cases[7].options.solver.type = SpringSolverType::kDeflatedConjugateGradient;
  cases[7].options.solver.deflated.harvest_num_directions = 513;
  cases[7].expected =
      "solver.harvest_num_directions: value 513 is out of range ([1, 512], an integer)";
  for (const Case& c : cases) {
    error.clear();
    EXPECT_FALSE(c.options.IsValid(&error));
    EXPECT_NE(error.find(c.expected), std::string::npos) << "'" << c.expected << "' not in: " << error;
    EXPECT_EQ(SpringSimulator::Create(model, c.options, &error), nullptr) << c.expected;
  }
}

TEST(SpringSimulatorTest, RejectedOptionsChangeNothing) {
  // A simulator that is given bad options keeps its options and gives the trajectory of one that
  // never was.
  SpringModelDescription description = Cloth(ComparisonCloth());
  SpringModel model;
  std::string error;
  ASSERT_TRUE(SpringModel::Build(description, &model, &error)) << error;
  SpringSimulatorOptions good;
  good.warm_start.type = warmstart::WarmStartType::kPrevious;
  auto touched = SpringSimulator::Create(model, good, &error);
  auto untouched = SpringSimulator::Create(model, good, &error);
  SpringState a = MakeInitialState(model), b = MakeInitialState(model);
  for (int step = 0; step < 3; ++step) {
    touched->Step(&a);
    untouched->Step(&b);
  }
  SpringSimulatorOptions bad = good;
  bad.solver.type = SpringSolverType::kCholmod;
  bad.time_step_in_seconds = -0.01;
  EXPECT_FALSE(touched->SetOptions(bad, &error));
  EXPECT_NE(error.find("time_step_in_seconds"), std::string::npos) << error;
  EXPECT_EQ(touched->options().time_step_in_seconds, good.time_step_in_seconds);
  EXPECT_EQ(touched->SolverName(), untouched->SolverName());
  for (int step = 0; step < 3; ++step) {
    const StepSummary with = touched->Step(&a);
    const StepSummary without = untouched->Step(&b);
    EXPECT_EQ(with.inner_iterations_per_outer, without.inner_iterations_per_outer);
  }
  EXPECT_EQ(a.positions, b.positions);  // the warm start's history was kept too
}

TEST(SpringSimulatorDeathTest, StepWithAStateOfAnotherModelAborts) {
  SpringModel model;
  std::string error;
  ASSERT_TRUE(SpringModel::Build(Chain({}), &model, &error)) << error;
  auto simulator = SpringSimulator::Create(model, {}, &error);
  SpringState state;
  state.positions.setZero(6);
  state.velocities.setZero(6);
  EXPECT_DEATH(simulator->Step(&state), "does not belong to the model");
}

}  // namespace
}  // namespace springs
