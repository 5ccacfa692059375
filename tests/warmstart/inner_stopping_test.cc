// The inner stopping policies alone: the criteria each hands out over a sequence of outer
// iterations, against their definitions in inner_stopping.h.
#include "warmstart/inner_stopping.h"

#include <gtest/gtest.h>

#include <cmath>

namespace warmstart {
namespace {

TEST(InnerStoppingTest, PerSystemAsksEverySolveForItsOwnRelativeAccuracy) {
  PerSystemStopping policy(1e-6, 500);
  policy.Begin();
  for (int j = 0; j < 4; ++j) {
    const StoppingCriteria criteria = policy.Next(j, std::pow(10.0, -j));
    EXPECT_EQ(criteria.relative_tolerance, 1e-6);
    EXPECT_EQ(criteria.absolute_tolerance, 0.0);
    EXPECT_EQ(criteria.max_num_iterations, 500);
  }
}

TEST(InnerStoppingTest, PerStepKeepsTheFirstSolvesAbsoluteTargetForTheLaterOnes) {
  PerStepStopping policy(1e-6, 100);
  policy.Begin();
  StoppingCriteria first = policy.Next(0, 2.0);
  EXPECT_EQ(first.relative_tolerance, 1e-6);
  EXPECT_EQ(first.absolute_tolerance, 0.0);
  for (int j = 1; j < 4; ++j) {
    const StoppingCriteria later = policy.Next(j, 1e-3 * j);
    EXPECT_EQ(later.relative_tolerance, 0.0);
    EXPECT_DOUBLE_EQ(later.absolute_tolerance, 2e-6);  // rtol ||b_0||
    EXPECT_DOUBLE_EQ(later.Threshold(1e-3 * j), 2e-6);
  }
  // A new step starts from its own first right-hand side.
  policy.Begin();
  first = policy.Next(0, 5.0);
  EXPECT_DOUBLE_EQ(policy.Next(1, 1.0).absolute_tolerance, 5e-6);  // 1e-6 * 5.0, rounded
}

TEST(InnerStoppingTest, EisenstatWalkerFollowsChoiceTwoWithItsSafeguardAndFloor) {
  constexpr double kGamma = 0.9, kMaxForcing = 0.1, kRtol = 1e-6;
  EisenstatWalkerStopping policy(kRtol, 100, kGamma, kMaxForcing);
  policy.Begin();
  // eta_0 = eta_max; the absolute floor is rtol ||b_0||.
  StoppingCriteria criteria = policy.Next(0, 1.0);
  EXPECT_EQ(criteria.relative_tolerance, kMaxForcing);
  EXPECT_EQ(criteria.absolute_tolerance, kRtol * 1.0);
  // ||b_1|| / ||b_0|| = 0.1: gamma ratio^2 = 9e-3; the safeguard gamma eta_0^2 = 9e-3 <= 0.1 is
  // not applied.
  criteria = policy.Next(1, 0.1);
  EXPECT_DOUBLE_EQ(criteria.relative_tolerance, kGamma * 0.01);
  EXPECT_EQ(criteria.absolute_tolerance, kRtol * 1.0);
  // A residual that grows: gamma ratio^2 would exceed eta_max, so eta is capped.
  criteria = policy.Next(2, 1.0);
  EXPECT_EQ(criteria.relative_tolerance, kMaxForcing);
  // Quadratic convergence drives eta below rtol: the relative target never drops below rtol.
  criteria = policy.Next(3, 1e-9);
  EXPECT_EQ(criteria.relative_tolerance, kRtol);
}

TEST(InnerStoppingTest, EisenstatWalkerSafeguardKeepsEtaFromDroppingTooFast) {
  EisenstatWalkerStopping policy(1e-12, 100, 1.0, 0.9);
  policy.Begin();
  policy.Next(0, 1.0);  // eta_0 = 0.9
  // gamma ratio^2 = 1e-4, but the safeguard gamma eta_0^2 = 0.81 > 0.1 keeps eta at 0.81.
  EXPECT_DOUBLE_EQ(policy.Next(1, 1e-2).relative_tolerance, 0.81);
}

TEST(InnerStoppingTest, OptionsAreCheckedByTheirSchemaWithSceneKeys) {
  InnerStoppingOptions options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.relative_tolerance = 1.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_EQ(error, "relative_tolerance: value 1 is out of range ([0, 1))");
  options = {};
  options.eisenstat_walker_gamma = 2.0;  // not used by per_step: not checked
  EXPECT_TRUE(options.IsValid(&error)) << error;
  options.policy = StoppingPolicy::kEisenstatWalker;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("eisenstat_walker_gamma"), std::string::npos) << error;
  EXPECT_EQ(CreateInnerStopping(options, &error), nullptr);
  options.eisenstat_walker_gamma = 0.5;
  auto policy = CreateInnerStopping(options, &error);
  ASSERT_NE(policy, nullptr) << error;
  EXPECT_EQ(policy->Name(), "eisenstat_walker");
}

}  // namespace
}  // namespace warmstart
