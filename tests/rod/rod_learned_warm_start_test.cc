// Tests of the rod's learned warm start: the simulator drives it with the rod context, a random
// network never makes a step fail, later outer iterations get the zero guess, and model files that
// do not fit the rod encoding are rejected with the field named.
#include "rod/rod_learned_warm_start.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "gnn/model_file.h"
#include "warmstart/classical_warm_starts.h"

namespace rod {
namespace {

std::shared_ptr<const gnn::GraphNetwork> RandomRodNetwork(uint64_t seed) {
  return std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize,
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      seed));
}

// A straight rod of `num_segments` segments (E = 1e5 Pa), fixed at its first, under gravity.
RodModel RodUnderGravity(int num_segments) {
  RodDescription rod;
  rod.num_segments = num_segments;
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build({rod}, effects, &model, &error)) << error;
  return model;
}

// The step's warm start with the network in outer iteration 0 and `later` after it.
std::unique_ptr<warmstart::OuterIterationWarmStart> LearnedFirstIteration(
    std::shared_ptr<const gnn::GraphNetwork> network, const RodEncoding& encoding,
    warmstart::WarmStartType later, const warmstart::ClassicalWarmStartOptions* combine = nullptr,
    int num_outer_iterations = 4) {
  warmstart::ClassicalWarmStartOptions later_options;
  later_options.type = later;
  std::string error;
  auto warm_start = MakeLearnedWarmStart({std::move(network), encoding}, {}, later_options,
                                         num_outer_iterations, combine, &error);
  EXPECT_NE(warm_start, nullptr) << error;
  return warm_start;
}

const RodLearnedWarmStart& LearnedSlot(const warmstart::OuterIterationWarmStart& warm_start) {
  return dynamic_cast<const RodLearnedWarmStart&>(warm_start.slot(0));
}

TEST(RodLearnedWarmStartTest, RandomNetworkNeverMakesAStepFail) {
  const RodModel model = RodUnderGravity(20);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);  // the paper's K: a slot per outer iteration
  options.solver.inner.relative_tolerance = 1e-8;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  auto warm_start =
      LearnedFirstIteration(RandomRodNetwork(5), RodEncoding::Paper(), warmstart::WarmStartType::kZero);
  simulator->set_warm_start(warm_start.get());
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 30;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    ASSERT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_failed_solves, 0);
    EXPECT_EQ(summary.num_unconverged_solves, 0);
  }
  const RodLearnedWarmStart& learned = LearnedSlot(*warm_start);
  EXPECT_EQ(learned.statistics().num_inferences, kSteps);  // outer iteration 0 only
  EXPECT_EQ(learned.statistics().num_encoding_failures, 0);
  EXPECT_EQ(warm_start->slot(1).num_predictions(), kSteps);
  EXPECT_EQ(warm_start->slot(3).num_predictions(), kSteps);
  EXPECT_GT(learned.statistics().inference_seconds, 0.0);
  EXPECT_EQ(simulator->WarmStartName(), "learned(rod), later zero");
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
  std::string error;
  ASSERT_TRUE(gnn::SaveModel(
      gnn::GraphNetwork::CreateRandom(gnn::GraphNetworkConfig::Paper(12, 1, 6, 0), 1), path, &error))
      << error;
  EXPECT_EQ(bridge::LoadNetworkFor(path, kRodEncodingShape, &error), nullptr);
  EXPECT_NE(error.find("node_input_size is 12, the encoding needs 14"), std::string::npos)
      << error;
  std::remove(path.c_str());
}

