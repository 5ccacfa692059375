// Checks the XPBD step against theory (free fall, cantilever deflection and frequency, length
// preservation, torsion), the agreement of all projection solvers with the direct one, the
// stopping policies and warm starts, and that hard cases stay finite and bounded.
#include "rod/rod_simulator.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "rod/block_tridiagonal_solver.h"
#include "rod/rod_kernels.h"
#include "warmstart/deflated_conjugate_gradient.h"

namespace rod {
namespace {

constexpr double kGravity = 9.81;  // m/s^2

struct Simulation {
  RodModel model;
  std::unique_ptr<RodSimulator> simulator;
  RodState state;
};

std::unique_ptr<Simulation> MakeSimulation(const std::vector<RodDescription>& rods,
                                           const SceneEffects& effects,
                                           const SimulatorOptions& options) {
  auto simulation = std::make_unique<Simulation>();
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, effects, &simulation->model, &error)) << error;
  simulation->simulator = RodSimulator::Create(simulation->model, options, &error);
  EXPECT_NE(simulation->simulator, nullptr) << error;
  simulation->state = MakeInitialState(simulation->model);
  return simulation;
}

SimulatorOptions DirectOptions(double time_step, int outer_iterations = kDefaultMaxOuterIterations) {
  SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.outer.max_num_outer_iterations = outer_iterations;
  return options;
}

SceneEffects Gravity() {
  SceneEffects effects;
  effects.gravity = Vector3(0, -kGravity, 0);
  return effects;
}

// The paper's bending rod (Figure 8 default): phi0 = 0, L = 4 m, r = 0.05 m, E = 1e5 Pa.
RodDescription BendingRod(int num_segments = 30, double young_modulus = 1e5) {
  RodDescription rod;
  rod.num_segments = num_segments;
  rod.length = 4.0;
  rod.radius = 0.05;
  rod.young_modulus = young_modulus;
  return rod;
}

Vector3 TipPosition(const Simulation& simulation) {
  return RodPolyline(simulation.model, simulation.state, 0).back();
}

TEST(RodSimulatorTest, FreeFallingSegmentFollowsTheSymplecticEulerRecurrence) {
  // Every operation of the recurrence is done in the same order by the step, except that the
  // velocity is recovered as (x_new - x_old) / h: cancellation costs a few ulps of |x| / h.
  constexpr double kRecurrenceTolerance = 1e-10;
  RodDescription rod;
  rod.num_segments = 1;
  rod.fixed = FixedEnds::kNone;
  rod.velocity = Vector3(1.0, 2.0, -0.5);
  const double h = 0.01;
  auto simulation = MakeSimulation({rod}, Gravity(), DirectOptions(h));
  Vector3 x = simulation->state.positions[0];
  Vector3 v = rod.velocity;
  for (int step = 0; step < 200; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite);
    v += h * Vector3(0, -kGravity, 0);
    x += h * v;
  }
  EXPECT_LT((simulation->state.positions[0] - x).norm(), kRecurrenceTolerance * x.norm());
  EXPECT_LT((simulation->state.velocities[0] - v).norm(), kRecurrenceTolerance * 1e2 * v.norm());
  EXPECT_NEAR(simulation->state.time, 200 * h, 1e-12);
}

// A cantilever in the linear regime: L_free = 1 m, r = 0.01 m, E = 1e10 Pa gives a tip
// deflection of 0.49% of the length. N free segments plus the fixed clamp segment.
struct Cantilever {
  static constexpr double kFreeLength = 1.0;
  static constexpr double kRadius = 0.01;
  static constexpr double kDensity = 1000;
  static constexpr double kYoungModulus = 1e10;
  static double AreaMoment() { return std::numbers::pi * std::pow(kRadius, 4) / 4; }
  static double LineLoad() { return kDensity * std::numbers::pi * kRadius * kRadius * kGravity; }
  static double StaticDeflection() {
    return LineLoad() * std::pow(kFreeLength, 4) / (8 * kYoungModulus * AreaMoment());
  }
  static double FirstFrequency() {
    return 1.8751 * 1.8751 / (2 * std::numbers::pi) *
           std::sqrt(kYoungModulus * AreaMoment() /
                     (kDensity * std::numbers::pi * kRadius * kRadius * std::pow(kFreeLength, 4)));
  }
  static RodDescription Rod(int num_free_segments) {
    RodDescription rod;
    rod.num_segments = num_free_segments + 1;
    rod.length = kFreeLength * (num_free_segments + 1) / num_free_segments;
    rod.radius = kRadius;
    rod.density = kDensity;
    rod.young_modulus = kYoungModulus;
    return rod;
  }
};

double StaticTipDeflection(int num_free_segments) {
  SceneEffects effects = Gravity();
  // Mass-proportional damping near critical for the first mode (omega_1 = 55.6 rad/s): it does not
  // change the static equilibrium, only how fast it is reached.
  effects.linear_damping = 100;
  effects.angular_damping = 100;
  auto simulation = MakeSimulation({Cantilever::Rod(num_free_segments)}, effects,
                                   DirectOptions(0.002, 8));
  const double rest_y = TipPosition(*simulation).y();
  for (int step = 0; step < 1500; ++step) simulation->simulator->Step(&simulation->state);
  return rest_y - TipPosition(*simulation).y();
}

TEST(RodSimulatorTest, CantileverStaticDeflectionMatchesBeamTheoryAndConvergesInN) {
  // The half-length clamp makes the discrete deflection delta (1 + 1/N^2) (second order in N);
  // what remains is the geometric nonlinearity at 0.5% deflection and the damped approach to
  // rest (measured 2e-5).
  constexpr double kDiscreteTheoryTolerance = 5e-4;
  const double exact = Cantilever::StaticDeflection();
  ASSERT_LT(exact / Cantilever::kFreeLength, 0.02);  // linear regime
  double previous_error = 1;
  for (int n : {4, 8, 16}) {
    const double deflection = StaticTipDeflection(n);
    const double error = std::abs(deflection / exact - 1);
    EXPECT_NEAR(deflection / exact, 1.0 + 1.0 / (n * n), kDiscreteTheoryTolerance) << "N = " << n;
    EXPECT_LT(error, previous_error / 3) << "N = " << n << ": not second order";
    previous_error = error;
  }
}

// The first natural frequency from upward zero crossings of the tip around its static position,
// over 1 s (about 9 periods) of free oscillation after release from the straight pose.
double MeasureFirstFrequency(int num_free_segments, double h) {
  auto simulation = MakeSimulation({Cantilever::Rod(num_free_segments)}, Gravity(), DirectOptions(h));
  const double rest_y = TipPosition(*simulation).y();
  const double center = rest_y - Cantilever::StaticDeflection();
  std::vector<double> upward_crossings;
  double previous = rest_y - center;
  const int num_steps = static_cast<int>(std::lround(1.0 / h));
  for (int step = 1; step <= num_steps; ++step) {
    simulation->simulator->Step(&simulation->state);
    const double offset = TipPosition(*simulation).y() - center;
    if (previous < 0 && offset >= 0) {
      upward_crossings.push_back(step * h - h * offset / (offset - previous));
    }
    previous = offset;
  }
  if (upward_crossings.size() < 3) return 0;
  const double period = (upward_crossings.back() - upward_crossings.front()) /
                        (upward_crossings.size() - 1);
  return 1 / period;
}

TEST(RodSimulatorTest, CantileverFirstFrequencyMatchesBeamTheory) {
  // Measured: 8.829 Hz against 8.848 Hz (-0.22%) at N = 16, h = 5e-4 s. Discretisation and the
  // implicit time integration (h omega = 0.03) each shift the frequency by well under 1%.
  constexpr double kFrequencyTolerance = 0.01;
  const double frequency = MeasureFirstFrequency(16, 5e-4);
  EXPECT_NEAR(frequency / Cantilever::FirstFrequency(), 1.0, kFrequencyTolerance);
}

TEST(RodSimulatorTest, CantileverFrequencyErrorShrinksWithTheTimeStep) {
  // Measured: 4.4% at h = 4e-3 s, 0.22% at h = 5e-4 s (the implicit step lowers the frequency).
  const double exact = Cantilever::FirstFrequency();
  const double coarse = std::abs(MeasureFirstFrequency(16, 4e-3) / exact - 1);
  const double fine = std::abs(MeasureFirstFrequency(16, 5e-4) / exact - 1);
  EXPECT_LT(fine, coarse);
}

