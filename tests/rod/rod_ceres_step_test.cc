// Tests of the Ceres rod step: agreement with a converged XPBD step (cantilever, soft rod), warm
// starts against the cold start p*, NaN reported as failure, bad options rejected.
#include "rod/rod_ceres_step.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include <algorithm>

#include "rod/rod_kernels.h"
#include "rod/rod_simulator.h"

namespace rod {
namespace {

constexpr double kGravity = 9.81;  // m/s^2

SceneEffects Gravity() {
  SceneEffects effects;
  effects.gravity = Vector3(0, -kGravity, 0);
  return effects;
}

RodModel BuildModel(const RodDescription& rod, const SceneEffects& effects) {
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build({rod}, effects, &model, &error)) << error;
  return model;
}

// A stiff cantilever in the linear regime (as in rod_simulator_test): 16 free segments plus the
// clamp segment, L_free = 1 m, r = 0.01 m, E = 1e10 Pa.
RodDescription Cantilever() {
  RodDescription rod;
  rod.num_segments = 17;
  rod.length = 17.0 / 16.0;
  rod.radius = 0.01;
  rod.young_modulus = 1e10;
  return rod;
}

// The paper's soft bending rod (Figure 8 default): N = 30, L = 4 m, r = 0.05 m, E = 1e5 Pa,
// horizontal and fixed at the first segment, so that it falls and swings into a hanging pose.
RodDescription SoftRod(double young_modulus = 1e5) {
  RodDescription rod;
  rod.num_segments = 30;
  rod.length = 4.0;
  rod.radius = 0.05;
  rod.young_modulus = young_modulus;
  return rod;
}

// A converged XPBD reference: the direct projection solver, up to 20 outer iterations until the
// residual C + alpha_tilde lambda is below 1e-12.
SimulatorOptions ConvergedXpbd(double h) {
  SimulatorOptions options;
  options.time_step_in_seconds = h;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.outer.max_num_outer_iterations = 20;
  options.solver.outer.violation_tolerance = 1e-12;
  options.solver.inner.relative_tolerance = 1e-12;
  return options;
}

// A converged Ceres solve: tight tolerances and enough iterations.
RodCeresStepperOptions ConvergedCeres(double h, RodCeresStart start) {
  RodCeresStepperOptions options;
  options.time_step_in_seconds = h;
  options.start = start;
  options.solver.max_num_iterations = 200;
  options.solver.function_tolerance = 1e-15;
  options.solver.gradient_tolerance = 1e-15;
  options.solver.parameter_tolerance = 1e-15;
  return options;
}

double MaxPositionDifference(const RodState& a, const RodState& b) {
  double difference = 0;
  for (size_t s = 0; s < a.positions.size(); ++s) {
    difference = std::max(difference, (a.positions[s] - b.positions[s]).norm());
  }
  return difference;
}

double MaxDisplacement(const RodState& a, const RodState& b) { return MaxPositionDifference(a, b); }

// Runs both steppers from the rest pose and returns the largest position difference over the
// steps relative to the largest displacement from rest.
double RelativeDifferenceToXpbd(const RodDescription& rod, double h, int num_steps) {
  const RodModel model = BuildModel(rod, Gravity());
  std::string error;
  auto xpbd = RodSimulator::Create(model, ConvergedXpbd(h), &error);
  EXPECT_NE(xpbd, nullptr) << error;
  auto ceres_stepper =
      RodCeresStepper::Create(model, ConvergedCeres(h, RodCeresStart::kInertialPrediction), &error);
  EXPECT_NE(ceres_stepper, nullptr) << error;
  const RodState rest = MakeInitialState(model);
  RodState xpbd_state = rest, ceres_state = rest;
  double max_difference = 0, max_displacement = 0;
  for (int step = 0; step < num_steps; ++step) {
    xpbd->Step(&xpbd_state);
    const RodCeresStepSummary summary = ceres_stepper->StepCeres(&ceres_state);
    EXPECT_TRUE(summary.solve.IsConverged()) << summary.solve.BriefReport();
    EXPECT_TRUE(summary.finite);
    max_difference = std::max(max_difference, MaxPositionDifference(xpbd_state, ceres_state));
    max_displacement = std::max(max_displacement, MaxDisplacement(xpbd_state, rest));
  }
  std::printf("max |x_ceres - x_xpbd| = %.3e m, max displacement %.3e m, relative %.3e\n",
              max_difference, max_displacement, max_difference / max_displacement);
  return max_difference / max_displacement;
}

// Both steps solve M (p - p*) = J^T lambda, C(p) + alpha_tilde lambda = 0 only up to terms of
// second order in the step's rotations: XPBD's converged point accumulates dp = M^-1 J_j^T dlambda_j
// with the Jacobians J_j of each outer iteration (not J at the solution) and uses the world inertia
// of the iterate, the variational step that of q*. In the linear regime these terms are tiny:
// measured 1.6e-8 m over a tip motion of 7.9e-3 m (relative 2.1e-6) in 40 steps; 1e-4 leaves a
// margin of about 50.
constexpr double kLinearRegimeTolerance = 1e-4;
// The soft rod falls and swings by 2 m in 30 steps of 0.02 s, with rotations of about 0.1 rad per
// step: measured 6.1e-3 m (relative 3.0e-3), accumulated over the steps; 1e-2 leaves a margin of 3.
constexpr double kSoftRodTolerance = 1e-2;

TEST(RodCeresStepTest, AgreesWithAConvergedXpbdStepOnTheCantilever) {
  EXPECT_LT(RelativeDifferenceToXpbd(Cantilever(), 0.005, 40), kLinearRegimeTolerance);
}

TEST(RodCeresStepTest, AgreesWithAConvergedXpbdStepOnTheSoftRod) {
  EXPECT_LT(RelativeDifferenceToXpbd(SoftRod(), 0.02, 30), kSoftRodTolerance);
}

TEST(RodCeresStepTest, FreeSegmentFollowsTheInertialPredictionExactly) {
  // No joints: the minimiser is p* itself, so the step is the symplectic Euler recurrence.
  RodDescription rod;
  rod.num_segments = 1;
  rod.fixed = FixedEnds::kNone;
  rod.velocity = Vector3(1.0, 2.0, -0.5);
  const RodModel model = BuildModel(rod, Gravity());
  std::string error;
  auto stepper = RodCeresStepper::Create(model, RodCeresStepperOptions{}, &error);
  ASSERT_NE(stepper, nullptr) << error;
  RodState state = MakeInitialState(model);
  Vector3 x = state.positions[0], v = state.velocities[0];
  const double h = 0.02;
  for (int step = 0; step < 50; ++step) {
    const RodCeresStepSummary summary = stepper->StepCeres(&state);
    ASSERT_TRUE(summary.solve.IsConverged()) << summary.solve.BriefReport();
    v += h * Vector3(0, -kGravity, 0);
    x += h * v;
  }
  // Only rounding separates the two over 50 steps (positions ~10 m, velocities ~10 m/s).
  constexpr double kRecurrenceTolerance = 1e-9;
  EXPECT_LT((state.positions[0] - x).norm(), kRecurrenceTolerance);
  EXPECT_LT((state.velocities[0] - v).norm(), kRecurrenceTolerance);
}

TEST(RodCeresStepTest, WarmStartsAgainstTheInertialPrediction) {
  const RodModel model = BuildModel(SoftRod(), Gravity());
  const std::vector<RodCeresStart> starts = {
      RodCeresStart::kInertialPrediction, RodCeresStart::kPreviousSolution,
      RodCeresStart::kExtrapolation, RodCeresStart::kPreviousCorrection};
  std::vector<int> totals;
  for (RodCeresStart start : starts) {
    RodCeresStepperOptions options;
    options.start = start;
    std::string error;
    auto stepper = RodCeresStepper::Create(model, options, &error);
    ASSERT_NE(stepper, nullptr) << error;
    RodState state = MakeInitialState(model);
    int total = 0;
    double seconds = 0;
    for (int step = 0; step < 20; ++step) {
      const RodCeresStepSummary summary = stepper->StepCeres(&state);
      EXPECT_TRUE(summary.solve.IsConverged()) << summary.solve.BriefReport();
      total += summary.solve.num_iterations;
      seconds += summary.seconds.solve;
    }
    std::printf("%-20s %4d iterations %.3e s\n", RodCeresStartToString(start), total, seconds);
    totals.push_back(total);
  }
  // Measured over 20 steps: p* 474, previous 386, extrapolation 409, previous correction 314.
  // The previous solution misses the step's inertial motion, so its gain is small (about 19%);
  // p* + the last correction is the better start (about 34%). The bounds keep half the margin.
  EXPECT_LT(totals[1], totals[0]);
  EXPECT_LT(totals[2], totals[0]);
  EXPECT_LT(totals[3], 0.85 * totals[0]);
  EXPECT_LT(totals[3], totals[1]);
}

TEST(RodCeresStepTest, PredictedCorrectionHookMovesTheStart) {
  // The same step solved twice: from p*, then from p* + that solve's
  // correction handed in through the hook (as a network would); the second start is far closer
  // (not exact: ApplyRotation is first order in the rotation vector).
  const RodModel model = BuildModel(SoftRod(), Gravity());
  RodCeresStepperOptions options;
  options.start = RodCeresStart::kPredictedCorrection;
  std::string error;
  auto stepper = RodCeresStepper::Create(model, options, &error);
  ASSERT_NE(stepper, nullptr) << error;
  RodState before = MakeInitialState(model);
  for (int step = 0; step < 3; ++step) stepper->StepCeres(&before);
  RodState first = before;
  const RodCeresStepSummary cold = stepper->StepCeres(&first);  // no prediction given: p*
  ASSERT_TRUE(cold.solve.IsConverged()) << cold.solve.BriefReport();
  const double h = options.time_step_in_seconds;
  std::vector<Vector6> correction(model.num_segments(), Vector6::Zero());
  for (int s = 0; s < model.num_segments(); ++s) {
    if (model.segments()[s].fixed) continue;
    // p* as the Predict stage forms it (symplectic Euler, gyroscopic term, no torques).
    const Segment& segment = model.segments()[s];
    const Vector3 x_star =
        before.positions[s] + h * (before.velocities[s] + h * Vector3(0, -kGravity, 0));
    const Matrix3 rotation = before.orientations[s].toRotationMatrix();
    const Vector3 body_w = rotation.transpose() * before.angular_velocities[s];
    const Vector3 w = before.angular_velocities[s] +
                      h * (rotation * segment.inverse_inertia.cwiseProduct(
                                          -body_w.cross(segment.inertia.cwiseProduct(body_w))));
    Quaternion q_star = before.orientations[s];
    ApplyRotation(h * w, &q_star);
    Quaternion d = first.orientations[s] * q_star.conjugate();
    if (d.w() < 0) d.coeffs() *= -1.0;
    correction[s].head<3>() = first.positions[s] - x_star;
    correction[s].tail<3>() = 2.0 * d.vec();
  }
  stepper->set_predicted_correction(correction);
  RodState second = before;
  const RodCeresStepSummary warm = stepper->StepCeres(&second);
  ASSERT_TRUE(warm.solve.IsConverged()) << warm.solve.BriefReport();
  EXPECT_LT(warm.solve.initial_cost, 0.1 * cold.solve.initial_cost)
      << warm.solve.BriefReport() << " vs " << cold.solve.BriefReport();
  // The solutions agree to the solver's tolerance (function tolerance 1e-10 on a cost ~1e-4).
  EXPECT_LT(MaxPositionDifference(first, second), 1e-4);
  EXPECT_EQ(warm.solve.guess_status, warmstart::GuessStatus::kAccepted);
  EXPECT_EQ(cold.solve.guess_status, warmstart::GuessStatus::kNotUsed);
}

TEST(RodCeresStepTest, CorrectionPredictorSeesTheInertialPredictionEveryStep) {
  const RodModel model = BuildModel(SoftRod(), Gravity());
  RodCeresStepperOptions options;
  options.start = RodCeresStart::kPredictedCorrection;
  std::string error;
  auto stepper = RodCeresStepper::Create(model, options, &error);
  auto reference = RodCeresStepper::Create(model, options, &error);
  ASSERT_NE(stepper, nullptr) << error;
  const double h = options.time_step_in_seconds;
  int calls = 0;
  const RodState initial = MakeInitialState(model);
  const int last = model.num_segments() - 1;
  stepper->set_correction_predictor(
      [&](const RodModel&, const RodState& predicted, std::vector<Vector6>* correction) {
        if (calls == 0) {
          // From rest, p* of a free segment is x - h^2 g exactly (symplectic Euler).
          EXPECT_NEAR(predicted.positions[last].y(),
                      initial.positions[last].y() - h * h * kGravity, 1e-12);
        }
        const int call = calls++;
        if (call == 0) return false;  // refused
        if (call == 1) {
          correction->assign(3, Vector6::Zero());  // wrong size
        } else if (call == 2) {
          correction->assign(model.num_segments(), Vector6::Zero());
          (*correction)[last](1) = std::nan("");  // not finite
        } else {
          correction->assign(model.num_segments(), Vector6::Zero());  // valid: p* + 0
        }
        return true;
      });
  ASSERT_NE(reference, nullptr) << error;
  RodState state = initial, expected = initial;
  for (int step = 0; step < 4; ++step) {
    const RodCeresStepSummary summary = stepper->StepCeres(&state);
    reference->Step(&expected);
    EXPECT_TRUE(summary.finite);
    // Only the valid prediction is used; the others start from p* as if there were none.
    EXPECT_EQ(summary.solve.guess_status, step == 3 ? warmstart::GuessStatus::kAccepted
                                                    : warmstart::GuessStatus::kNotUsed)
        << step;
    // Refused, wrong-sized and non-finite predictions change nothing, bit for bit.
    if (step == 2) {
      EXPECT_EQ(MaxPositionDifference(state, expected), 0.0);
    }
  }
  EXPECT_EQ(calls, 4);
  // p* + 0 is p* up to the renormalisation of the quaternions a zero rotation goes through.
  EXPECT_LT(MaxPositionDifference(state, expected), 1e-12);
}

TEST(RodCeresStepTest, SceneNamesOfTheCeresOptionsAreTheSolverFamilysNames) {
  // The scene reader (no Ceres headers) and warmstart_ceres must agree on every name.
  for (const std::string& name : RodCeresTrustRegionNames()) {
    warmstart::TrustRegionStrategy strategy;
    ASSERT_TRUE(warmstart::ParseTrustRegionStrategy(name, &strategy)) << name;
    EXPECT_EQ(name, warmstart::TrustRegionStrategyToString(strategy));
  }
  for (const std::string& name : RodCeresLinearSolverNames()) {
    warmstart::NonlinearLinearSolver solver;
    ASSERT_TRUE(warmstart::ParseNonlinearLinearSolver(name, &solver)) << name;
    EXPECT_EQ(name, warmstart::NonlinearLinearSolverToString(solver));
  }
  // And every value of the family has its name in the scene's lists.
  auto listed = [](const std::vector<std::string>& names, const char* name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  for (warmstart::TrustRegionStrategy strategy :
       {warmstart::TrustRegionStrategy::kLevenbergMarquardt, warmstart::TrustRegionStrategy::kDogleg}) {
    EXPECT_TRUE(listed(RodCeresTrustRegionNames(), warmstart::TrustRegionStrategyToString(strategy)));
  }
  for (warmstart::NonlinearLinearSolver solver :
       {warmstart::NonlinearLinearSolver::kDenseQr, warmstart::NonlinearLinearSolver::kDenseNormalCholesky,
        warmstart::NonlinearLinearSolver::kSparseNormalCholesky,
        warmstart::NonlinearLinearSolver::kIterativeSchur, warmstart::NonlinearLinearSolver::kCgnr}) {
    EXPECT_TRUE(listed(RodCeresLinearSolverNames(), warmstart::NonlinearLinearSolverToString(solver)));
  }
}

TEST(RodCeresStepTest, NanInTheStateIsAFailureNotAConvergence) {
  const RodModel model = BuildModel(SoftRod(), Gravity());
  std::string error;
  auto stepper = RodCeresStepper::Create(model, RodCeresStepperOptions{}, &error);
  ASSERT_NE(stepper, nullptr) << error;
  RodState state = MakeInitialState(model);
  state.velocities[5].x() = std::numeric_limits<double>::quiet_NaN();
  const Vector3 position = state.positions[5];
  const RodCeresStepSummary summary = stepper->StepCeres(&state);
  EXPECT_EQ(state.positions[5], position);  // the state is left as it was
  EXPECT_EQ(state.time, 0.0);
  EXPECT_FALSE(summary.solve.IsConverged()) << summary.solve.BriefReport();
  EXPECT_FALSE(summary.solve.IsSolutionUsable());
  EXPECT_FALSE(summary.finite);
  EXPECT_FALSE(summary.solve.message.empty());
  std::printf("%s\n", summary.solve.BriefReport().c_str());
}

TEST(RodCeresStepTest, BadOptionsAreRejectedWithTheirNames) {
  const RodModel model = BuildModel(SoftRod(), Gravity());
  RodCeresStepperOptions options;
  options.time_step_in_seconds = 0;
  std::string error;
  EXPECT_EQ(RodCeresStepper::Create(model, options, &error), nullptr);
  EXPECT_NE(error.find("time_step"), std::string::npos) << error;
  options = RodCeresStepperOptions{};
  options.solver.max_num_iterations = 0;
  EXPECT_EQ(RodCeresStepper::Create(model, options, &error), nullptr);
  EXPECT_NE(error.find("max_num_iterations"), std::string::npos) << error;
  RodCeresStart start;
  EXPECT_FALSE(ParseRodCeresStart("nope", &start));
  EXPECT_TRUE(ParseRodCeresStart("previous_correction", &start));
  EXPECT_EQ(start, RodCeresStart::kPreviousCorrection);
}

}  // namespace
}  // namespace rod