TEST(RodEncodingTest, ReadsItsJsonAndNamesBadKeysAndValues) {
  for (const RodEncoding& encoding : {RodEncoding::Paper(), RodEncoding::Correction(),
                                      RodEncoding::RhsScaled(), RodEncoding::ProjectionCorrection()}) {
    RodEncoding parsed;
    std::string error;
    ASSERT_TRUE(RodEncoding::FromJson(encoding.ToJson(), &parsed, &error)) << error;
    EXPECT_EQ(parsed, encoding);
  }
  RodEncoding untouched = RodEncoding::Correction();
  std::string error;
  EXPECT_FALSE(RodEncoding::FromJson({{"target", "guess"}}, &untouched, &error));
  EXPECT_NE(error.find("rod_encoding.target: 'guess' is not one of"), std::string::npos) << error;
  EXPECT_FALSE(RodEncoding::FromJson({{"frame", "world"}}, &untouched, &error));
  EXPECT_NE(error.find("unknown key 'frame'"), std::string::npos) << error;
  EXPECT_FALSE(RodEncoding::FromJson({{"positions", 3}}, &untouched, &error));
  EXPECT_NE(error.find("rod_encoding.positions: expected a string"), std::string::npos) << error;
  EXPECT_EQ(untouched, RodEncoding::Correction());
  ASSERT_TRUE(RodEncoding::FromJson(nlohmann::json(), &untouched, &error));
  EXPECT_EQ(untouched, RodEncoding::Paper());  // files without the key are the paper's
}

TEST(RodEncodingTest, RodRelativePositionsAreInvariantToTranslatingTheScene) {
  RodDescription rod;
  rod.num_segments = 8;
  RodDescription moved = rod;
  moved.origin = Vector3(3.0, -2.0, 7.5);
  SceneEffects effects;
  RodModel model, moved_model;
  std::string error;
  ASSERT_TRUE(RodModel::Build({rod}, effects, &model, &error)) << error;
  ASSERT_TRUE(RodModel::Build({moved}, effects, &moved_model, &error)) << error;
  const RodState state = MakeInitialState(model), moved_state = MakeInitialState(moved_model);
  const RodGraph relative = EncodeRodGraph(model, state, RodEncoding::Correction());
  const RodGraph moved_relative = EncodeRodGraph(moved_model, moved_state, RodEncoding::Correction());
  EXPECT_LE((relative.node_inputs - moved_relative.node_inputs).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(relative.edge_inputs.cols(), 11);
  const RodGraph world = EncodeRodGraph(model, state);
  const RodGraph moved_world = EncodeRodGraph(moved_model, moved_state);
  EXPECT_NEAR((moved_world.node_inputs - world.node_inputs)(0, 2), 7.5, 1e-12);
  EXPECT_EQ(world.edge_inputs.cols(), 5);
  // The rhs-scaled target: b / max|b| in the last six edge inputs and beta as output_scale.
  const Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(6 * model.num_joints(), -4.0, 2.0);
  const RodGraph scaled = EncodeRodGraph(model, state, RodEncoding::RhsScaled(), nullptr, &rhs);
  EXPECT_DOUBLE_EQ(scaled.output_scale, 4.0);
  EXPECT_DOUBLE_EQ(scaled.edge_inputs(0, 5), -1.0);
}

TEST(RodLearnedWarmStartTest, ModelWhoseEncodingDoesNotFitItsNetworkIsRejected) {
  const std::string path = ::testing::TempDir() + "/wrong_encoding.json";
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize,
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      2);
  (*network.mutable_metadata())["rod_encoding"] = RodEncoding::Correction().ToJson();
  std::string error;
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  EXPECT_EQ(LoadRodNetwork(path, &error).network, nullptr);
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("correction_to_previous"), std::string::npos) << error;
  (*network.mutable_metadata())["rod_encoding"] = {{"target", "psychic"}};
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  EXPECT_EQ(LoadRodNetwork(path, &error).network, nullptr);
  EXPECT_NE(error.find("metadata.rod_encoding.target"), std::string::npos) << error;
  (*network.mutable_metadata()).erase("rod_encoding");
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  const RodNetwork loaded = LoadRodNetwork(path, &error);
  ASSERT_NE(loaded.network, nullptr) << error;
  EXPECT_EQ(loaded.encoding, RodEncoding::Paper());
  std::remove(path.c_str());
}

