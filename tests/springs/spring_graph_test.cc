// Checks the springs graph encoding: the graph has a node per particle and two edges per spring
// with the documented features, Decode fills exactly the free particles' blocks, and a
// (randomly initialised) network plugs into the step through bridge::LearnedWarmStart without
// changing the trajectory; operators that are no springs system fall back to zero.
#include "springs/spring_graph.h"

#include <gtest/gtest.h>

#include "springs/spring_simulator.h"

namespace springs {
namespace {

SpringModel SmallCloth() {
  ClothOptions cloth;
  cloth.num_rows = 4;
  cloth.num_columns = 3;
  SpringModelDescription description;
  std::string error;
  EXPECT_TRUE(MakeClothDescription(cloth, &description, &error)) << error;
  SpringModel model;
  EXPECT_TRUE(SpringModel::Build(description, &model, &error)) << error;
  return model;
}

std::shared_ptr<const gnn::GraphNetwork> RandomNetwork(uint64_t seed) {
  const bridge::EncodingShape shape = SpringGraphEncoding::kShape;
  gnn::GraphNetworkConfig config = gnn::GraphNetworkConfig::Paper(
      shape.node_inputs, shape.edge_inputs, shape.node_outputs, shape.edge_outputs);
  config.latent_size = 8;
  config.hidden_width = 8;
  config.num_blocks = 2;
  return std::make_shared<const gnn::GraphNetwork>(gnn::GraphNetwork::CreateRandom(config, seed));
}

// Records the graph of every system the step asks a guess for.
class EncodingRecorder final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "encoding_recorder"; }
  std::vector<gnn::Graph> graphs;
  std::vector<warmstart::Vector> rhs;
  std::vector<SpringStepContext> contexts;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& b,
                      warmstart::Vector* guess) override {
    gnn::Graph graph;
    std::string error;
    EXPECT_TRUE(encoding_.Encode(op, b, &graph, &error)) << error;
    graphs.push_back(graph);
    rhs.push_back(b);
    contexts.push_back(*SpringContextOf(op));
    guess->setZero();
  }

 private:
  SpringGraphEncoding encoding_;
};

