// The adapter conformance suite instantiated for the springs adapter: Newton systems recorded
// from backward Euler simulations of a hanging chain and of cloth patches (sizes drawn from the
// seed), each system exactly as the solvers saw it, with the unknowns its graph encoding decodes.
#include <random>

#include "adapter_conformance.h"
#include "springs/spring_graph.h"
#include "springs/spring_simulator.h"

namespace {

// Records every Newton system the simulator asks a guess for, and the unknowns the springs graph
// encoding would decode for it (and proposes zero).
class RecordingWarmStart final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "recording"; }
  std::vector<conformance::AdapterProblem> problems;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override {
    ASSERT_NE(op.sparse_matrix(), nullptr);
    ASSERT_NE(op.layout(), nullptr);
    conformance::AdapterProblem problem;
    problem.matrix = *op.sparse_matrix();
    problem.rhs = rhs;
    gnn::Graph graph;
    std::string error;
    EXPECT_TRUE(encoding_.Encode(op, rhs, &graph, &error)) << error;
    problem.num_graph_unknowns = springs::SpringGraphEncoding::NumDecodedUnknowns(graph);
    problem.layout = *op.layout();
    problems.push_back(std::move(problem));
    guess->setZero();
  }

 private:
  springs::SpringGraphEncoding encoding_;
};

void Record(const springs::SpringModelDescription& description, double time_step, int num_steps,
            std::vector<conformance::AdapterProblem>* problems) {
  springs::SpringModel model;
  std::string error;
  EXPECT_TRUE(springs::SpringModel::Build(description, &model, &error)) << error;
  springs::SpringSimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.outer.max_num_outer_iterations = 3;
  auto simulator = springs::SpringSimulator::Create(model, options, &error);
  EXPECT_NE(simulator, nullptr) << error;
  RecordingWarmStart recorder;
  simulator->set_warm_start(&recorder);
  springs::SpringState state = springs::MakeInitialState(model);
  for (int step = 0; step < num_steps; ++step) simulator->Step(&state);
  for (auto& problem : recorder.problems) problems->push_back(std::move(problem));
}

struct SpringsAdapterTraits {
  static std::vector<conformance::AdapterProblem> MakeProblems(unsigned seed) {
    std::mt19937 random(seed);
    std::uniform_int_distribution<int> size(4, 12);
    std::uniform_real_distribution<double> log10_stiffness(2.0, 5.0);
    std::vector<conformance::AdapterProblem> problems;
    springs::SpringModelDescription description;
    std::string error;
    springs::ChainOptions chain;
    chain.num_particles = 2 * size(random);
    chain.direction = springs::Vector3(1, 0, 0);
    chain.stiffness = std::pow(10.0, log10_stiffness(random));
    EXPECT_TRUE(springs::MakeChainDescription(chain, &description, &error)) << error;
    Record(description, 0.01, 3, &problems);
    springs::ClothOptions cloth;
    cloth.num_rows = size(random);
    cloth.num_columns = size(random);
    cloth.structural_stiffness = std::pow(10.0, log10_stiffness(random));
    cloth.bending_stiffness = 10;
    EXPECT_TRUE(springs::MakeClothDescription(cloth, &description, &error)) << error;
    Record(description, 0.02, 3, &problems);
    return problems;
  }
};

}  // namespace

namespace conformance {
namespace {

using Adapters = ::testing::Types<SpringsAdapterTraits>;
INSTANTIATE_TYPED_TEST_SUITE_P(Springs, AdapterConformanceTest, Adapters);

}  // namespace
}  // namespace conformance
