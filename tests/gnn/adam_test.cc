// Tests of the Adam optimiser on closed-form problems.
#include "gnn/adam.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gnn {
namespace {

// Adam's first step moves every coordinate by the learning rate times g / (|g| + eps).
constexpr double kFirstStepTolerance = 1e-9;
// 2000 steps at learning rate 0.05 bring a quadratic's minimiser to within a few step sizes.
constexpr double kMinimumTolerance = 1e-2;

TEST(AdamTest, FirstStepMovesEachCoordinateByTheLearningRate) {
  AdamOptions options;
  options.learning_rate = 0.01;
  Adam adam(options, 3);
  Eigen::VectorXd parameters = Eigen::Vector3d(1.0, 2.0, 3.0);
  adam.Step(Eigen::Vector3d(10.0, -0.001, 3.0), &parameters);
  EXPECT_NEAR(parameters(0), 0.99, kFirstStepTolerance);
  EXPECT_NEAR(parameters(1), 2.01, 1e-5);  // |g| = 1e-3 is not >> eps = 1e-8 relative 1e-5
  EXPECT_NEAR(parameters(2), 2.99, kFirstStepTolerance);
  EXPECT_EQ(adam.num_steps(), 1);
}

TEST(AdamTest, MinimisesAnIllScaledQuadratic) {
  AdamOptions options;
  options.learning_rate = 0.05;
  Adam adam(options, 2);
  Eigen::VectorXd x = Eigen::Vector2d(5.0, -3.0);
  const Eigen::Vector2d scales(100.0, 0.01);
  const Eigen::Vector2d minimum(1.0, 2.0);
  for (int step = 0; step < 2000; ++step) {
    const Eigen::VectorXd gradient = 2.0 * scales.cwiseProduct(x - minimum);
    adam.Step(gradient, &x);
  }
  EXPECT_NEAR(x(0), 1.0, kMinimumTolerance);
  EXPECT_NEAR(x(1), 2.0, kMinimumTolerance);
}

TEST(AdamTest, DecoupledWeightDecayShrinksParametersWithZeroGradient) {
  AdamOptions options;
  options.learning_rate = 0.1;
  options.weight_decay = 0.5;
  Adam adam(options, 1);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 2.0);
  adam.Step(Eigen::VectorXd::Zero(1), &x);
  EXPECT_NEAR(x(0), 2.0 * (1.0 - 0.1 * 0.5), kFirstStepTolerance);
}

TEST(AdamTest, InvalidOptionsAreReported) {
  AdamOptions options;
  options.beta2 = 1.0;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("beta2"), std::string::npos) << error;
}

}  // namespace
}  // namespace gnn
