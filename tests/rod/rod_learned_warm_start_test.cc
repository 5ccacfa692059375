// Tests of the rod's learned warm start: the simulator drives it with the rod context, a random
// network never makes a step fail, later outer iterations get the zero guess (or, served in every
// outer iteration, each slot its own base and a finite guess), and model files that do not fit
// the rod encoding are rejected with the field named. The residual input is checked
// against b - S x_base from the system's CSR entries, and the shipped model (no residual input)
// against the pipeline of the pieces it was made with. The learned whole-step start: a zero
// correction is the previous-multipliers start, a garbage one is undone by the merit check, and
// a model of the other role is refused.
#include "rod/rod_learned_warm_start.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include <Eigen/Cholesky>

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

TEST(RodEncodingTest, ResidualInputRoundTripsAndABadValueIsRefusedWithKeyAndValue) {
  const RodEncoding with_residual = RodEncoding::ProjectionCorrectionWithResidual();
  EXPECT_EQ(with_residual.edge_input_size(), 17);
  EXPECT_EQ(with_residual.residual_input_offset(), 11);
  RodEncoding parsed;
  std::string error;
  ASSERT_TRUE(RodEncoding::FromJson(with_residual.ToJson(), &parsed, &error)) << error;
  EXPECT_EQ(parsed, with_residual);
  EXPECT_EQ(with_residual.ToJson()["residual_input"], true);
  // Encodings without it are written as before (no key), and read back without it.
  EXPECT_FALSE(RodEncoding::ProjectionCorrection().ToJson().contains("residual_input"));
  ASSERT_TRUE(RodEncoding::FromJson(
      {{"positions", "rod_relative"}, {"target", "correction_to_projection"}}, &parsed, &error));
  EXPECT_EQ(parsed, RodEncoding::ProjectionCorrection());
  EXPECT_EQ(parsed.edge_input_size(), 11);
  ASSERT_TRUE(RodEncoding::FromJson({{"residual_input", false}}, &parsed, &error)) << error;
  EXPECT_EQ(parsed, RodEncoding::Paper());
  ASSERT_TRUE(RodEncoding::FromJson({{"residual_input", true}}, &parsed, &error)) << error;
  EXPECT_EQ(parsed.edge_input_size(), 11);  // the paper's 5 and the residual's 6
  RodEncoding untouched = RodEncoding::Correction();
  for (const nlohmann::json& bad : {nlohmann::json("yes"), nlohmann::json(1), nlohmann::json()}) {
    EXPECT_FALSE(RodEncoding::FromJson({{"residual_input", bad}}, &untouched, &error));
    EXPECT_NE(error.find("rod_encoding.residual_input: '" + bad.dump() + "' is not one of true, "
                         "false"),
              std::string::npos)
        << error;
  }
  EXPECT_EQ(untouched, RodEncoding::Correction());
}

// Relative agreement of the residual input with the dense reference: the two compute b - S x in
// double in different orders (CSR rows against 6x6 blocks) and solve with D_j by LLT against
// LDLT; both round at a few eps of |S| |x|, and r is at least 1e-6 of that here.
constexpr double kResidualRounding = 1e-9;
// The graph stores features as float32: one rounding of 6e-8 of each entry, below 1e-6 of the
// largest.
constexpr double kFloatFeatureRounding = 1e-6;