double MaxRelativeLengthChange(const SimulatorOptions& options, double young_modulus,
                               int num_steps) {
  auto simulation = MakeSimulation({BendingRod(30, young_modulus)}, Gravity(), options);
  const double rest_length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
  double max_change = 0;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_TRUE(summary.finite);
    const double length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
    max_change = std::max(max_change, std::abs(length / rest_length - 1));
  }
  return max_change;
}

TEST(RodSimulatorTest, SoftHangingRodKeepsItsLengthOver1000Steps) {
  // The paper's Figure 7 (a) asks for an approximately constant length; 1e-3 (0.1%) is taken as
  // that bar here, and the direct solver reaches far better.
  constexpr double kLengthTolerance = 1e-3;
  for (double young_modulus : {1e4, 1e5, 1e6}) {
    const double change = MaxRelativeLengthChange(DirectOptions(0.02), young_modulus, 1000);
    EXPECT_LT(change, kLengthTolerance) << "E = " << young_modulus;
  }
  SimulatorOptions cg;
  cg.solver.type = ProjectionSolverType::kConjugateGradient;
  const double change = MaxRelativeLengthChange(cg, 1e5, 1000);
  EXPECT_LT(change, kLengthTolerance);
}

TEST(RodSimulatorTest, TheJointsMultiplierWarmStartKeepsASwingingSoftRodConvergedAndItsLength) {
  // multiplier_warm_start "all" starts each step from the previous step's joint multipliers. The
  // displacement it starts with must be those multipliers' impulses J^T lambda at this
  // prediction: the previous step's impulses in world axes (the rod has swung since) moved the
  // segments along the constraint manifold, where no correction takes the motion back, and the
  // soft rod gained energy until step 108 diverged (89 of 200 steps; length change 8.7). The
  // 1e-3 bar is the test above's.
  constexpr double kLengthTolerance = 1e-3;
  SimulatorOptions warm = DirectOptions(0.02);
  warm.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  auto simulation = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), warm);
  const double rest_length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
  double max_change = 0;
  int num_warm_starts = 0;
  for (int step = 0; step < 200; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.converged) << step << " violation " << summary.violation;
    num_warm_starts += summary.num_multiplier_warm_starts;
    const double length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
    max_change = std::max(max_change, std::abs(length / rest_length - 1));
  }
  EXPECT_LT(max_change, kLengthTolerance);
  EXPECT_GT(num_warm_starts, 0) << "steps must start from recalled multipliers";
}

// per_step measures rtol against the first system's b, and a recalled start makes that b small:
// its first solve needs the same relative reduction as a cold one, and every later target is
// tighter than a cold step's. With set_tolerance_from_cold_start the targets are the cold step's
// (rtol ||b|| at the prediction with lambda = 0), so a kept start costs fewer iterations (here
// 919 against 1,019 CG iterations over the first 10 steps, where the starts are kept) at a
// constraint violation of a cold step's size (1e-6), and a step that was undone runs as before.
TEST(RodSimulatorTest, AWarmStartSolvedToTheColdStartsToleranceTakesFewerIterations) {
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kConjugateGradient;
  options.solver.inner.relative_tolerance = 1e-6;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  auto own = MakeSimulation({BendingRod(30, 1e5)}, Gravity(), options);
  auto cold = MakeSimulation({BendingRod(30, 1e5)}, Gravity(), options);
  cold->simulator->set_tolerance_from_cold_start(true);
  constexpr int kSteps = 40;
  int own_iterations = 0, cold_iterations = 0, num_warm = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary a = own->simulator->Step(&own->state);
    const StepSummary b = cold->simulator->Step(&cold->state);
    ASSERT_TRUE(a.finite && b.finite) << step;
    EXPECT_EQ(b.num_unconverged_solves, 0) << step;
    own_iterations += a.num_inner_iterations;
    cold_iterations += b.num_inner_iterations;
    num_warm += b.num_multiplier_warm_starts;
  }
  EXPECT_GT(num_warm, 0) << "steps must start from recalled multipliers";
  EXPECT_LT(cold_iterations, own_iterations);
}

TEST(RodSimulatorTest, TheJointsMultiplierWarmStartFollowsTheColdStartedSwing) {
  // A converged step satisfies C + alpha_tilde lambda = 0 wherever its iterations went; where it
  // ends along the constraints depends on the impulses that moved it. Starting from J^T lambda
  // at the prediction, a warm step moves as a cold one does (x - x_pred = M^-1 sum J^T dlambda,
  // J of its iterates), and differs from it only by the linearisation's path dependence: 1.2e-4 m
  // in the first warm step (1% of that step's motion), 1.9e-2 m after 25 steps of this 4 m rod
  // (measured). The last step's applied impulses instead (in world axes or turned with their
  // segments) left motion that no correction takes back: 0.36 m after 25 steps, 5.3 m after 200.
  // Bound: 5e-2 m, 1.25% of the rod's length; the tolerance noise is 3e-6 m here (cold at 1e-5
  // against cold at 1e-8).
  constexpr double kDeviationBound = 5e-2;  // m
  constexpr int kSteps = 25;
  SimulatorOptions warm = DirectOptions(0.02);
  warm.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  auto warm_run = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), warm);
  auto cold_run = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), DirectOptions(0.02));
  int num_warm_starts = 0;
  double deviation = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = warm_run->simulator->Step(&warm_run->state);
    ASSERT_TRUE(summary.converged) << step;
    ASSERT_TRUE(cold_run->simulator->Step(&cold_run->state).converged) << step;
    num_warm_starts += summary.num_multiplier_warm_starts;
    for (size_t s = 0; s < warm_run->state.positions.size(); ++s) {
      deviation = std::max(deviation,
                           (warm_run->state.positions[s] - cold_run->state.positions[s]).norm());
    }
  }
  EXPECT_GT(num_warm_starts, 0) << "steps must start from recalled multipliers";
  EXPECT_LT(deviation, kDeviationBound);
  std::printf("warm against cold after %d steps: %.3g m (%d warm starts)\n", kSteps, deviation,
              num_warm_starts);
}

TEST(RodSimulatorTest, SoftRodAtALargeStepKeepsItsLengthUnderTheDefaultTolerance) {
  // E = 1e4 Pa, h = 0.05 s: the paper's fixed K = 4 leaves the Newton iteration far from
  // converged and the rod stretches to more than twice its length (measured 1.19 relative
  // change in 100 steps), with nothing reported. The default tolerance (1e-5 scaled, cap 25)
  // needs up to 11 outer iterations there (rodsim sweep --table convergence) and every step
  // converges; the length then stays within 1e-5 of the elastic one (measured 1.8e-6 change).
  constexpr double kLengthTolerance = 1e-4;  // 10x the constraint tolerance: elastic stretch
  constexpr int kSteps = 100;
  SimulatorOptions fixed = DirectOptions(0.05);
  fixed.solver.outer = FixedOuterIterations(4);
  EXPECT_GT(MaxRelativeLengthChange(fixed, 1e4, kSteps), 0.1);
  auto simulation = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), DirectOptions(0.05));
  const double rest_length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
  int max_outer = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite);
    EXPECT_TRUE(summary.converged) << step;
    EXPECT_LT(summary.violation, kDefaultConstraintTolerance) << step;
    max_outer = std::max(max_outer, summary.num_outer_iterations);
    const double length = PolylineLength(RodPolyline(simulation->model, simulation->state, 0));
    EXPECT_LT(std::abs(length / rest_length - 1), kLengthTolerance) << step;
  }
  EXPECT_GT(max_outer, 4) << "the case needs more than the paper's K to converge";
}

// A straight rod along x twisted about its tangent, fixed at the first segment, no gravity.
struct TwistedRod {
  static RodDescription Rod() {
    RodDescription rod;
    rod.num_segments = 21;
    rod.length = 1.05;
    rod.radius = 0.02;
    rod.young_modulus = 1e6;
    rod.torsion_modulus = 4e5;
    return rod;
  }
  static double TorsionalStiffness() {  // G J in N m^2
    return 4e5 * std::numbers::pi * std::pow(0.02, 4) / 2;
  }
};

double MaxTwistRate(const Simulation& simulation, bool include_clamp) {
  double max_rate = 0;
  for (int j = 0; j < simulation.model.num_joints(); ++j) {
    const Joint& joint = simulation.model.joints()[j];
    if (joint.clamp && !include_clamp) continue;
    const Vector3 darboux =
        DarbouxVector(simulation.state.orientations[joint.a], simulation.state.orientations[joint.b],
                      joint.rest_relative_rotation, joint.average_length);
    max_rate = std::max(max_rate, std::abs(darboux.z()));
  }
  return max_rate;
}

