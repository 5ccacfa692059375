// Tests of the rod's learned warm start: the simulator drives it with the rod context, a random
// network never makes a step fail, later outer iterations get the zero guess, and model files that
// do not fit the rod encoding are rejected with the field named.
#include "rod/rod_learned_warm_start.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "gnn/model_file.h"

namespace rod {
namespace {

std::shared_ptr<const gnn::GraphNetwork> RandomRodNetwork(uint64_t seed) {
  return std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize,
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      seed));
}

TEST(RodLearnedWarmStartTest, RandomNetworkNeverMakesAStepFail) {
  RodModel model;
  std::string error;
  RodDescription rod;
  rod.num_segments = 20;
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  ASSERT_TRUE(RodModel::Build({rod}, effects, &model, &error)) << error;
  SimulatorOptions options;
  options.solver.relative_tolerance = 1e-8;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  RodLearnedWarmStart warm_start(RandomRodNetwork(5), /*learned_outer_iterations=*/1);
  simulator->set_warm_start(&warm_start);
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 30;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    ASSERT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_failed_solves, 0);
    EXPECT_EQ(summary.num_unconverged_solves, 0);
  }
  EXPECT_EQ(warm_start.statistics().num_inferences, kSteps);
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 0);
  EXPECT_EQ(warm_start.num_zero_guesses(), kSteps * (options.solver.max_num_outer_iterations - 1));
  EXPECT_GT(warm_start.statistics().inference_seconds, 0.0);
  EXPECT_EQ(simulator->WarmStartName(), "learned(rod)");
}

TEST(RodLearnedWarmStartTest, WithoutARodContextTheGuessIsZeroAndCounted) {
  RodLearnedWarmStart warm_start(RandomRodNetwork(6));
  warmstart::SparseMatrix identity(12, 12);
  identity.setIdentity();
  warmstart::SparseMatrixOperator op(identity);
  warmstart::Vector guess;
  warm_start.PredictGuess(op, warmstart::Vector::Ones(12), &guess);
  EXPECT_TRUE(guess.isZero(0.0));
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 1);
  EXPECT_NE(warm_start.statistics().last_error.find("no rod context"), std::string::npos);
}

TEST(RodLearnedWarmStartTest, ModelForAnotherEncodingIsRejectedWithTheField) {
  const std::string path = ::testing::TempDir() + "/not_a_rod_model.json";
  gnn::SaveModel(gnn::GraphNetwork::CreateRandom(gnn::GraphNetworkConfig::Paper(12, 1, 6, 0), 1),
                 path);
  std::string error;
  EXPECT_EQ(bridge::LoadNetworkFor(path, kRodEncodingShape, &error), nullptr);
  EXPECT_NE(error.find("node_input_size is 12, the encoding needs 14"), std::string::npos)
      << error;
  std::remove(path.c_str());
}

}  // namespace
}  // namespace rod