TEST(RodLearnedWarmStartTest, CorrectionEncodingAddsThePreviousSolutionAndCombinesWithProjection) {
  const RodModel model = RodUnderGravity(12);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);  // the paper's K: a slot per outer iteration
  options.solver.inner.relative_tolerance = 1e-10;
  auto network = std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, 11, RodGraph::kNodeOutputSize,
                                     RodGraph::kEdgeOutputSize),
      7));
  warmstart::ClassicalWarmStartOptions projection;
  projection.type = warmstart::WarmStartType::kProjection;
  auto plain = LearnedFirstIteration(network, RodEncoding::Correction(),
                                     warmstart::WarmStartType::kZero);
  auto combined = LearnedFirstIteration(network, RodEncoding::Correction(),
                                        warmstart::WarmStartType::kZero, &projection);
  EXPECT_EQ(combined->slot(0).Name(), "galerkin(learned(rod)+projection(4))");
  for (warmstart::OuterIterationWarmStart* warm_start : {plain.get(), combined.get()}) {
    auto simulator = RodSimulator::Create(model, options, &error);
    ASSERT_NE(simulator, nullptr) << error;
    simulator->set_warm_start(warm_start);
    RodState state = MakeInitialState(model);
    for (int step = 0; step < 5; ++step) {
      const StepSummary summary = simulator->Step(&state);
      ASSERT_TRUE(summary.finite);
      EXPECT_EQ(summary.num_unconverged_solves, 0);
    }
    EXPECT_EQ(LearnedSlot(*warm_start).statistics().num_inferences, 5);
    EXPECT_EQ(LearnedSlot(*warm_start).statistics().num_encoding_failures, 0);
  }
}

// A network whose correction is exactly zero must reproduce its base guess step for step: the
// encoding forms the base (previous solution, or projection(4)) from the same first-iteration
// solutions as the simulator's own slot-0 warm start, and the later slots get the same classical
// guess. A base dropped, added twice, taken from the wrong slot or mis-ordered changes the
// iteration counts.
void ExpectZeroCorrectionReproduces(const RodEncoding& encoding, warmstart::WarmStartType base) {
  const RodModel model = RodUnderGravity(15);
  std::string error;
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, encoding.edge_input_size(),
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      9);
  gnn::GraphNetworkParameters<float> parameters = network.parameters();
  parameters.edge_decoder.weights.back().setZero();
  parameters.edge_decoder.biases.back().setZero();
  ASSERT_TRUE(network.SetParameters(parameters, &error)) << error;
  auto learned = LearnedFirstIteration(
      std::make_shared<const gnn::GraphNetwork>(std::move(network)), encoding, base);
  warmstart::ClassicalWarmStartOptions classical_options;
  classical_options.type = base;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);  // the paper's K: a slot per outer iteration
  options.warm_start = classical_options;
  auto classical = RodSimulator::Create(model, options, &error);
  auto with_network = RodSimulator::Create(model, options, &error);
  ASSERT_NE(classical, nullptr) << error;
  ASSERT_NE(with_network, nullptr) << error;
  with_network->set_warm_start(learned.get());
  RodState a = MakeInitialState(model), b = MakeInitialState(model);
  int classical_iterations = 0, learned_iterations = 0;
  for (int step = 0; step < 20; ++step) {
    const StepSummary expected = classical->Step(&a);
    const StepSummary actual = with_network->Step(&b);
    EXPECT_EQ(actual.inner_iterations_per_outer, expected.inner_iterations_per_outer) << step;
    classical_iterations += expected.num_inner_iterations;
    learned_iterations += actual.num_inner_iterations;
  }
  EXPECT_EQ(learned_iterations, classical_iterations);
  EXPECT_EQ(LearnedSlot(*learned).statistics().num_inferences, 20);
  EXPECT_EQ(learned->Name(), "learned(rod), later " + learned->slot(1).Name());
  // The zero guess would need more: the base was really used.
  SimulatorOptions zero_options;
  zero_options.solver.outer = FixedOuterIterations(4);
  auto zero = RodSimulator::Create(model, zero_options, &error);
  RodState c = MakeInitialState(model);
  int zero_iterations = 0;
  for (int step = 0; step < 20; ++step) zero_iterations += zero->Step(&c).num_inner_iterations;
  EXPECT_NE(learned_iterations, zero_iterations);
}

TEST(RodLearnedWarmStartTest, ZeroCorrectionToProjectionReproducesTheProjectionGuess) {
  ExpectZeroCorrectionReproduces(RodEncoding::ProjectionCorrection(),
                                 warmstart::WarmStartType::kProjection);
}

TEST(RodLearnedWarmStartTest, ZeroCorrectionToPreviousReproducesThePreviousGuess) {
  ExpectZeroCorrectionReproduces(RodEncoding::Correction(), warmstart::WarmStartType::kPrevious);
}

}  // namespace
}  // namespace rod