TEST(RodSimulatorTest, TwistAppliedToTheRodRelaxesToTheRestTwist) {
  SceneEffects effects;
  effects.angular_damping = 20;
  effects.linear_damping = 20;
  // A converged step may leave a residual below the constraint tolerance (1e-5 of a bend-twist
  // row times lbar = 0.05 m: 2e-4 1/m of twist rate) that no later step removes, because a
  // state within the tolerance needs no correction. Relaxation to 1e-6 of 1 rad/m needs a
  // tolerance well below that: 1e-10.
  SimulatorOptions options = DirectOptions(0.01);
  options.solver.outer.violation_tolerance = 1e-10;
  auto simulation = MakeSimulation({TwistedRod::Rod()}, effects, options);
  // Twist the free part linearly up to 1 rad at the tip.
  const int n = simulation->model.num_segments();
  for (int s = 1; s < n; ++s) {
    const Quaternion twist(Eigen::AngleAxisd(1.0 * s / (n - 1), Vector3::UnitX()));
    simulation->state.orientations[s] = twist * simulation->state.orientations[s];
  }
  const double initial_rate = MaxTwistRate(*simulation, true);
  ASSERT_GT(initial_rate, 0.5);
  for (int step = 0; step < 500; ++step) simulation->simulator->Step(&simulation->state);
  // 5 s with damping 20 1/s: the torsional modes (omega_1 ~ 30 rad/s) have decayed by e^-50.
  constexpr double kRelaxedFraction = 1e-6;
  EXPECT_LT(MaxTwistRate(*simulation, true), kRelaxedFraction * initial_rate);
}

TEST(RodSimulatorTest, EndTorqueGivesTwistRateTorqueOverTorsionalStiffness) {
  const double torque = 0.01;  // N m about the tangent
  SceneEffects effects;
  effects.angular_damping = 20;
  effects.linear_damping = 20;
  ExternalForce force;
  force.segment = -1;
  force.torque = Vector3(torque, 0, 0);
  effects.external_forces.push_back(force);
  // A small step: XPBD linearises at the predicted pose, which the torque rotates by
  // h^2 T / I_axial per step (0.08 rad at h = 0.01); the resulting bias is O(h^2).
  auto simulation = MakeSimulation({TwistedRod::Rod()}, effects, DirectOptions(0.002));
  for (int step = 0; step < 2500; ++step) simulation->simulator->Step(&simulation->state);
  const double expected = torque / TwistedRod::TorsionalStiffness();  // 0.1 rad/m
  // Omega_z = (2 / l) sin(dtheta / 2) differs from dtheta / l by (l theta')^2 / 24 ~ 4e-6.
  constexpr double kTwistRateTolerance = 1e-4;
  for (int j = 1; j < simulation->model.num_joints(); ++j) {
    const Joint& joint = simulation->model.joints()[j];
    const Vector3 darboux =
        DarbouxVector(simulation->state.orientations[joint.a],
                      simulation->state.orientations[joint.b], joint.rest_relative_rotation,
                      joint.average_length);
    EXPECT_NEAR(darboux.z() / expected, 1.0, kTwistRateTolerance) << "joint " << j;
  }
}

// Runs the paper's bending rod (N = 20) for `num_steps` and returns the segment positions.
std::vector<Vector3> BendingRodPositions(const SimulatorOptions& options, int num_steps,
                                         int* total_iterations = nullptr) {
  auto simulation = MakeSimulation({BendingRod(20)}, Gravity(), options);
  int iterations = 0;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_failed_solves, 0);
    iterations += summary.num_inner_iterations;
  }
  if (total_iterations != nullptr) *total_iterations = iterations;
  return simulation->state.positions;
}

double MaxDeviation(const std::vector<Vector3>& a, const std::vector<Vector3>& b) {
  double deviation = 0;
  for (size_t i = 0; i < a.size(); ++i) deviation = std::max(deviation, (a[i] - b[i]).norm());
  return deviation;
}

struct SolverCase {
  const char* name;
  ProjectionSolverType type;
  warmstart::PreconditionerType preconditioner;
  OperatorForm form;
};

TEST(RodSimulatorTest, AllLinearSolversGiveTheDirectTrajectory) {
  constexpr int kNumSteps = 50;  // 1 s of the bending rod falling from horizontal
  // Inner solves to 1e-10 relative: the trajectories agree with the direct one to far below a
  // micrometre; 1e-6 m leaves room for the growth of differences over 50 steps.
  constexpr double kTrajectoryTolerance = 1e-6;  // m
  const std::vector<Vector3> reference = BendingRodPositions(DirectOptions(0.02), kNumSteps);
  const std::vector<SolverCase> cases = {
      {"direct, matrix-free form", ProjectionSolverType::kDirect,
       warmstart::PreconditionerType::kNone, OperatorForm::kMatrixFree},
      {"cg(none)", ProjectionSolverType::kConjugateGradient, warmstart::PreconditionerType::kNone,
       OperatorForm::kAssembled},
      {"cg(jacobi)", ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kJacobi, OperatorForm::kAssembled},
      {"cg(jacobi), blocks", ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kJacobi, OperatorForm::kBlocks},
      {"cg(jacobi), matrix-free", ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kJacobi, OperatorForm::kMatrixFree},
      {"cg(block_jacobi)", ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kBlockJacobi, OperatorForm::kAssembled},
      {"cg(incomplete_cholesky)", ProjectionSolverType::kConjugateGradient,
       warmstart::PreconditionerType::kIncompleteCholesky, OperatorForm::kAssembled},
      {"gauss_seidel", ProjectionSolverType::kGaussSeidel, warmstart::PreconditionerType::kNone,
       OperatorForm::kAssembled},
      {"cholmod", ProjectionSolverType::kCholmod, warmstart::PreconditionerType::kNone,
       OperatorForm::kAssembled},
      {"block_cholesky", ProjectionSolverType::kBlockCholesky,
       warmstart::PreconditionerType::kNone, OperatorForm::kAssembled},
      // The recycled space changes the path of each solve, not the target it must meet.
      {"deflated_cg(jacobi), blocks", ProjectionSolverType::kDeflatedConjugateGradient,
       warmstart::PreconditionerType::kJacobi, OperatorForm::kBlocks},
      {"deflated_cg(jacobi), matrix-free", ProjectionSolverType::kDeflatedConjugateGradient,
       warmstart::PreconditionerType::kJacobi, OperatorForm::kMatrixFree},
      {"deflated_cg(none)", ProjectionSolverType::kDeflatedConjugateGradient,
       warmstart::PreconditionerType::kNone, OperatorForm::kAssembled},
      {"deflated_cg(block_jacobi)", ProjectionSolverType::kDeflatedConjugateGradient,
       warmstart::PreconditionerType::kBlockJacobi, OperatorForm::kAssembled},
      {"deflated_cg(incomplete_cholesky)", ProjectionSolverType::kDeflatedConjugateGradient,
       warmstart::PreconditionerType::kIncompleteCholesky, OperatorForm::kAssembled},
  };
  for (const SolverCase& solver_case : cases) {
    SimulatorOptions options = DirectOptions(0.02);
    options.solver.type = solver_case.type;
    options.solver.preconditioner = solver_case.preconditioner;
    options.solver.operator_form = solver_case.form;
    options.solver.inner.relative_tolerance = 1e-10;
    options.solver.inner.max_num_iterations = 100000;
    options.solver.inner.policy = warmstart::StoppingPolicy::kPerSystem;
    const double deviation = MaxDeviation(BendingRodPositions(options, kNumSteps), reference);
    EXPECT_LT(deviation, kTrajectoryTolerance) << solver_case.name;
  }
}

SimulatorOptions DeflatedOptions() {
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kDeflatedConjugateGradient;
  options.solver.inner.relative_tolerance = 1e-10;
  options.solver.inner.max_num_iterations = 100000;
  options.solver.inner.policy = warmstart::StoppingPolicy::kPerSystem;
  return options;
}

