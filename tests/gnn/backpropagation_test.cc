// Finite-difference checks of the hand-written backward pass: every scalar of every weight and
// bias, for every block type, aggregation, activation, with and without residuals, and for the
// multilevel network (coarse blocks, prolongation, up blocks, restriction).
#include "gnn/backpropagation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_graphs.h"

namespace gnn {
namespace {

using testing::MakeRandomGraph;
using testing::MakeTinyConfig;

// Central differences in double: truncation error ~ h^2 * f''' and rounding ~ eps * f / h; with
// h = 1e-6 and O(1) losses both are below 1e-8.
constexpr double kStep = 1e-6;
constexpr double kAbsoluteTolerance = 1e-7;
constexpr double kRelativeTolerance = 1e-5;

struct GradientCase {
  const char* name;
  Aggregation aggregation;
  bool residual;
  int num_mlp_layers;
  int num_blocks;
  Activation hidden;
  Activation latent;
  Activation output;
  int node_outputs;
  int edge_outputs;
  int max_num_levels = 0;  // multilevel cases: > 0
  int num_level_blocks = 1;
  friend void PrintTo(const GradientCase& c, std::ostream* os) { *os << c.name; }
};

// Returns the loss for `parameters` on the fixed sample.
double Loss(const GraphNetworkConfig& config, const GraphNetworkParameters<double>& parameters,
            const Normalizer& normalizer, const Graph& graph, const GraphValues& target) {
  return EvaluateLossAndGradient(config, parameters, normalizer, graph, target, MseLoss(),
                                 LossContext{}, nullptr);
}

class BackpropagationTest : public ::testing::TestWithParam<GradientCase> {};

TEST_P(BackpropagationTest, GradientMatchesFiniteDifferencesForEveryParameter) {
  const GradientCase& c = GetParam();
  GraphNetworkConfig config = MakeTinyConfig(3, 2, c.node_outputs, c.edge_outputs);
  config.aggregation = c.aggregation;
  config.residual = c.residual;
  config.num_mlp_layers = c.num_mlp_layers;
  config.num_blocks = c.num_blocks;
  config.hidden_activation = c.hidden;
  config.latent_activation = c.latent;
  config.output_activation = c.output;
  config.max_num_levels = c.max_num_levels;
  config.num_level_blocks = c.num_level_blocks;
  config.min_coarse_nodes = 2;
  GraphNetworkParameters<double> parameters = InitializeParameters(config, 5);
  // Non-zero biases so their gradients are exercised away from the initial point.
  std::mt19937_64 engine(6);
  GraphNetworkParameters<double>::VisitArrays(parameters, [&](const std::string&, auto& array) {
    if (array.cols() == 1) {
      for (Eigen::Index i = 0; i < array.size(); ++i)
        array(i) = testing::Uniform(engine, -0.3, 0.3);
    }
  });
  Normalizer normalizer = Normalizer::Identity(3, 2, c.node_outputs, c.edge_outputs);
  normalizer.node_inputs[1] = {false, 0.2, 1.5};
  normalizer.node_output_norms.setLinSpaced(c.node_outputs, 0.5, 2.0);
  normalizer.edge_output_norms.setLinSpaced(c.edge_outputs, 3.0, 1.0);
  // A multilevel case needs a graph with at least two coarse levels (checked below): a chain
  // through all nodes plus random edges (repeated edges, self-loops, a node without in-edges).
  const int n = config.is_multilevel() ? 12 : 6;
  const int m = config.is_multilevel() ? 20 : 11;
  Graph graph = MakeRandomGraph(n, m, 3, 2, 7);
  if (config.is_multilevel()) {
    for (int j = 0; j + 1 < n; ++j) {
      graph.senders[j] = j;
      graph.receivers[j] = j + 1;
    }
  }
  GraphValues target;
  target.node = Eigen::MatrixXd::Random(c.node_outputs, n) * 0.5;
  target.edge = Eigen::MatrixXd::Random(c.edge_outputs, m) * 0.5;
  if (config.is_multilevel()) {
    GraphHierarchy hierarchy;
    BuildGraphHierarchy(n, graph.senders, graph.receivers,
                        {config.max_num_levels, config.min_coarse_nodes}, &hierarchy);
    ASSERT_GE(hierarchy.depth(), std::min(2, config.max_num_levels));
  }

  GraphNetworkParameters<double> gradient = ZeroParameters(config);
  EvaluateLossAndGradient(config, parameters, normalizer, graph, target, MseLoss(), LossContext{},
                          &gradient);
  Eigen::VectorXd flat, analytic;
  parameters.ToFlat(&flat);
  gradient.ToFlat(&analytic);
  ASSERT_GT(analytic.cwiseAbs().maxCoeff(), 0.0);
  // Every multilevel group takes part (a group the passes skipped would have a zero gradient and
  // pass the finite-difference check trivially).
  GraphNetworkParameters<double>::VisitArrays(gradient, [&](const std::string& name,
                                                            const auto& array) {
    if (name.rfind("blocks", 0) != 0 && name.find("blocks[") != std::string::npos) {
      EXPECT_GT(array.cwiseAbs().maxCoeff(), 0.0) << name;  // coarse_blocks, up_blocks
    }
    if (name.rfind("prolongation", 0) == 0) {
      EXPECT_GT(array.cwiseAbs().maxCoeff(), 0.0) << name;
    }
  });
  // Names for the failure messages, in the same order as the flat vector.
  std::vector<std::string> names;
  GraphNetworkParameters<double>::VisitArrays(parameters,
                                              [&](const std::string& name, const auto& array) {
                                                for (Eigen::Index i = 0; i < array.size(); ++i)
                                                  names.push_back(name + "#" + std::to_string(i));
                                              });
  int num_checked = 0;
  GraphNetworkParameters<double> perturbed = parameters;
  for (Eigen::Index i = 0; i < flat.size(); ++i) {
    Eigen::VectorXd x = flat;
    x(i) = flat(i) + kStep;
    perturbed.FromFlat(x);
    const double plus = Loss(config, perturbed, normalizer, graph, target);
    x(i) = flat(i) - kStep;
    perturbed.FromFlat(x);
    const double minus = Loss(config, perturbed, normalizer, graph, target);
    const double numeric = (plus - minus) / (2 * kStep);
    EXPECT_NEAR(analytic(i), numeric, kAbsoluteTolerance + kRelativeTolerance * std::abs(numeric))
        << names[i];
    ++num_checked;
  }
  EXPECT_EQ(num_checked, parameters.NumScalars());
}

INSTANTIATE_TEST_SUITE_P(
    AllLayerTypes, BackpropagationTest,
    ::testing::Values(
        GradientCase{"SumResidualTanh", Aggregation::kSum, true, 2, 2, Activation::kTanh,
                     Activation::kIdentity, Activation::kTanh, 2, 3},
        GradientCase{"MeanResidualSigmoid", Aggregation::kMean, true, 2, 2, Activation::kSigmoid,
                     Activation::kTanh, Activation::kTanh, 2, 3},
        GradientCase{"SumNoResidual", Aggregation::kSum, false, 2, 2, Activation::kTanh,
                     Activation::kSigmoid, Activation::kTanh, 2, 3},
        GradientCase{"MeanNoResidualThreeLayers", Aggregation::kMean, false, 3, 1,
                     Activation::kTanh, Activation::kIdentity, Activation::kIdentity, 2, 3},
        GradientCase{"OneLayerThreeBlocks", Aggregation::kSum, true, 1, 3, Activation::kTanh,
                     Activation::kTanh, Activation::kTanh, 2, 3},
        // ReLU: a pre-activation within kStep of 0 would break the check; at this seeded
        // point there is none (the check would fail otherwise).
        GradientCase{"Relu", Aggregation::kSum, true, 2, 2, Activation::kRelu,
                     Activation::kIdentity, Activation::kTanh, 2, 3},
        GradientCase{"NoBlocks", Aggregation::kSum, true, 2, 0, Activation::kTanh,
                     Activation::kIdentity, Activation::kTanh, 2, 3},
        GradientCase{"NodeOutputsOnly", Aggregation::kMean, true, 2, 2, Activation::kTanh,
                     Activation::kIdentity, Activation::kTanh, 3, 0},
        GradientCase{"EdgeOutputsOnly", Aggregation::kSum, true, 2, 2, Activation::kTanh,
                     Activation::kIdentity, Activation::kTanh, 0, 2},
        GradientCase{"MultilevelSumResidual", Aggregation::kSum, true, 2, 1, Activation::kTanh,
                     Activation::kIdentity, Activation::kTanh, 2, 3, 3, 1},
        GradientCase{"MultilevelMeanNoResidualTwoLevelBlocks", Aggregation::kMean, false, 2, 1,
                     Activation::kSigmoid, Activation::kTanh, Activation::kTanh, 2, 3, 3, 2},
        GradientCase{"MultilevelOneLayerNoFineBlocks", Aggregation::kSum, true, 1, 0,
                     Activation::kTanh, Activation::kTanh, Activation::kTanh, 2, 3, 2, 1},
        GradientCase{"MultilevelNodeOutputsOnly", Aggregation::kMean, true, 2, 1,
                     Activation::kTanh, Activation::kIdentity, Activation::kTanh, 3, 0, 32, 1}),
    [](const ::testing::TestParamInfo<GradientCase>& info) { return info.param.name; });

}  // namespace
}  // namespace gnn