// At every first outer iteration: the residual input from ScaledBaseResidual and from the run
// time's encoder, against D_j^{-1} (b - S x_base)_j from the system's CSR entries, with x_base
// the projection(4) guess of an independent history (and a fixed vector, so that a zero base
// does not hide S). Predicts zero.
class ResidualInputChecker final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "residual input checker"; }
  int num_checked = 0;
  double max_function_error = 0, max_encoder_error = 0, max_base_error = 0;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector*) override {
    const RodStepContext* context = RodContextOf(op);
    if (context == nullptr || context->outer_iteration != 0) return;
    const auto& system = static_cast<const ProjectionSystem&>(op);
    const int m = context->model->num_joints();
    ASSERT_EQ(system.num_blocks(), m);
    ASSERT_NE(system.sparse_matrix(), nullptr);
    const Eigen::MatrixXd dense = Eigen::MatrixXd(*system.sparse_matrix());
    auto reference = [&](const Eigen::VectorXd& base) {
      const Eigen::VectorXd residual = rhs - dense * base;
      Eigen::VectorXd scaled(6 * m);
      for (int j = 0; j < m; ++j) {
        scaled.segment<6>(6 * j) =
            dense.block(6 * j, 6 * j, 6, 6).ldlt().solve(residual.segment<6>(6 * j));
      }
      return scaled;
    };
    auto relative = [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
      return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), 1e-300);
    };
    std::vector<int> joint_blocks;
    std::string error;
    ASSERT_TRUE(FindJointBlocks(system, *context->model, &joint_blocks, &error)) << error;
    warmstart::Vector scratch;
    Eigen::VectorXd features;
    const Eigen::VectorXd fixed = Eigen::VectorXd::LinSpaced(6 * m, -1e-3, 2e-3);
    ScaledBaseResidual(system, rhs, fixed, joint_blocks, &scratch, &features);
    max_function_error = std::max(max_function_error, relative(features, reference(fixed)));
    warmstart::Vector base;
    projection_.PredictGuess(op, rhs, &base);
    const Eigen::VectorXd expected = reference(base);
    ScaledBaseResidual(system, rhs, base, joint_blocks, &scratch, &features);
    max_function_error = std::max(max_function_error, relative(features, expected));
    gnn::Graph graph;
    ASSERT_TRUE(encoding_.Encode(op, rhs, &graph, &error)) << error;
    ASSERT_EQ(graph.edge_features.rows(), 17);
    const Eigen::MatrixXd encoded_residual = graph.edge_features.bottomRows(6).cast<double>();
    const Eigen::MatrixXd encoded_base = graph.edge_features.middleRows(5, 6).cast<double>();
    max_encoder_error = std::max(
        max_encoder_error,
        relative(Eigen::Map<const Eigen::VectorXd>(encoded_residual.data(), 6 * m), expected));
    max_base_error = std::max(
        max_base_error,
        relative(Eigen::Map<const Eigen::VectorXd>(encoded_base.data(), 6 * m), base));
    ++num_checked;
  }
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override {
    const RodStepContext* context = RodContextOf(op);
    if (context == nullptr || context->outer_iteration != 0) return;
    projection_.ObserveSolution(op, rhs, solution);
    encoding_.Observe(op, rhs, solution);
  }

 private:
  warmstart::ProjectionWarmStart projection_{4};
  RodGraphEncoding encoding_{RodEncoding::ProjectionCorrectionWithResidual()};
};

TEST(RodEncodingTest, ResidualInputIsTheBaseResidualScaledByTheJointBlocks) {
  const RodModel model = RodUnderGravity(9);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.inner.relative_tolerance = 1e-6;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  ResidualInputChecker checker;
  simulator->set_warm_start(&checker);
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 8;  // beyond the projection's four vectors
  for (int step = 0; step < kSteps; ++step) ASSERT_TRUE(simulator->Step(&state).finite);
  EXPECT_EQ(checker.num_checked, kSteps);
  EXPECT_LE(checker.max_function_error, kResidualRounding);
  EXPECT_LE(checker.max_encoder_error, kFloatFeatureRounding);
  EXPECT_LE(checker.max_base_error, kFloatFeatureRounding);
}

// Encodes every first-iteration system with the paper's encoding and with the paper's plus the
// residual input, and records whether each says its edge inputs are unchanged since the last.
class EdgeCacheChecker final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "edge cache checker"; }
  int num_paper_unchanged = 0, num_residual_unchanged = 0, num_encoded = 0;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector*) override {
    const RodStepContext* context = RodContextOf(op);
    if (context == nullptr || context->outer_iteration != 0) return;
    gnn::Graph graph;
    std::string error;
    ASSERT_TRUE(paper_.Encode(op, rhs, &graph, &error)) << error;
    ASSERT_TRUE(residual_.Encode(op, rhs, &graph, &error)) << error;
    num_paper_unchanged += paper_.EdgeInputsUnchanged() ? 1 : 0;
    num_residual_unchanged += residual_.EdgeInputsUnchanged() ? 1 : 0;
    ++num_encoded;
  }

 private:
  RodGraphEncoding paper_{RodEncoding::Paper()};
  RodGraphEncoding residual_{{RodPositionFrame::kWorld, RodTarget::kMultipliers, true}};
};