TEST(RodSimulatorTest, DeflatedConjugateGradientKeepsItsSpaceAcrossOuterIterationsAndSteps) {
  // One solve per step (K = 1): a deflated solve in step s > 0 can only use a space harvested in
  // an earlier step, so the solver object, and its space, must live for the run.
  SimulatorOptions options = DeflatedOptions();
  options.solver.outer = FixedOuterIterations(1);
  auto simulation = MakeSimulation({BendingRod(20)}, Gravity(), options);
  EXPECT_EQ(simulation->simulator->SolverName(), "deflated_conjugate_gradient(jacobi,8)");
  int deflated_steps = 0;
  constexpr int kNumSteps = 20;
  for (int step = 0; step < kNumSteps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    ASSERT_TRUE(summary.finite);
    const warmstart::SolveSummary& solve = simulation->simulator->last_solve_summary();
    EXPECT_TRUE(solve.IsConverged()) << step << ": " << solve.BriefReport();
    if (step == 0) {
      EXPECT_EQ(solve.recycled_dimension, 0) << "nothing to recycle before the first solve";
    }
    deflated_steps += solve.recycled_dimension == options.solver.deflated.recycled_dimension;
  }
  // The refresh rule may drop a space that stopped helping (the next solve is then plain and
  // harvests again), so not every step need be deflated; most must be.
  EXPECT_GE(deflated_steps, kNumSteps / 2);
  // Several outer iterations: the space harvested in one serves the next.
  options.solver.outer = FixedOuterIterations(4);
  auto outer = MakeSimulation({BendingRod(20)}, Gravity(), options);
  const StepSummary summary = outer->simulator->Step(&outer->state);
  EXPECT_EQ(summary.num_outer_iterations, 4);
  EXPECT_EQ(outer->simulator->last_solve_summary().recycled_dimension,
            options.solver.deflated.recycled_dimension)
      << outer->simulator->last_solve_summary().recycled_space_note;
}

TEST(RodSimulatorTest, DeflatedConjugateGradientSavesIterationsOverConjugateGradient) {
  // The same run, the same stopping rule: deflating the lowest modes of S must cost fewer CG
  // iterations than plain Jacobi-CG (measured: 1417 against 2427; the scenes' numbers are in
  // docs/warmstart.md, "Recycled Krylov spaces in the simulators").
  constexpr int kNumSteps = 30;
  SimulatorOptions cg = DeflatedOptions();
  cg.solver.type = ProjectionSolverType::kConjugateGradient;
  int cg_iterations = 0, deflated_iterations = 0;
  BendingRodPositions(cg, kNumSteps, &cg_iterations);
  BendingRodPositions(DeflatedOptions(), kNumSteps, &deflated_iterations);
  RecordProperty("cg_iterations", cg_iterations);
  RecordProperty("deflated_iterations", deflated_iterations);
  EXPECT_LT(deflated_iterations, cg_iterations);
}

TEST(RodSimulatorTest, DeflatedConjugateGradientDropsASpaceOfAnotherSizeAndStillSolves) {
  // Two rods' projection systems (19 and 9 joints: 114 and 54 rows) fed in turn to one solver,
  // as coupled contact rows make the system grow and shrink: each change of size must drop the
  // space (and say so), and every solve must still meet its own criteria, checked here by the
  // residual recomputed from x, and agree with the exact block-tridiagonal solution.
  auto large = MakeSimulation({BendingRod(20)}, Gravity(), DirectOptions(0.02));
  auto small = MakeSimulation({BendingRod(10)}, Gravity(), DirectOptions(0.02));
  large->simulator->Step(&large->state);
  small->simulator->Step(&small->state);
  const ProjectionSystem& large_system = *large->simulator->system();
  const ProjectionSystem& small_system = *small->simulator->system();
  ASSERT_EQ(large_system.rows(), 114);
  ASSERT_EQ(small_system.rows(), 54);
  ProjectionSolverOptions options = DeflatedOptions().solver;
  std::unique_ptr<warmstart::LinearSolver> solver = CreateProjectionSolver(options);
  const auto& deflated = dynamic_cast<const warmstart::DeflatedConjugateGradientSolver&>(*solver);
  BlockTridiagonalSolver direct;
  warmstart::StoppingCriteria criteria;
  criteria.relative_tolerance = 1e-10;
  criteria.max_num_iterations = 100000;
  // The residual is recomputed here in another order of summation than the solver's own check:
  // allow rounding of a few ulps of ||S|| ||x|| on top of the tolerance.
  constexpr double kResidualRoundingFactor = 1.01;
  // ||x - x*|| <= cond(S) ||r|| / ||b|| ||x*||; these stiff rods have cond(S) up to ~1e5
  // (E = 1e5 Pa, bend and stretch rows), so rtol 1e-10 bounds the error by ~1e-5 of ||x*||.
  constexpr double kSolutionTolerance = 1e-5;
  const std::vector<const ProjectionSystem*> sequence = {&large_system, &large_system,
                                                         &small_system, &small_system,
                                                         &large_system, &small_system};
  for (size_t k = 0; k < sequence.size(); ++k) {
    const ProjectionSystem& system = *sequence[k];
    warmstart::Vector rhs(system.rows());
    for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.7 * i + 0.3 * k) * 1e-3;
    warmstart::Vector x;
    const warmstart::SolveSummary summary = solver->Solve(system, rhs, criteria, &x);
    ASSERT_TRUE(summary.IsConverged()) << k << ": " << summary.BriefReport();
    ASSERT_EQ(x.size(), system.rows());
    warmstart::Vector product(system.rows());
    system.Apply(x, product);
    EXPECT_LE((rhs - product).norm(), kResidualRoundingFactor * 1e-10 * rhs.norm()) << k;
    warmstart::Vector exact;
    ASSERT_TRUE(direct.Solve(system, rhs, criteria, &exact).IsConverged());
    EXPECT_LE((x - exact).norm(), kSolutionTolerance * exact.norm()) << k;
    const bool size_changed = k > 0 && sequence[k - 1]->rows() != system.rows();
    if (size_changed) {
      EXPECT_EQ(summary.recycled_dimension, 0) << k;
      EXPECT_NE(summary.recycled_space_note.find("recycled space dropped: it has"),
                std::string::npos)
          << k << ": " << summary.recycled_space_note;
    } else if (k > 0) {
      EXPECT_GT(summary.recycled_dimension, 0) << k << ": " << summary.recycled_space_note;
    }
    // After every solve a fresh space of the new size is kept.
    EXPECT_EQ(deflated.recycled_space().rows(), system.rows()) << k;
  }
}

TEST(RodSimulatorTest, RejectsInvalidRecycledSpaceOptionsWithTheKeyNamed) {
  SimulatorOptions options = DeflatedOptions();
  std::string error;
  EXPECT_TRUE(CheckSimulatorOptions(options, &error)) << error;
  options.solver.deflated.recycled_dimension = 0;
  EXPECT_FALSE(CheckSimulatorOptions(options, &error));
  EXPECT_EQ(error, "solver.recycled_dimension: value 0 is out of range ([1, 256], an integer)");
  EXPECT_EQ(RodSimulator::Create(RodModel(), options, &error), nullptr);
  options.solver.deflated.recycled_dimension = 8;
  options.solver.deflated.max_rate_ratio = -1;
  EXPECT_FALSE(CheckSimulatorOptions(options, &error));
  EXPECT_EQ(error, "solver.max_rate_ratio: value -1 is out of range (> 0)");
  // The space's fields are not read by cg, so they are not validated there.
  options.solver.type = ProjectionSolverType::kConjugateGradient;
  EXPECT_TRUE(CheckSimulatorOptions(options, &error)) << error;
  // incomplete_cholesky needs the entries of S, as for cg.
  options = DeflatedOptions();
  options.solver.preconditioner = warmstart::PreconditionerType::kIncompleteCholesky;
  options.solver.operator_form = OperatorForm::kMatrixFree;
  EXPECT_FALSE(CheckSimulatorOptions(options, &error));
  EXPECT_NE(error.find("deflated_conjugate_gradient(incomplete_cholesky,8)"), std::string::npos)
      << error;
}

TEST(RodSimulatorTest, NonlinearGaussSeidelConvergesToTheDirectTrajectory) {
  // Per-joint XPBD converges to the same constraint manifold, but slowly (1000 sweeps leave
  // |C + alpha_tilde lambda| ~ 1e-8, measured) and along another path: the accumulated correction
  // M^-1 sum_j J_j^T dlambda_j depends on where each J_j was evaluated. Measured deviation after
  // 20 steps: 2.6e-3 m on a 4 m rod whose tip moves ~1.2 m.
  constexpr double kTrajectoryTolerance = 5e-3;  // m
  SimulatorOptions direct = DirectOptions(0.02, 100);
  direct.solver.outer.violation_tolerance = 1e-10;
  SimulatorOptions xpbd = direct;
  xpbd.solver.type = ProjectionSolverType::kXpbdGaussSeidel;
  xpbd.solver.outer.max_num_outer_iterations = 1000;
  const double deviation =
      MaxDeviation(BendingRodPositions(xpbd, 20), BendingRodPositions(direct, 20));
  EXPECT_LT(deviation, kTrajectoryTolerance);
}

