// Tests of input standardisation (with log10) and output max-abs norms.
#include "gnn/normalizer.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gnn {
namespace {

// Statistics are accumulated in double from float inputs.
constexpr double kStatisticsTolerance = 1e-6;

TEST(NormalizerTest, FitComputesMeanStdAndLogScaledStatistics) {
  Graph graph;
  graph.node_features.resize(2, 4);
  graph.node_features << 1, 2, 3, 4,  //
      10, 100, 1000, 10000;
  graph.edge_features.resize(1, 0);
  GraphValues targets;
  targets.node.resize(1, 4);
  targets.node << 0.5, -3, 2, 0;
  targets.edge.resize(2, 0);
  Normalizer normalizer = Normalizer::Identity(2, 1, 1, 2);
  normalizer.node_inputs[1].log10 = true;
  normalizer.Fit({&graph}, {&targets});
  EXPECT_NEAR(normalizer.node_inputs[0].mean, 2.5, kStatisticsTolerance);
  EXPECT_NEAR(normalizer.node_inputs[0].std, std::sqrt(1.25), kStatisticsTolerance);
  EXPECT_TRUE(normalizer.node_inputs[1].log10);
  EXPECT_NEAR(normalizer.node_inputs[1].mean, 2.5, kStatisticsTolerance);
  EXPECT_NEAR(normalizer.node_inputs[1].std, std::sqrt(1.25), kStatisticsTolerance);
  EXPECT_DOUBLE_EQ(normalizer.node_output_norms(0), 3.0);
  // No edges at all: the edge input keeps std 1 and unseen outputs get norm 1.
  EXPECT_DOUBLE_EQ(normalizer.edge_inputs[0].std, 1.0);
  EXPECT_DOUBLE_EQ(normalizer.edge_output_norms(0), 1.0);
  EXPECT_TRUE(normalizer.IsValid(2, 1, 1, 2, nullptr));
}

TEST(NormalizerTest, ConstantFeatureGetsUnitStd) {
  Graph graph;
  graph.node_features = Eigen::MatrixXf::Constant(1, 5, 7.0f);
  graph.edge_features = Eigen::MatrixXf::Constant(1, 4, 2.0f);
  GraphValues targets{Eigen::MatrixXd::Zero(1, 5), Eigen::MatrixXd::Zero(0, 4)};
  Normalizer normalizer = Normalizer::Identity(1, 1, 1, 0);
  normalizer.Fit({&graph}, {&targets});
  EXPECT_DOUBLE_EQ(normalizer.node_inputs[0].mean, 7.0);
  EXPECT_DOUBLE_EQ(normalizer.node_inputs[0].std, 1.0);
  EXPECT_DOUBLE_EQ(normalizer.node_output_norms(0), 1.0);
}

TEST(NormalizerTest, StandardiseInputsAppliesLog10ThenStandardises) {
  std::vector<FeatureTransform> transforms = {{false, 1.0, 2.0}, {true, 3.0, 0.5}};
  Eigen::MatrixXf raw(2, 2);
  raw << 5, -1,  //
      1e3, 1e4;
  Eigen::MatrixXd standardised(2, 2);
  Normalizer::StandardiseInputs<double>(transforms, raw, standardised);
  EXPECT_NEAR(standardised(0, 0), 2.0, kStatisticsTolerance);
  EXPECT_NEAR(standardised(0, 1), -1.0, kStatisticsTolerance);
  EXPECT_NEAR(standardised(1, 0), 0.0, kStatisticsTolerance);
  EXPECT_NEAR(standardised(1, 1), 2.0, kStatisticsTolerance);
}

TEST(NormalizerTest, IsValidNamesTheBadEntry) {
  Normalizer normalizer = Normalizer::Identity(2, 1, 1, 1);
  normalizer.edge_output_norms(0) = 0.0;
  std::string error;
  EXPECT_FALSE(normalizer.IsValid(2, 1, 1, 1, &error));
  EXPECT_NE(error.find("edge_output_norms[0]"), std::string::npos) << error;
  EXPECT_FALSE(normalizer.IsValid(3, 1, 1, 1, &error));
  EXPECT_NE(error.find("expected 3 entries, found 2"), std::string::npos) << error;
}

}  // namespace
}  // namespace gnn