TEST(RodEncodingTest, ResidualInputNeverReusesTheEncodedEdges) {
  const RodModel model = RodUnderGravity(7);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(2);
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  EdgeCacheChecker checker;
  simulator->set_warm_start(&checker);
  RodState state = MakeInitialState(model);
  for (int step = 0; step < 4; ++step) ASSERT_TRUE(simulator->Step(&state).finite);
  EXPECT_EQ(checker.num_encoded, 4);
  EXPECT_EQ(checker.num_paper_unchanged, 3);  // constant model inputs: cached after the first
  EXPECT_EQ(checker.num_residual_unchanged, 0);
}

TEST(RodEncodingTest, ResidualInputFillsTheLastSixColumnsOnlyWhenAsked) {
  const RodModel model = RodUnderGravity(6);
  const RodState state = MakeInitialState(model);
  const int m = model.num_joints();
  const Eigen::VectorXd base = Eigen::VectorXd::Constant(6 * m, 0.5);
  const Eigen::VectorXd residual = Eigen::VectorXd::LinSpaced(6 * m, -3.0, 3.0);
  const RodGraph with = EncodeRodGraph(
      model, state, RodEncoding::ProjectionCorrectionWithResidual(), &base, nullptr, &residual);
  ASSERT_EQ(with.edge_inputs.cols(), 17);
  for (int j = 0; j < m; ++j) {
    EXPECT_EQ(with.edge_inputs.row(j).segment<6>(5).transpose(), base.segment<6>(6 * j));
    EXPECT_EQ(with.edge_inputs.row(j).tail<6>().transpose(), residual.segment<6>(6 * j));
  }
  // An encoding without the option ignores the argument: its graph is the one of before.
  const RodGraph without = EncodeRodGraph(model, state, RodEncoding::ProjectionCorrection(), &base,
                                          nullptr, &residual);
  const RodGraph before = EncodeRodGraph(model, state, RodEncoding::ProjectionCorrection(), &base);
  EXPECT_EQ(without.edge_inputs, before.edge_inputs);
  EXPECT_EQ(without.node_inputs, before.node_inputs);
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
void ExpectZeroCorrectionReproduces(const RodEncoding& encoding, warmstart::WarmStartType base,
                                    OuterIterationSet served = OuterIterationSet::kFirst) {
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
  warmstart::ClassicalWarmStartOptions later_options;
  later_options.type = base;
  auto learned = MakeLearnedWarmStart(
      {std::make_shared<const gnn::GraphNetwork>(std::move(network)), encoding}, {},
      later_options, 4, nullptr, &error, served);
  ASSERT_NE(learned, nullptr) << error;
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
  if (served == OuterIterationSet::kAll) {
    for (int k = 1; k < learned->num_slots(); ++k) {
      const auto& slot = dynamic_cast<const RodLearnedWarmStart&>(learned->slot(k));
      EXPECT_EQ(slot.statistics().num_inferences, 20) << "slot " << k;
    }
    EXPECT_EQ(learned->Name(), "learned(rod)");
  } else {
    EXPECT_EQ(learned->Name(), "learned(rod), later " + learned->slot(1).Name());
  }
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

TEST(RodLearnedWarmStartTest, ZeroCorrectionWithTheResidualInputReproducesTheProjectionGuess) {
  ExpectZeroCorrectionReproduces(RodEncoding::ProjectionCorrectionWithResidual(),
                                 warmstart::WarmStartType::kProjection);
}

// In every outer iteration the zero correction gives each slot's projection(4) guess, which is
// what the classical slots give: each slot's base is formed from its own iteration's history.
TEST(RodLearnedWarmStartTest, ZeroCorrectionInEveryOuterIterationReproducesProjectionInEach) {
  ExpectZeroCorrectionReproduces(RodEncoding::ProjectionCorrectionWithScaledResidual(),
                                 warmstart::WarmStartType::kProjection, OuterIterationSet::kAll);
}

// A random network with the scaled residual in every outer iteration: every slot predicts every
// step, its guesses are finite and of the right size (none rejected by the safeguard), and every
// solve converges; the energy-optimal safeguard of the first slot is every slot's.
TEST(RodLearnedWarmStartTest, EveryOuterIterationGuessIsFiniteAndEverySolveConverges) {
  const RodEncoding encoding = RodEncoding::ProjectionCorrectionWithScaledResidual();
  const RodModel model = RodUnderGravity(16);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.inner.relative_tolerance = 1e-8;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  const RodNetwork network{
      std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
          gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, encoding.edge_input_size(),
                                         RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
          17)),
      encoding};
  warmstart::SafeguardOptions safeguard;
  safeguard.energy_optimal_scaling = true;
  warmstart::ClassicalWarmStartOptions unused_later;
  auto warm_start = MakeLearnedWarmStart(network, safeguard, unused_later, 4, nullptr, &error,
                                         OuterIterationSet::kAll);
  ASSERT_NE(warm_start, nullptr) << error;
  ASSERT_EQ(warm_start->num_slots(), 4);
  simulator->set_warm_start(warm_start.get());
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 12;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    ASSERT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_unconverged_solves, 0) << step;
    EXPECT_EQ(summary.num_failed_solves, 0) << step;
    EXPECT_EQ(summary.inner_iterations_per_outer.size(), 4u);
  }
  for (int k = 0; k < warm_start->num_slots(); ++k) {
    const auto& slot = dynamic_cast<const RodLearnedWarmStart&>(warm_start->slot(k));
    EXPECT_EQ(slot.statistics().num_inferences, kSteps) << "slot " << k;
    EXPECT_EQ(slot.statistics().num_encoding_failures, 0) << "slot " << k;
    EXPECT_EQ(slot.num_rejected_guesses(), 0) << "slot " << k;
    EXPECT_TRUE(slot.safeguard_options().energy_optimal_scaling) << "slot " << k;
    EXPECT_TRUE(slot.last_outputs().edge.allFinite()) << "slot " << k;
    EXPECT_EQ(slot.last_outputs().edge.cols(), model.num_joints()) << "slot " << k;
  }
  EXPECT_EQ(simulator->WarmStartName(), "learned(rod)");
}