TEST(RodSimulatorTest, NonlinearGaussSeidelSkipsAndCountsJointsWhoseLocalSolveFails) {
  // A segment whose position is not finite makes the local systems of its two joints non-finite.
  // Each sweep must skip both (counted), leave their multipliers alone and keep every other
  // segment finite, and the step must report itself as not finite.
  constexpr int kSweeps = 5;
  SimulatorOptions options = DirectOptions(0.01, kSweeps);
  options.solver.type = ProjectionSolverType::kXpbdGaussSeidel;
  auto simulation = MakeSimulation({BendingRod(10)}, Gravity(), options);
  constexpr int kBroken = 5;
  simulation->state.positions[kBroken].x() = std::numeric_limits<double>::quiet_NaN();
  const StepSummary summary = simulation->simulator->Step(&simulation->state);
  EXPECT_FALSE(summary.finite);
  EXPECT_EQ(summary.num_outer_iterations, kSweeps);
  EXPECT_EQ(summary.num_failed_local_solves, 2 * kSweeps);
  for (int j : {kBroken - 1, kBroken}) {
    EXPECT_TRUE(simulation->state.multipliers.segment<6>(6 * j).isZero()) << "joint " << j;
  }
  for (int s = 0; s < simulation->model.num_segments(); ++s) {
    if (s == kBroken) continue;
    EXPECT_TRUE(simulation->state.positions[s].allFinite()) << "segment " << s;
  }
}

TEST(RodSimulatorTest, PerStepStoppingSavesIterationsAndKeepsTheAccuracy) {
  constexpr int kNumSteps = 50;
  const std::vector<Vector3> reference = BendingRodPositions(DirectOptions(0.02), kNumSteps);
  SimulatorOptions options;
  options.solver.inner.relative_tolerance = 1e-6;
  int per_system_iterations = 0, per_step_iterations = 0, walker_iterations = 0;
  options.solver.inner.policy = warmstart::StoppingPolicy::kPerSystem;
  const double per_system = MaxDeviation(BendingRodPositions(options, kNumSteps, &per_system_iterations), reference);
  options.solver.inner.policy = warmstart::StoppingPolicy::kPerStep;
  const double per_step = MaxDeviation(BendingRodPositions(options, kNumSteps, &per_step_iterations), reference);
  options.solver.inner.policy = warmstart::StoppingPolicy::kEisenstatWalker;
  const double walker = MaxDeviation(BendingRodPositions(options, kNumSteps, &walker_iterations), reference);
  EXPECT_LT(per_step_iterations, per_system_iterations);
  EXPECT_LT(walker_iterations, per_system_iterations);
  // per_step drops only work on corrections below rtol ||b_0||: its trajectory stays within
  // 1e-4 m of the direct one after 50 steps (measured 1.9e-5 m; per_system 5e-6 m).
  constexpr double kPolicyTolerance = 1e-4;  // m
  EXPECT_LT(per_system, kPolicyTolerance);
  EXPECT_LT(per_step, kPolicyTolerance);
  // Eisenstat-Walker solves the first system loosely (eta_0 = 0.1); the constraints end as
  // satisfied as with per_step, but the path of the outer iterations, and with it the step's
  // momentum balance, changes (measured 1.2e-2 m, see docs/rod_simulator.md).
  constexpr double kLooseFirstSolveTolerance = 5e-2;  // m
  EXPECT_LT(walker, kLooseFirstSolveTolerance);
}

TEST(RodSimulatorTest, EveryClassicalWarmStartPlugsInAndKeepsTheTrajectory) {
  constexpr int kNumSteps = 30;
  // rtol 1e-6 per solve; over 30 steps the trajectories differ from the direct one by up to
  // 8e-5 m (measured), whatever the guess: the guess changes the iterate CG stops at, not the
  // target it meets.
  constexpr double kTrajectoryTolerance = 2e-4;  // m
  const std::vector<Vector3> reference = BendingRodPositions(DirectOptions(0.02), kNumSteps);
  for (warmstart::WarmStartType type :
       {warmstart::WarmStartType::kZero, warmstart::WarmStartType::kPrevious,
        warmstart::WarmStartType::kExtrapolation, warmstart::WarmStartType::kProjection}) {
    SimulatorOptions options;
    options.warm_start.type = type;
    const double deviation = MaxDeviation(BendingRodPositions(options, kNumSteps), reference);
    EXPECT_LT(deviation, kTrajectoryTolerance) << warmstart::WarmStartTypeToString(type);
  }
}

TEST(RodSimulatorTest, GuessOnlyAppliesTheGuessWithoutASolveAndSaysSo) {
  // With the zero guess and no solve, nothing corrects the inertial prediction: every free
  // segment falls freely, (1/2) g t^2 after the steps (symplectic Euler: g h^2 n(n+1)/2).
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kGuessOnly;
  auto simulation = MakeSimulation({BendingRod(10)}, Gravity(), options);
  const Vector3 start = simulation->state.positions[9];
  constexpr int kSteps = 5;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_EQ(summary.num_inner_iterations, 0);
    EXPECT_EQ(summary.num_unconverged_solves, options.solver.outer.max_num_outer_iterations);
    EXPECT_EQ(summary.num_failed_solves, 0);
  }
  const double h = options.time_step_in_seconds;
  EXPECT_NEAR(simulation->state.positions[9].y() - start.y(),
              -kGravity * h * h * kSteps * (kSteps + 1) / 2, 1e-12);
  EXPECT_EQ(simulation->simulator->SolverName(), "guess_only");

  // A non-zero guess is applied as it is: the rod moves differently than in free fall, and still
  // no solver iteration runs.
  class ConstantGuess final : public warmstart::WarmStart {
   public:
    std::string Name() const override { return "constant"; }

   protected:
    void DoPredictGuess(const warmstart::LinearOperator&, const warmstart::Vector& rhs,
                        warmstart::Vector* guess) override {
      *guess = warmstart::Vector::Constant(rhs.size(), 1e-4);
    }
  } constant;
  auto guided = MakeSimulation({BendingRod(10)}, Gravity(), options);
  guided->simulator->set_warm_start(&constant);
  for (int step = 0; step < kSteps; ++step) {
    EXPECT_EQ(guided->simulator->Step(&guided->state).num_inner_iterations, 0);
  }
  EXPECT_GT((guided->state.positions[9] - simulation->state.positions[9]).norm(), 1e-6);
}

TEST(RodSimulatorTest, OuterLoopStopsOnceTheViolationIsBelowTheTolerance) {
  SimulatorOptions options = DirectOptions(0.02, 50);
  options.solver.outer.violation_tolerance = 1e-8;
  auto simulation = MakeSimulation({BendingRod(20)}, Gravity(), options);
  for (int step = 0; step < 10; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_LT(summary.num_outer_iterations, 50);
    EXPECT_LT(summary.max_constraint_violation, 1e-8);
  }
}

TEST(RodSimulatorTest, SubstepsAreStepsOfHOverKAndTheStepSummaryAddsThemUp) {
  // A step of h with K substeps runs the same operations as K steps of h / K (0.02 / 4 is exact
  // in binary), so the states agree bit for bit; the step's summary is the sum of the substeps'
  // counts, the maximum of their violations and the conjunction of their converged flags.
  constexpr int kSubsteps = 4;
  SimulatorOptions substepped = DirectOptions(0.02);
  substepped.num_substeps = kSubsteps;
  SimulatorOptions small = DirectOptions(0.02 / kSubsteps);
  auto a = MakeSimulation({BendingRod(12)}, Gravity(), substepped);
  auto b = MakeSimulation({BendingRod(12)}, Gravity(), small);
  for (int step = 0; step < 10; ++step) {
    const StepSummary big = a->simulator->Step(&a->state);
    int outer = 0;
    double violation = 0;
    bool converged = true;
    size_t num_violations = 0;
    for (int k = 0; k < kSubsteps; ++k) {
      const StepSummary part = b->simulator->Step(&b->state);
      outer += part.num_outer_iterations;
      violation = std::max(violation, part.violation);
      converged = converged && part.converged;
      num_violations += part.violations.size();
    }
    EXPECT_EQ(big.num_outer_iterations, outer) << step;
    EXPECT_EQ(big.violation, violation) << step;
    EXPECT_EQ(big.converged, converged) << step;
    EXPECT_EQ(big.violations.size(), num_violations) << step;
  }
  for (int s = 0; s < a->model.num_segments(); ++s) {
    EXPECT_EQ(a->state.positions[s], b->state.positions[s]) << s;
    EXPECT_EQ(a->state.orientations[s].coeffs(), b->state.orientations[s].coeffs()) << s;
  }
  EXPECT_EQ(a->state.time, b->state.time);
  EXPECT_GT((a->state.positions.back() - MakeInitialState(a->model).positions.back()).norm(), 0.01)
      << "the rod must have moved for the comparison to mean anything";
}

