// The adapter conformance suite instantiated for the rod adapter: projection systems recorded
// from simulations of the paper's two scenarios, sampled from its Table 1 with a fixed seed.
#include <random>

#include "adapter_conformance.h"
#include "rod/rod_graph.h"
#include "rod/rod_simulator.h"
#include "rod/paper_scenarios.h"

namespace {

// Records every projection system the simulator asks a guess for (and proposes zero).
class RecordingWarmStart final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "recording"; }
  std::vector<conformance::AdapterProblem> problems;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override {
    const rod::RodStepContext* context = rod::RodContextOf(op);
    ASSERT_NE(context, nullptr);
    const rod::RodGraph graph = rod::EncodeRodGraph(*context->model, *context->state);
    conformance::AdapterProblem problem;
    problem.matrix = *op.sparse_matrix();
    problem.rhs = rhs;
    problem.num_graph_unknowns = graph.num_edges() * rod::RodGraph::kEdgeOutputSize;
    problems.push_back(std::move(problem));
    guess->setZero();
  }
};

struct RodAdapterTraits {
  static std::vector<conformance::AdapterProblem> MakeProblems(unsigned seed) {
    std::mt19937 random(seed);
    rod::SceneEffects effects;
    effects.gravity = rod::Vector3(0, -9.81, 0);
    std::vector<conformance::AdapterProblem> problems;
    for (const rod::RodDescription& description :
         {rod::SampleBendingRod({}, random), rod::SampleHelix({}, random)}) {
      rod::RodModel model;
      std::string error;
      EXPECT_TRUE(rod::RodModel::Build({description}, effects, &model, &error)) << error;
      rod::SimulatorOptions options;
      options.solver.outer.max_num_outer_iterations = 2;
      auto simulator = rod::RodSimulator::Create(model, options, &error);
      EXPECT_NE(simulator, nullptr) << error;
      RecordingWarmStart recorder;
      simulator->set_warm_start(&recorder);
      rod::RodState state = rod::MakeInitialState(model);
      for (int step = 0; step < 3; ++step) simulator->Step(&state);
      for (auto& problem : recorder.problems) problems.push_back(std::move(problem));
    }
    return problems;
  }
};

}  // namespace

namespace conformance {
namespace {

using Adapters = ::testing::Types<RodAdapterTraits>;
INSTANTIATE_TYPED_TEST_SUITE_P(Rod, AdapterConformanceTest, Adapters);

TEST(RodGraphTest, EncodesThePaperFeatures) {
  rod::RodDescription description;
  description.num_segments = 5;
  rod::RodModel model;
  std::string error;
  ASSERT_TRUE(rod::RodModel::Build({description}, {}, &model, &error)) << error;
  const rod::RodState state = rod::MakeInitialState(model);
  const rod::RodGraph graph = rod::EncodeRodGraph(model, state);
  EXPECT_EQ(graph.num_nodes, 5);
  EXPECT_EQ(graph.num_edges(), 4);
  EXPECT_EQ(graph.node_inputs.cols(), 14);
  EXPECT_EQ(graph.edge_inputs.cols(), 5);
  EXPECT_EQ(graph.node_inputs(0, 11), 0.0);  // f0: the first segment is fixed
  EXPECT_EQ(graph.node_inputs(1, 11), 1.0);
  EXPECT_EQ(graph.node_inputs(3, 12), 0.0);  // f1: the rod's first segment is fixed
  EXPECT_EQ(graph.node_inputs(3, 13), 1.0);  // f2: its last is free
  EXPECT_DOUBLE_EQ(graph.node_inputs(4, 10), 1.0);  // alpha of the last segment
  EXPECT_EQ(graph.edge_inputs(2, 3), 1e5);
  EXPECT_EQ(graph.senders[2], 2);
  EXPECT_EQ(graph.receivers[2], 3);
}

}  // namespace
}  // namespace conformance