TEST(RodEncodingTest, ScaleByResidualRoundTripsAndNeedsTheResidualInput) {
  const RodEncoding scaled = RodEncoding::ProjectionCorrectionWithScaledResidual();
  RodEncoding parsed;
  std::string error;
  ASSERT_TRUE(RodEncoding::FromJson(scaled.ToJson(), &parsed, &error)) << error;
  EXPECT_EQ(parsed, scaled);
  EXPECT_EQ(scaled.ToJson()["scale_by_residual"], true);
  EXPECT_EQ(scaled.edge_input_size(), 17);
  EXPECT_FALSE(RodEncoding::ProjectionCorrectionWithResidual().ToJson().contains(
      "scale_by_residual"));
  RodEncoding untouched = RodEncoding::Correction();
  EXPECT_FALSE(RodEncoding::FromJson({{"scale_by_residual", "yes"}}, &untouched, &error));
  EXPECT_NE(error.find("rod_encoding.scale_by_residual: '\"yes\"' is not one of true, false"),
            std::string::npos)
      << error;
  EXPECT_FALSE(RodEncoding::FromJson({{"target", "correction_to_projection"},
                                      {"scale_by_residual", true}},
                                     &untouched, &error));
  EXPECT_NE(error.find("rod_encoding.scale_by_residual: true needs residual_input true"),
            std::string::npos)
      << error;
  EXPECT_FALSE(RodEncoding::FromJson(
      {{"target", "rhs_scaled"}, {"residual_input", true}, {"scale_by_residual", true}},
      &untouched, &error));
  EXPECT_NE(error.find("target is 'rhs_scaled'"), std::string::npos) << error;
  EXPECT_EQ(untouched, RodEncoding::Correction());
}

TEST(RodEncodingTest, ScaleByResidualDividesTheResidualInputByItsLargestEntry) {
  const RodModel model = RodUnderGravity(6);
  const RodState state = MakeInitialState(model);
  const int m = model.num_joints();
  const Eigen::VectorXd base = Eigen::VectorXd::Constant(6 * m, 0.5);
  const Eigen::VectorXd residual = Eigen::VectorXd::LinSpaced(6 * m, -3e-5, 2e-5);
  const RodGraph graph =
      EncodeRodGraph(model, state, RodEncoding::ProjectionCorrectionWithScaledResidual(), &base,
                     nullptr, &residual);
  EXPECT_EQ(graph.output_scale, 3e-5);
  for (int j = 0; j < m; ++j) {
    EXPECT_EQ(graph.edge_inputs.row(j).segment<6>(5).transpose(), base.segment<6>(6 * j));
    EXPECT_EQ(graph.edge_inputs.row(j).tail<6>().transpose(), residual.segment<6>(6 * j) / 3e-5);
  }
  // A zero residual (an exact base) keeps the scale 1.
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6 * m);
  EXPECT_EQ(EncodeRodGraph(model, state, RodEncoding::ProjectionCorrectionWithScaledResidual(),
                           &base, nullptr, &zero)
                .output_scale,
            1.0);
}