TEST(SpringGraphTest, NodesAreParticlesAndEdgesAreSpringsBothWays) {
  const SpringModel model = SmallCloth();
  std::string error;
  auto simulator = SpringSimulator::Create(model, {}, &error);
  ASSERT_NE(simulator, nullptr) << error;
  EncodingRecorder recorder;
  simulator->set_warm_start(&recorder);
  SpringState state = MakeInitialState(model);
  simulator->Step(&state);
  ASSERT_FALSE(recorder.graphs.empty());
  const gnn::Graph& graph = recorder.graphs.front();
  const bridge::EncodingShape shape = SpringGraphEncoding::kShape;
  EXPECT_TRUE(gnn::ValidateGraphStructure(graph, shape.node_inputs, shape.edge_inputs, &error))
      << error;
  EXPECT_EQ(graph.num_nodes(), model.num_particles());
  EXPECT_EQ(graph.num_edges(), 2 * model.num_springs());
  EXPECT_EQ(SpringGraphEncoding::NumDecodedUnknowns(graph), 3 * model.num_free_particles());
  // Node features: the pinned flag, and r / m of a free particle (the first Newton iteration
  // from rest: r = h m g, so r / m = h g).
  EXPECT_EQ(graph.node_features(6, 0), 1.0f);
  EXPECT_EQ(graph.node_features(6, 1), 0.0f);
  EXPECT_FLOAT_EQ(graph.node_features(4, 1), static_cast<float>(0.01 * -9.81));
  // Edge features of spring 0 (0 -> 1, along +x at rest length) and its reverse.
  const Spring& spring = model.springs()[0];
  EXPECT_EQ(graph.senders[0], spring.a);
  EXPECT_EQ(graph.receivers[0], spring.b);
  EXPECT_EQ(graph.senders[1], spring.b);
  EXPECT_FLOAT_EQ(graph.edge_features(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(graph.edge_features(0, 1), -1.0f);
  EXPECT_NEAR(graph.edge_features(3, 0), 0.0f, 1e-6f);  // unstrained
  EXPECT_FLOAT_EQ(graph.edge_features(4, 0),
                  static_cast<float>(1e-4 * spring.stiffness / model.particles()[spring.b].mass));
}

TEST(SpringGraphTest, DecodeFillsTheFreeParticlesBlocks) {
  const SpringModel model = SmallCloth();
  std::string error;
  auto simulator = SpringSimulator::Create(model, {}, &error);
  EncodingRecorder recorder;
  simulator->set_warm_start(&recorder);
  SpringState state = MakeInitialState(model);
  simulator->Step(&state);
  gnn::GraphOutputs outputs;
  outputs.node.resize(3, model.num_particles());
  for (int i = 0; i < model.num_particles(); ++i) outputs.node.col(i).setConstant(i);
  const SpringSystem& system = simulator->spring_system();
  warmstart::Vector guess = warmstart::Vector::Zero(system.rows());
  SpringGraphEncoding encoding;
  encoding.Decode(outputs, system, recorder.rhs.back(), &guess);
  for (int p = 0; p < model.num_free_particles(); ++p) {
    EXPECT_EQ(guess.segment<3>(3 * p), Vector3::Constant(model.free_particles()[p])) << p;
  }
}

TEST(SpringGraphTest, LearnedWarmStartPlugsIntoTheStepAndKeepsTheTrajectory) {
  // A random network is a poor guess; the safeguard and the convergence test make it cost
  // iterations only: the trajectory is that of the zero guess to the solver tolerance (Newton
  // to 1e-10 m/s: h * 1e-10 per step, 20 steps, margin 5).
  constexpr double kTrajectoryTolerance = 1e-10;  // m
  const SpringModel model = SmallCloth();
  SpringSimulatorOptions options;
  options.solver.outer.violation_tolerance = 1e-10;
  options.solver.outer.max_num_outer_iterations = 40;
  options.solver.inner.relative_tolerance = 1e-10;
  std::string error;
  auto reference = SpringSimulator::Create(model, options, &error);
  auto learned = SpringSimulator::Create(model, options, &error);
  ASSERT_NE(learned, nullptr) << error;
  bridge::LearnedWarmStart warm_start(RandomNetwork(3), std::make_shared<SpringGraphEncoding>());
  learned->set_warm_start(&warm_start);
  EXPECT_EQ(learned->WarmStartName(), "learned(springs)");
  SpringState a = MakeInitialState(model), b = MakeInitialState(model);
  int num_solves = 0;
  for (int step = 0; step < 20; ++step) {
    reference->Step(&a);
    const StepSummary summary = learned->Step(&b);
    ASSERT_TRUE(summary.finite);
    EXPECT_EQ(summary.num_unconverged_solves, 0);
    num_solves += summary.num_outer_iterations;
  }
  EXPECT_LT((a.positions - b.positions).lpNorm<Eigen::Infinity>(), kTrajectoryTolerance);
  EXPECT_EQ(warm_start.statistics().num_inferences, num_solves);
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 0);
}

TEST(SpringGraphTest, OperatorThatIsNoSpringsSystemFallsBackToZero) {
  const warmstart::SparseMatrix identity = [] {
    warmstart::SparseMatrix m(6, 6);
    m.setIdentity();
    return m;
  }();
  const warmstart::SparseMatrixOperator op(identity);
  bridge::LearnedWarmStart warm_start(RandomNetwork(4), std::make_shared<SpringGraphEncoding>());
  warmstart::Vector guess;
  warm_start.PredictGuess(op, warmstart::Vector::Ones(6), &guess);
  EXPECT_EQ(guess, warmstart::Vector::Zero(6));
  EXPECT_EQ(warm_start.statistics().num_encoding_failures, 1);
  EXPECT_NE(warm_start.statistics().last_error.find("not a springs system"), std::string::npos)
      << warm_start.statistics().last_error;
}

}  // namespace
}  // namespace springs