TEST(RodSimulatorTest, AStepThatDoesNotConvergeIsSplitIntoTheSubstepsOfASmallerStep) {
  // The soft rod at h = 0.05 s with a cap of 3 outer iterations: some steps end above the
  // tolerance (the case above needs up to 11). With max_substeps = 8 such a step runs again from
  // its start with 2, 4, 8 substeps until one converges and keeps that attempt, so each step is
  // bit for bit a simulator's step with that many substeps from the same state (0.05 / 2^k is the
  // same arithmetic); every step converges; and the step's counts include the abandoned attempts,
  // each of which stops at its first unconverged substep (the step is split again anyway).
  constexpr int kSteps = 40;
  SimulatorOptions capped = DirectOptions(0.05, 3);
  SimulatorOptions split = capped;
  split.max_substeps = 8;
  auto a = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), split);
  std::vector<std::unique_ptr<Simulation>> fixed;  // 1, 2, 4 and 8 substeps, for each step
  for (int substeps : {1, 2, 4, 8}) {
    SimulatorOptions options = capped;
    options.num_substeps = substeps;
    fixed.push_back(MakeSimulation({BendingRod(30, 1e4)}, Gravity(), options));
  }
  // One substep of each attempt as a step of its own (h / 2^k, one substep), for the cost of an
  // attempt that stops at its first unconverged substep.
  std::vector<std::unique_ptr<Simulation>> fine;
  for (int substeps : {1, 2, 4}) {
    SimulatorOptions options = capped;
    options.time_step_in_seconds = capped.time_step_in_seconds / substeps;
    fine.push_back(MakeSimulation({BendingRod(30, 1e4)}, Gravity(), options));
  }
  int num_split = 0, num_cut_short = 0;
  for (int step = 0; step < kSteps; ++step) {
    const RodState start = a->state;
    std::vector<StepSummary> attempts;
    for (auto& simulation : fixed) {
      simulation->state = start;
      attempts.push_back(simulation->simulator->Step(&simulation->state));
    }
    const StepSummary summary = a->simulator->Step(&a->state);
    int kept = 0;
    while (kept < 3 && !attempts[kept].converged) ++kept;
    ASSERT_TRUE(summary.converged) << step;
    EXPECT_EQ(summary.num_substeps, 1 << kept) << step;
    EXPECT_EQ(summary.num_abandoned_attempts, kept) << step;
    int outer = attempts[kept].num_outer_iterations;
    for (int k = 0; k < kept; ++k) {
      // The abandoned attempt with 2^k substeps: its substeps up to the first unconverged one.
      fine[k]->state = start;
      for (int substep = 0; substep < (1 << k); ++substep) {
        const StepSummary part = fine[k]->simulator->Step(&fine[k]->state);
        outer += part.num_outer_iterations;
        if (part.converged) continue;
        if (substep + 1 < (1 << k)) ++num_cut_short;
        break;
      }
    }
    EXPECT_EQ(summary.num_outer_iterations, outer) << step;
    EXPECT_EQ(summary.violations, attempts[kept].violations) << step;
    EXPECT_EQ(summary.violation, attempts[kept].violation) << step;
    for (int s = 0; s < a->model.num_segments(); ++s) {
      ASSERT_EQ(a->state.positions[s], fixed[kept]->state.positions[s]) << step << " " << s;
      ASSERT_EQ(a->state.orientations[s].coeffs(), fixed[kept]->state.orientations[s].coeffs());
    }
    EXPECT_EQ(a->state.time, fixed[kept]->state.time);
    if (kept > 0) ++num_split;
  }
  EXPECT_GT(num_split, 0) << "the case must have steps that do not converge in one";
  EXPECT_GT(num_cut_short, 0) << "the case must have an attempt that stops before its last substep";
}

TEST(RodSimulatorTest, AStepThatConvergesIsNeverSplit) {
  // max_substeps only acts on unconverged steps: a run whose steps converge is bit for bit the
  // run without it.
  SimulatorOptions split = DirectOptions(0.02);
  split.max_substeps = 16;
  auto a = MakeSimulation({BendingRod(20)}, Gravity(), split);
  auto b = MakeSimulation({BendingRod(20)}, Gravity(), DirectOptions(0.02));
  for (int step = 0; step < 20; ++step) {
    const StepSummary summary = a->simulator->Step(&a->state);
    ASSERT_TRUE(b->simulator->Step(&b->state).converged);
    EXPECT_EQ(summary.num_substeps, 1);
    EXPECT_EQ(summary.num_abandoned_attempts, 0);
  }
  for (int s = 0; s < a->model.num_segments(); ++s) {
    EXPECT_EQ(a->state.positions[s], b->state.positions[s]) << s;
  }
}

TEST(RodSimulatorTest, AWarmStartedSplitStepIsTheStepOfItsSubstepsFromTheSameMultipliers) {
  // The soft rod of the split test above, each step starting from the previous step's joint
  // multipliers (multiplier_warm_start "all"). The split run and a run that is told each step's
  // substeps (set_num_substeps: the split run's choice, no attempt abandoned) carry their
  // multipliers over the same steps, so they agree bit for bit at every step: an attempt that
  // runs again starts from the multipliers the step started from, not from those the abandoned
  // attempt ended with, and its substep k > 1 from substep k - 1's.
  constexpr int kSteps = 40;
  SimulatorOptions warm = DirectOptions(0.05, 3);
  warm.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  SimulatorOptions split = warm;
  split.max_substeps = 8;
  auto a = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), split);
  auto b = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), warm);
  int num_split = 0, num_warm_starts = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = a->simulator->Step(&a->state);
    std::string error;
    ASSERT_TRUE(b->simulator->set_num_substeps(summary.num_substeps, &error)) << error;
    const StepSummary fixed = b->simulator->Step(&b->state);
    EXPECT_EQ(summary.converged, fixed.converged) << step;
    EXPECT_EQ(fixed.num_abandoned_attempts, 0) << step;
    EXPECT_EQ(summary.violations, fixed.violations) << step;
    EXPECT_EQ(summary.violation, fixed.violation) << step;
    for (int s = 0; s < a->model.num_segments(); ++s) {
      ASSERT_EQ(a->state.positions[s], b->state.positions[s]) << step << " " << s;
      ASSERT_EQ(a->state.orientations[s].coeffs(), b->state.orientations[s].coeffs());
    }
    EXPECT_EQ(a->state.time, b->state.time);
    if (summary.num_abandoned_attempts > 0) ++num_split;
    num_warm_starts += fixed.num_multiplier_warm_starts;
  }
  EXPECT_GT(num_split, 0) << "the case must have steps that do not converge in one";
  EXPECT_GT(num_warm_starts, 0) << "substeps must start from recalled multipliers";
}

TEST(RodSimulatorTest, AWarmStartedRerunAttemptIsAFreshSimulatorsStepWithThoseSubsteps) {
  // From the states of a split, warm-started run: a fresh split simulator and fresh simulators
  // with 1, 2, 4 and 8 substeps (no multipliers to recall at their first substep) take one
  // step; the split one must equal the fixed one with the substeps it kept. Were the abandoned
  // attempt's multipliers left behind, the kept attempt's first substep would recall them where
  // the fixed simulator recalls nothing.
  constexpr int kSteps = 30;
  SimulatorOptions warm = DirectOptions(0.05, 3);
  warm.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  SimulatorOptions split = warm;
  split.max_substeps = 8;
  auto run = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), split);
  int num_split = 0;
  for (int step = 0; step < kSteps; ++step) {
    auto a = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), split);
    a->state = run->state;
    const StepSummary summary = a->simulator->Step(&a->state);
    SimulatorOptions options = warm;
    options.num_substeps = summary.num_substeps;
    auto fixed = MakeSimulation({BendingRod(30, 1e4)}, Gravity(), options);
    fixed->state = run->state;
    const StepSummary kept = fixed->simulator->Step(&fixed->state);
    EXPECT_EQ(summary.violations, kept.violations) << step;
    for (int s = 0; s < a->model.num_segments(); ++s) {
      ASSERT_EQ(a->state.positions[s], fixed->state.positions[s]) << step << " " << s;
      ASSERT_EQ(a->state.orientations[s].coeffs(), fixed->state.orientations[s].coeffs());
    }
    if (summary.num_abandoned_attempts > 0) ++num_split;
    run->simulator->Step(&run->state);
  }
  EXPECT_GT(num_split, 0) << "the case must have steps that do not converge in one";
}