TEST(RodLearnedWarmStartTest, ModelWithTheResidualInputLoadsAndPredictsFiniteGuesses) {
  const std::string path = ::testing::TempDir() + "/residual_input.json";
  const RodEncoding encoding = RodEncoding::ProjectionCorrectionWithResidual();
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, encoding.edge_input_size(),
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      13);
  (*network.mutable_metadata())["rod_encoding"] = encoding.ToJson();
  std::string error;
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  const RodNetwork loaded = LoadRodNetwork(path, &error);
  ASSERT_NE(loaded.network, nullptr) << error;
  EXPECT_EQ(loaded.encoding, encoding);
  const RodModel model = RodUnderGravity(14);
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.inner.relative_tolerance = 1e-8;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  warmstart::ClassicalWarmStartOptions later;
  later.type = warmstart::WarmStartType::kProjection;
  auto warm_start = MakeLearnedWarmStart(loaded, {}, later, 4, nullptr, &error);
  ASSERT_NE(warm_start, nullptr) << error;
  simulator->set_warm_start(warm_start.get());
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 10;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    ASSERT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_unconverged_solves, 0);
    EXPECT_EQ(summary.num_failed_solves, 0);
  }
  const RodLearnedWarmStart& learned = LearnedSlot(*warm_start);
  EXPECT_EQ(learned.statistics().num_inferences, kSteps);
  EXPECT_EQ(learned.statistics().num_encoding_failures, 0);
  EXPECT_EQ(learned.num_rejected_guesses(), 0);  // every guess finite and of the right size
  EXPECT_TRUE(learned.last_outputs().edge.allFinite());
  EXPECT_EQ(learned.last_outputs().edge.cols(), model.num_joints());
  // The same network with a residual key it does not fit, and a bad value, are refused.
  (*network.mutable_metadata())["rod_encoding"] = RodEncoding::ProjectionCorrection().ToJson();
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  EXPECT_EQ(LoadRodNetwork(path, &error).network, nullptr);
  EXPECT_NE(error.find("edge_input_size"), std::string::npos) << error;
  (*network.mutable_metadata())["rod_encoding"]["residual_input"] = "on";
  ASSERT_TRUE(gnn::SaveModel(network, path, &error)) << error;
  EXPECT_EQ(LoadRodNetwork(path, &error).network, nullptr);
  EXPECT_NE(error.find("metadata.rod_encoding.residual_input: '\"on\"'"), std::string::npos)
      << error;
  std::remove(path.c_str());
}

// Wraps the learned warm start of a model without the residual input and checks, at every first
// outer iteration, that its guess is bit for bit the one of the pieces it was trained with: the
// projection(4) base of an independent history, EncodeRodGraph with the base (no residual),
// the network's Predict, base + correction. Predicts the learned guess.
class ShippedModelChecker final : public warmstart::WarmStart {
 public:
  explicit ShippedModelChecker(const RodNetwork& model) : model_(model), learned_(model) {}
  std::string Name() const override { return "shipped model checker"; }
  int num_checked = 0, num_differing = 0;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override {
    const RodStepContext* context = RodContextOf(op);
    if (context == nullptr || context->outer_iteration != 0) return;
    learned_.PredictGuess(op, rhs, guess);
    warmstart::Vector base;
    projection_.PredictGuess(op, rhs, &base);
    const RodGraph rod_graph =
        EncodeRodGraph(*context->model, *context->state, model_.encoding, &base, &rhs);
    ToNetworkGraph(rod_graph, &graph_);
    model_.network->Predict(graph_, &workspace_, &outputs_);
    warmstart::Vector expected = base;
    for (int j = 0; j < outputs_.edge.cols(); ++j) {
      expected.segment<6>(6 * j) += outputs_.edge.col(j).cast<double>();
    }
    ++num_checked;
    if (guess->size() != expected.size() || *guess != expected) ++num_differing;
  }
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override {
    const RodStepContext* context = RodContextOf(op);
    if (context == nullptr || context->outer_iteration != 0) return;
    learned_.ObserveSolution(op, rhs, solution);
    projection_.ObserveSolution(op, rhs, solution);
  }