TEST(RodSimulatorTest, AWarmStartedStepThatConvergesIsNeverSplit) {
  // max_substeps with multiplier_warm_start "all" on a run whose steps converge: bit for bit
  // the run without it (saving the step's start changes nothing), warm starts taken.
  SimulatorOptions warm = DirectOptions(0.02);
  warm.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  SimulatorOptions split = warm;
  split.max_substeps = 16;
  auto a = MakeSimulation({BendingRod(20)}, Gravity(), split);
  auto b = MakeSimulation({BendingRod(20)}, Gravity(), warm);
  int num_warm_starts = 0;
  for (int step = 0; step < 20; ++step) {
    const StepSummary summary = a->simulator->Step(&a->state);
    const StepSummary plain = b->simulator->Step(&b->state);
    ASSERT_TRUE(plain.converged) << step;
    EXPECT_EQ(summary.num_substeps, 1);
    EXPECT_EQ(summary.num_abandoned_attempts, 0);
    EXPECT_EQ(summary.violations, plain.violations) << step;
    num_warm_starts += summary.num_multiplier_warm_starts;
  }
  for (int s = 0; s < a->model.num_segments(); ++s) {
    EXPECT_EQ(a->state.positions[s], b->state.positions[s]) << s;
    EXPECT_EQ(a->state.orientations[s].coeffs(), b->state.orientations[s].coeffs()) << s;
  }
  EXPECT_GT(num_warm_starts, 0);
}

TEST(RodSimulatorTest, SetNumSubstepsRefusesWhatTheOptionsRefuseWithTheKeyNamed) {
  SimulatorOptions split = DirectOptions(0.02);
  split.max_substeps = 4;
  auto simulation = MakeSimulation({BendingRod(5)}, Gravity(), split);
  std::string error;
  EXPECT_TRUE(simulation->simulator->set_num_substeps(2, &error)) << error;
  EXPECT_EQ(simulation->simulator->options().num_substeps, 2);
  EXPECT_FALSE(simulation->simulator->set_num_substeps(4, &error));
  EXPECT_NE(error.find("max_substeps: value 4"), std::string::npos) << error;
  EXPECT_FALSE(simulation->simulator->set_num_substeps(0, &error));
  EXPECT_NE(error.find("substeps"), std::string::npos) << error;
  EXPECT_EQ(simulation->simulator->options().num_substeps, 2);
}

TEST(RodSimulatorTest, MaxSubstepsIsRefusedWhereItCannotActWithTheKeyNamed) {
  auto refused = [](SimulatorOptions options, const std::string& why) {
    std::string error;
    EXPECT_FALSE(options.IsValid(&error)) << why;
    EXPECT_NE(error.find("max_substeps: value"), std::string::npos) << error;
    EXPECT_NE(error.find(why), std::string::npos) << error;
  };
  SimulatorOptions options = DirectOptions(0.02);
  std::string error;
  options.max_substeps = 0;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.max_substeps = 4;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.num_substeps = 4;
  refused(options, "above substeps (4)");
  options.num_substeps = 1;
  options.max_substeps = kMaxNumSubsteps + 1;
  refused(options, "out of range ([0, 1000]");
  options.max_substeps = 4;
  options.solver.outer = FixedOuterIterations(4);
  refused(options, "solver.constraint_tolerance");
  // Warm-started multipliers are allowed: each attempt starts from the step's start
  // (AWarmStartedSplitStepIsTheStepOfItsSubstepsFromTheSameMultipliers).
  options = DirectOptions(0.02);
  options.max_substeps = 4;
  for (MultiplierWarmStart start : {MultiplierWarmStart::kContacts, MultiplierWarmStart::kAll}) {
    options.solver.contact_projection = ContactProjection::kCoupled;
    options.solver.multiplier_warm_start = start;
    EXPECT_TRUE(options.IsValid(&error)) << error;
  }
}

TEST(RodSimulatorTest, StateAwareWarmStartReadsTheRodContextFromTheSystem) {
  class RecordingWarmStart final : public warmstart::WarmStart {
   public:
    std::string Name() const override { return "recording"; }
    int num_contexts = 0, last_outer_iteration = -1, num_segments = 0, num_begins = 0;

   protected:
    void DoBeginOuterIteration(int) override { ++num_begins; }
    void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector&,
                        warmstart::Vector* guess) override {
      const RodStepContext* context = RodContextOf(op);
      ASSERT_NE(context, nullptr);
      ++num_contexts;
      last_outer_iteration = context->outer_iteration;
      num_segments = static_cast<int>(context->state->positions.size());
      guess->setZero();
    }
  };
  SimulatorOptions options;
  options.solver.outer.violation_tolerance = 0;  // the paper's fixed count: 4 outer iterations
  options.solver.outer.max_num_outer_iterations = 4;
  auto simulation = MakeSimulation({BendingRod(10)}, Gravity(), options);
  RecordingWarmStart warm_start;
  simulation->simulator->set_warm_start(&warm_start);
  simulation->simulator->Step(&simulation->state);
  EXPECT_EQ(warm_start.num_contexts, 4);
  EXPECT_EQ(warm_start.num_begins, 4);
  EXPECT_EQ(warm_start.last_outer_iteration, 3);
  EXPECT_EQ(warm_start.num_segments, 10);
  EXPECT_EQ(simulation->simulator->WarmStartName(), "recording");
  // An operator that is not a step's system carries no context.
  warmstart::SparseMatrix matrix(2, 2);
  matrix.setIdentity();
  EXPECT_EQ(RodContextOf(warmstart::SparseMatrixOperator(matrix)), nullptr);
}

// Hard cases: each must stay finite with every segment within a box around the rod's reach.
void ExpectFiniteAndBounded(const std::vector<RodDescription>& rods, const SceneEffects& effects,
                            const SimulatorOptions& options, int num_steps, const char* name) {
  auto simulation = MakeSimulation(rods, effects, options);
  double reach = 0;
  for (const RodDescription& rod : rods) reach = std::max(reach, rod.length);
  // A rod swinging under gravity never leaves the sphere of its length around the clamp;
  // 1.5x allows for the first segment's half length and transients.
  const double bound = 1.5 * reach + 0.1;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    if (!summary.finite) {
      ADD_FAILURE() << name << ": not finite at step " << step;
      return;
    }
  }
  for (const Vector3& x : simulation->state.positions) {
    ASSERT_LT(x.norm(), bound) << name;
  }
}

TEST(RodSimulatorTest, HardCasesStayFiniteAndBounded) {
  const SceneEffects gravity = Gravity();
  for (double young_modulus : {1e4, 1e6, 1e8, 1e10}) {
    ExpectFiniteAndBounded({BendingRod(30, young_modulus)}, gravity, DirectOptions(0.02), 300,
                           "Young's modulus sweep, direct");
    SimulatorOptions cg;
    ExpectFiniteAndBounded({BendingRod(30, young_modulus)}, gravity, cg, 100,
                           "Young's modulus sweep, cg");
  }
  ExpectFiniteAndBounded({BendingRod(2)}, gravity, DirectOptions(0.02), 300, "N = 2");
  ExpectFiniteAndBounded({BendingRod(2000)}, gravity, DirectOptions(0.02), 10, "N = 2000");
  ExpectFiniteAndBounded({BendingRod(30)}, gravity, DirectOptions(1e-4), 300, "h = 1e-4");
  ExpectFiniteAndBounded({BendingRod(30)}, gravity, DirectOptions(0.05), 300, "h = 0.05");
  ExpectFiniteAndBounded({BendingRod(10)}, gravity, DirectOptions(0.02), 10000, "10,000 steps");
  RodDescription short_segments = BendingRod(200);
  short_segments.length = 1.0;
  short_segments.radius = 0.05;  // segments of 5 mm, a tenth of the radius
  ExpectFiniteAndBounded({short_segments}, gravity, DirectOptions(0.02), 300,
                         "segments shorter than the radius");
  RodDescription both = BendingRod(30);
  both.fixed = FixedEnds::kBoth;
  ExpectFiniteAndBounded({both}, gravity, DirectOptions(0.02), 300, "both ends fixed");
  SimulatorOptions xpbd = DirectOptions(0.02, 20);
  xpbd.solver.type = ProjectionSolverType::kXpbdGaussSeidel;
  ExpectFiniteAndBounded({BendingRod(30, 1e10)}, gravity, xpbd, 100, "xpbd_gauss_seidel, stiff");
}