 private:
  RodNetwork model_;
  RodLearnedWarmStart learned_;
  warmstart::ProjectionWarmStart projection_{4};
  gnn::Graph graph_;
  gnn::InferenceWorkspace workspace_;
  gnn::GraphOutputs outputs_;
};

TEST(RodLearnedWarmStartTest, ShippedModelWithoutTheResidualKeyPredictsAsBefore) {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  const std::string path = std::string(dir != nullptr ? dir : ".") + "/models/bending.json";
  std::string error;
  const RodNetwork shipped = LoadRodNetwork(path, &error);
  ASSERT_NE(shipped.network, nullptr) << error;
  EXPECT_EQ(shipped.encoding, RodEncoding::ProjectionCorrection());
  EXPECT_FALSE(shipped.encoding.residual_input);
  EXPECT_EQ(shipped.network->config().edge_input_size, 11);
  const RodModel model = RodUnderGravity(20);
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.inner.relative_tolerance = 1e-6;
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  ShippedModelChecker checker(shipped);
  simulator->set_warm_start(&checker);
  RodState state = MakeInitialState(model);
  constexpr int kSteps = 12;
  for (int step = 0; step < kSteps; ++step) ASSERT_TRUE(simulator->Step(&state).finite);
  EXPECT_EQ(checker.num_checked, kSteps);
  EXPECT_EQ(checker.num_differing, 0);
}

// ---- The learned whole-step start (docs/learned_warm_start.md, "The step's whole correction").

// A network of the step target (rod_encoding.target step_correction_to_previous): random
// weights, its edge outputs (the correction to the previous step's final multipliers) scaled by
// `output_scale` through the normaliser, or zero with `zero_output`.
RodNetwork StepStartNetwork(uint64_t seed, double output_scale, bool zero_output = false) {
  const RodEncoding encoding = RodEncoding::StepCorrection();
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(
      gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, encoding.edge_input_size(),
                                     RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
      seed);
  std::string error;
  gnn::Normalizer normalizer = network.normalizer();
  normalizer.edge_output_norms *= output_scale;
  EXPECT_TRUE(network.SetNormalizer(normalizer, &error)) << error;
  if (zero_output) {
    gnn::GraphNetworkParameters<float> parameters = network.parameters();
    parameters.edge_decoder.weights.back().setZero();
    parameters.edge_decoder.biases.back().setZero();
    EXPECT_TRUE(network.SetParameters(parameters, &error)) << error;
  }
  return {std::make_shared<const gnn::GraphNetwork>(std::move(network)), encoding};
}

// Each role refuses the other's model, naming the key and its value: a step-start model as the
// guess of an outer iteration, an outer-iteration model as the step's start.
TEST(RodLearnedWarmStartTest, AModelOfTheWrongRoleIsRefusedNamingItsTarget) {
  std::string error;
  const RodNetwork step = StepStartNetwork(3, 1.0);
  EXPECT_EQ(MakeLearnedWarmStart(step, {}, {}, 4, nullptr, &error), nullptr);
  EXPECT_NE(error.find("rod_encoding.target: 'step_correction_to_previous'"), std::string::npos)
      << error;
  EXPECT_NE(MakeLearnedStepStart(step, &error), nullptr) << error;
  const RodEncoding per_iteration = RodEncoding::ProjectionCorrection();
  const RodNetwork solve{
      std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(
          gnn::GraphNetworkConfig::Paper(RodGraph::kNodeInputSize, per_iteration.edge_input_size(),
                                         RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize),
          4)),
      per_iteration};
  error.clear();
  EXPECT_EQ(MakeLearnedStepStart(solve, &error), nullptr);
  EXPECT_NE(error.find("rod_encoding.target: 'correction_to_projection'"), std::string::npos)
      << error;
  EXPECT_NE(error.find("step_correction_to_previous"), std::string::npos) << error;
  // The key round-trips through the model file's encoding.
  RodEncoding parsed;
  ASSERT_TRUE(RodEncoding::FromJson(RodEncoding::StepCorrection().ToJson(), &parsed, &error))
      << error;
  EXPECT_EQ(parsed, RodEncoding::StepCorrection());
  EXPECT_TRUE(parsed.predicts_step());
  EXPECT_EQ(parsed.edge_input_size(), 11);
}