TEST(RodSimulatorTest, ContactHandlerIsCalledAtLines6And13AndAfterTheVelocities) {
  class CountingHandler final : public ContactHandler {
   public:
    void GenerateCandidates(const RodModel&, const RodState&, const RodState&) override {
      ++num_candidate_calls;
    }
    void Project(const RodModel&, double, RodState*) override { ++num_project_calls; }
    void AfterVelocityUpdate(const RodModel&, const RodState&, double, RodState*) override {
      ++num_after_velocity_calls;
    }
    int num_candidate_calls = 0, num_project_calls = 0, num_after_velocity_calls = 0;
  };
  SimulatorOptions fixed_count;
  fixed_count.solver.outer.violation_tolerance = 0;  // the paper's fixed count K = 4
  fixed_count.solver.outer.max_num_outer_iterations = 4;
  auto simulation = MakeSimulation({BendingRod(5)}, Gravity(), fixed_count);
  CountingHandler handler;
  simulation->simulator->set_contact_handler(&handler);
  simulation->simulator->Step(&simulation->state);
  EXPECT_EQ(handler.num_candidate_calls, 1);
  EXPECT_EQ(handler.num_project_calls, 4);  // once per outer iteration
  EXPECT_EQ(handler.num_after_velocity_calls, 1);
  EXPECT_EQ(simulation->simulator->EffectNames(), (std::vector<std::string>{"gravity", "contacts"}));
}

TEST(RodSimulatorTest, AConvergedStepWithAMissedContactIsUnconvergedAndSplit) {
  // A handler whose candidates are always complete but for the first (sub)step of each step,
  // which ends with a missed overlap of 0.01 (depth over length): that substep is reported
  // unconverged with the missed depth as its violation; with max_substeps the step runs again
  // with 2 substeps, whose projections miss nothing, and converges.
  class MissingHandler final : public ContactHandler {
   public:
    void GenerateCandidates(const RodModel&, const RodState&, const RodState&) override {
      ++num_generate_calls;
    }
    void Project(const RodModel&, double, RodState*) override {}
    double MissedContactViolation(const RodModel&, const RodState&) override {
      ++num_missed_calls;
      return num_generate_calls == 1 ? 0.01 : 0.0;
    }
    int num_generate_calls = 0, num_missed_calls = 0;
  };
  SimulatorOptions options = DirectOptions(0.02);
  auto simulation = MakeSimulation({BendingRod(5)}, Gravity(), options);
  MissingHandler handler;
  simulation->simulator->set_contact_handler(&handler);
  StepSummary summary = simulation->simulator->Step(&simulation->state);
  EXPECT_FALSE(summary.converged);
  EXPECT_EQ(summary.violation, 0.01);
  EXPECT_EQ(summary.num_missed_contact_endings, 1);
  EXPECT_EQ(handler.num_missed_calls, 1);

  options.max_substeps = 2;
  simulation = MakeSimulation({BendingRod(5)}, Gravity(), options);
  MissingHandler splitting;
  simulation->simulator->set_contact_handler(&splitting);
  summary = simulation->simulator->Step(&simulation->state);
  EXPECT_TRUE(summary.converged);
  EXPECT_EQ(summary.num_substeps, 2);
  EXPECT_EQ(summary.num_abandoned_attempts, 1);
  EXPECT_EQ(summary.num_missed_contact_endings, 1);  // the abandoned attempt's
  EXPECT_EQ(splitting.num_generate_calls, 3);
  EXPECT_LT(summary.violation, options.solver.outer.violation_tolerance);

  // Without a tolerance (a fixed count) nothing claims convergence and nothing is checked.
  SimulatorOptions fixed = DirectOptions(0.02);
  fixed.solver.outer = FixedOuterIterations(4);
  simulation = MakeSimulation({BendingRod(5)}, Gravity(), fixed);
  MissingHandler unchecked;
  simulation->simulator->set_contact_handler(&unchecked);
  simulation->simulator->Step(&simulation->state);
  EXPECT_EQ(unchecked.num_missed_calls, 0);
}

TEST(RodSimulatorTest, ContactViolationKeepsTheOuterLoopRunningUntilItIsBelowTheTolerance) {
  // A straight rod falling under gravity satisfies its joints at the prediction, so only the
  // contact violation can keep the loop going. This handler reports a violation that each
  // projection halves: from 1, the loop must run until 2^-k < tolerance, then stop.
  class HalvingHandler final : public ContactHandler {
   public:
    void GenerateCandidates(const RodModel&, const RodState&, const RodState&) override {
      violation = 1.0;
    }
    void Project(const RodModel&, double, RodState*) override {
      violation *= 0.5;
      ++num_project_calls;
    }
    double Violation(const RodModel&, const RodState&) const override { return violation; }
    double violation = 0.0;
    int num_project_calls = 0;
  };
  constexpr double kTolerance = 1e-3;  // 2^-10 = 9.8e-4 is the first value below it
  for (ProjectionSolverType type :
       {ProjectionSolverType::kDirect, ProjectionSolverType::kXpbdGaussSeidel}) {
    SimulatorOptions options;
    options.solver.type = type;
    options.solver.outer.violation_tolerance = kTolerance;
    auto simulation = MakeSimulation({BendingRod(5)}, {}, options);
    HalvingHandler handler;
    simulation->simulator->set_contact_handler(&handler);
    const StepSummary summary = simulation->simulator->Step(&simulation->state);
    EXPECT_EQ(handler.num_project_calls, 10) << ProjectionSolverTypeToString(type);
    EXPECT_TRUE(summary.converged) << ProjectionSolverTypeToString(type);
    EXPECT_LT(summary.violation, kTolerance) << ProjectionSolverTypeToString(type);
    // With a cap below 10 the step ends above the tolerance and says so.
    options.solver.outer.max_num_outer_iterations = 6;
    auto capped = MakeSimulation({BendingRod(5)}, {}, options);
    HalvingHandler capped_handler;
    capped->simulator->set_contact_handler(&capped_handler);
    const StepSummary capped_summary = capped->simulator->Step(&capped->state);
    EXPECT_EQ(capped_handler.num_project_calls, 6) << ProjectionSolverTypeToString(type);
    EXPECT_FALSE(capped_summary.converged) << ProjectionSolverTypeToString(type);
    EXPECT_NEAR(capped_summary.violation, 1.0 / 64, 1e-15) << ProjectionSolverTypeToString(type);
  }
}

TEST(RodSimulatorTest, SummaryListsOnlyTheEffectsThatRan) {
  auto plain = MakeSimulation({BendingRod(5)}, {}, SimulatorOptions{});
  EXPECT_TRUE(plain->simulator->EffectNames().empty());
  auto falling = MakeSimulation({BendingRod(5)}, Gravity(), SimulatorOptions{});
  EXPECT_EQ(falling->simulator->EffectNames(), std::vector<std::string>{"gravity"});
}

TEST(RodSimulatorTest, RejectsMatrixFreeOperatorForGaussSeidel) {
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kGaussSeidel;
  options.solver.operator_form = OperatorForm::kMatrixFree;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << "the ranges are fine: " << error;
  EXPECT_FALSE(CheckSimulatorOptions(options, &error));
  EXPECT_NE(error.find("matrix_free"), std::string::npos) << error;
  EXPECT_EQ(RodSimulator::Create(RodModel(), options, &error), nullptr);
  EXPECT_NE(error.find("gauss_seidel"), std::string::npos) << error;
}

TEST(RodSimulatorDeathTest, StepWithAStateOfAnotherModelAborts) {
  auto simulation = MakeSimulation({BendingRod(5)}, {}, SimulatorOptions{});
  RodState wrong = simulation->state;
  wrong.positions.pop_back();
  EXPECT_DEATH(simulation->simulator->Step(&wrong), "does not match the model");
}

TEST(RodSimulatorTest, RejectsNonPositiveTimeStep) {
  SimulatorOptions options;
  options.time_step_in_seconds = 0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("time_step"), std::string::npos) << error;
}

}  // namespace
}  // namespace rod