// A network whose correction is zero starts every step from the previous step's final
// multipliers: the classical whole-step start (multiplier_warm_start "all") bit for bit. The
// base must be the last step's final lambda, observed once per step; a base that is missing,
// stale or another iteration's solution changes the iterations.
TEST(RodLearnedWarmStartTest, ZeroStepCorrectionReproducesThePreviousMultipliersStart) {
  const RodModel model = RodUnderGravity(15);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  auto classical = RodSimulator::Create(model, options, &error);
  auto learned = RodSimulator::Create(model, options, &error);
  ASSERT_NE(classical, nullptr) << error;
  ASSERT_NE(learned, nullptr) << error;
  auto step_start = MakeLearnedStepStart(StepStartNetwork(5, 1.0, /*zero_output=*/true), &error);
  ASSERT_NE(step_start, nullptr) << error;
  learned->set_step_start_predictor(step_start.get());
  RodState a = MakeInitialState(model), b = MakeInitialState(model);
  constexpr int kSteps = 15;
  int num_warm = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary expected = classical->Step(&a);
    const StepSummary actual = learned->Step(&b);
    EXPECT_EQ(actual.inner_iterations_per_outer, expected.inner_iterations_per_outer) << step;
    EXPECT_EQ(actual.num_multiplier_warm_starts, expected.num_multiplier_warm_starts) << step;
    EXPECT_EQ(b.positions, a.positions) << step;
    num_warm += actual.num_multiplier_warm_starts;
  }
  EXPECT_GT(num_warm, kSteps / 2);  // the start was kept, so the base was really used
  // Every step but the first (which recalls nothing) asked the network once.
  EXPECT_EQ(step_start->statistics().num_inferences, kSteps - 1);
  EXPECT_EQ(step_start->statistics().num_encoding_failures, 0);
}

// A garbage prediction (random weights, outputs 1e3 times the normaliser's) never makes a step
// fail: the merit check undoes every start it makes, and each step then runs from the cold start
// exactly as a simulator without any multiplier start does.
TEST(RodLearnedWarmStartTest, GarbageStepStartIsUndoneAndTheStepRunsAsCold) {
  constexpr double kGarbageScale = 1e3;
  const RodModel model = RodUnderGravity(16);
  std::string error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(4);
  options.solver.inner.relative_tolerance = 1e-8;
  auto cold = RodSimulator::Create(model, options, &error);
  ASSERT_NE(cold, nullptr) << error;
  options.solver.multiplier_warm_start = MultiplierWarmStart::kAll;
  auto learned = RodSimulator::Create(model, options, &error);
  ASSERT_NE(learned, nullptr) << error;
  auto step_start = MakeLearnedStepStart(StepStartNetwork(7, kGarbageScale), &error);
  ASSERT_NE(step_start, nullptr) << error;
  learned->set_step_start_predictor(step_start.get());
  RodState a = MakeInitialState(model), b = MakeInitialState(model);
  constexpr int kSteps = 12;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary expected = cold->Step(&a);
    const StepSummary actual = learned->Step(&b);
    ASSERT_TRUE(actual.finite) << step;
    EXPECT_EQ(actual.num_failed_solves, 0) << step;
    EXPECT_EQ(actual.num_unconverged_solves, 0) << step;
    EXPECT_EQ(actual.num_multiplier_warm_starts, 0) << step;
    EXPECT_EQ(actual.num_rejected_multiplier_warm_starts, step > 0 ? 1 : 0) << step;
    EXPECT_EQ(actual.inner_iterations_per_outer, expected.inner_iterations_per_outer) << step;
    EXPECT_EQ(b.positions, a.positions) << step;
    EXPECT_EQ(b.multipliers, a.multipliers) << step;
  }
  EXPECT_EQ(step_start->statistics().num_inferences, kSteps - 1);
  EXPECT_TRUE(step_start->last_outputs().edge.allFinite());
}

}  // namespace
}  // namespace rod
