// Tests of float inference: determinism, batching, the encoded-edge cache, agreement with the
// double training pass for every architecture option, and rejection of mismatched graphs.
#include "gnn/graph_network.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>

#include "gnn/backpropagation.h"
#include "gnn/model_file.h"
#include "expect_same_network.h"
#include "test_graphs.h"

namespace gnn {
namespace {

using testing::ExpectBitIdentical;
using testing::ExpectSameNetwork;
using testing::MakeChainGraph;
using testing::MakeRandomGraph;
using testing::MakeTinyConfig;

// Float inference against the double pass: a few float roundings per layer on O(1) values.
constexpr double kFloatVersusDoubleTolerance = 2e-4;
// Batched vs per-graph GEMMs may use different kernel paths for the last columns of a chunk.
constexpr float kBatchTolerance = 1e-5f;
// Fused against reference kernels, both float: they sum each dot product in a different order
// (Eigen's GEMM in blocks of k, the fused kernel in input order with one FMA per term) and add
// the bias at a different point, so each layer differs by a few roundings (2^-24 relative) of
// O(1) activations; through 3 residual blocks and the tanh that stays below 1e-5 of the norm
// (measured: below 1e-5 for every single-level case). The multilevel networks' random weights
// with sum aggregation and residuals over up to 7 coarse levels grow the activations and their
// roundings (measured: up to 6.5e-5 of the norm); there both float paths are held to the float
// versus double tolerance, which each of them meets against the double pass.
constexpr double kFusedVersusReferenceTolerance = 1e-5;

std::string SourceDir() {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

// Predicts with the fused kernels (the default) and with the reference kernels, each with its own
// workspace, and checks every output row against the norm of that output.
void ExpectFusedAgreesWithReference(const GraphNetwork& network, const Graph& graph) {
  const double tolerance = network.config().is_multilevel() ? kFloatVersusDoubleTolerance
                                                            : kFusedVersusReferenceTolerance;
  InferenceWorkspace fused_workspace, reference_workspace;
  reference_workspace.UseReferenceKernels(true);
  GraphOutputs fused, reference;
  network.Predict(graph, &fused_workspace, &fused);
  network.Predict(graph, &reference_workspace, &reference);
  ASSERT_EQ(fused.node.rows(), reference.node.rows());
  ASSERT_EQ(fused.node.cols(), reference.node.cols());
  ASSERT_EQ(fused.edge.rows(), reference.edge.rows());
  ASSERT_EQ(fused.edge.cols(), reference.edge.cols());
  for (int i = 0; i < fused.node.rows(); ++i) {
    EXPECT_LE((fused.node.row(i) - reference.node.row(i)).cwiseAbs().maxCoeff(),
              tolerance * network.normalizer().node_output_norms(i))
        << "node output " << i;
  }
  for (int i = 0; i < fused.edge.rows(); ++i) {
    EXPECT_LE((fused.edge.row(i) - reference.edge.row(i)).cwiseAbs().maxCoeff(),
              tolerance * network.normalizer().edge_output_norms(i))
        << "edge output " << i;
  }
}

GraphNetwork MakeNetworkWithNorms(const GraphNetworkConfig& config, uint64_t seed) {
  GraphNetwork network = GraphNetwork::CreateRandom(config, seed);
  Normalizer normalizer = network.normalizer();
  for (size_t f = 0; f < normalizer.node_inputs.size(); ++f) {
    normalizer.node_inputs[f] = {false, 0.1 * f, 1.0 + 0.5 * f};
  }
  for (size_t f = 0; f < normalizer.edge_inputs.size(); ++f) {
    normalizer.edge_inputs[f] = {false, -0.2 * f, 2.0};
  }
  for (Eigen::Index i = 0; i < normalizer.node_output_norms.size(); ++i) {
    normalizer.node_output_norms(i) = 1e-3 * (i + 1);
  }
  for (Eigen::Index i = 0; i < normalizer.edge_output_norms.size(); ++i) {
    normalizer.edge_output_norms(i) = 10.0 * (i + 1);
  }
  std::string error;
  EXPECT_TRUE(network.SetNormalizer(normalizer, &error)) << error;
  return network;
}

// Predicts twice with one workspace and once with a fresh one; the three must be bit-identical.
// Returns the prediction.
GraphOutputs ExpectRepeatable(const GraphNetwork& network, const Graph& graph) {
  InferenceWorkspace workspace, fresh_workspace;
  GraphOutputs first, second, third;
  network.Predict(graph, &workspace, &first);
  network.Predict(graph, &workspace, &second);
  network.Predict(graph, &fresh_workspace, &third);
  ExpectBitIdentical(first, second);
  ExpectBitIdentical(first, third);
  return first;
}

TEST(GraphNetworkTest, PaperConfigHasThreeBlocksTwoLayersWidth32) {
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  EXPECT_EQ(config.num_blocks, 3);
  EXPECT_EQ(config.num_mlp_layers, 2);
  EXPECT_EQ(config.hidden_width, 32);
  EXPECT_EQ(config.latent_size, 32);
  EXPECT_EQ(config.output_activation, Activation::kTanh);
  EXPECT_TRUE(config.residual);
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 1);
  EXPECT_EQ(network.parameters().blocks[0].edge_mlp.weights[0].cols(), 96);
  EXPECT_EQ(network.parameters().blocks[0].node_mlp.weights[0].cols(), 64);
}

TEST(GraphNetworkTest, IdenticalInputsGiveBitIdenticalOutputs) {
  const GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 3);
  ExpectRepeatable(network, MakeChainGraph(700, 14, 5, 4));  // > 2 chunks
}

TEST(GraphNetworkTest, ReusingEncodedEdgesGivesBitIdenticalOutputs) {
  const GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 3);
  Graph graph = MakeChainGraph(50, 14, 5, 4);
  InferenceWorkspace workspace;
  GraphOutputs cold, cached, reference;
  network.Predict(graph, &workspace, &cold);
  // New node inputs, same edges: the cache must give what a full recomputation gives.
  graph.node_features *= 0.5f;
  network.Predict(graph, &workspace, &cached, /*reuse_encoded_edges=*/true);
  InferenceWorkspace fresh_workspace;
  network.Predict(graph, &fresh_workspace, &reference);
  ExpectBitIdentical(cached, reference);
}

TEST(GraphNetworkTest, CacheIsNotUsedForAnotherNetworkOrEdgeCount) {
  const GraphNetwork network_a = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 3);
  const GraphNetwork network_b = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 4);
  const Graph graph = MakeChainGraph(20, 14, 5, 4);
  const Graph longer = MakeChainGraph(21, 14, 5, 5);
  InferenceWorkspace workspace, fresh_b, fresh_longer;
  GraphOutputs ignored, from_cache, reference;
  network_a.Predict(graph, &workspace, &ignored);
  network_b.Predict(graph, &workspace, &from_cache, true);
  network_b.Predict(graph, &fresh_b, &reference);
  ExpectBitIdentical(from_cache, reference);
  network_b.Predict(longer, &workspace, &from_cache, true);
  network_b.Predict(longer, &fresh_longer, &reference);
  ExpectBitIdentical(from_cache, reference);
}

TEST(GraphNetworkTest, BatchedPredictionEqualsPerGraphPrediction) {
  const GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 7);
  std::vector<Graph> graphs;
  graphs.push_back(MakeChainGraph(10, 14, 5, 1));
  graphs.push_back(MakeChainGraph(300, 14, 5, 2));
  graphs.push_back(MakeRandomGraph(37, 90, 14, 5, 3));
  graphs.push_back(MakeChainGraph(2, 14, 5, 4));
  std::vector<const Graph*> pointers;
  for (const Graph& graph : graphs) pointers.push_back(&graph);
  Graph batch;
  GraphBatchIndex index;
  ASSERT_TRUE(BatchGraphs(pointers, &batch, &index, nullptr));
  InferenceWorkspace workspace;
  GraphOutputs batched;
  network.Predict(batch, &workspace, &batched);
  for (int g = 0; g < index.num_graphs(); ++g) {
    GraphOutputs single, extracted;
    network.Predict(graphs[g], &workspace, &single);
    ExtractGraphOutputs(batched, index, g, &extracted);
    EXPECT_LE((single.node - extracted.node).cwiseAbs().maxCoeff(),
              kBatchTolerance * network.normalizer().node_output_norms.maxCoeff())
        << "graph " << g;
    EXPECT_LE((single.edge - extracted.edge).cwiseAbs().maxCoeff(),
              kBatchTolerance * network.normalizer().edge_output_norms.maxCoeff())
        << "graph " << g;
  }
}

TEST(GraphNetworkTest, OutputsAreBoundedByTheRecordedNorms) {
  const GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(3, 2, 2, 3), 9);
  Graph graph = MakeChainGraph(40, 3, 2, 4);
  graph.node_features *= 100.0f;  // saturate the tanh
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LE(outputs.node.row(i).cwiseAbs().maxCoeff(),
              static_cast<float>(network.normalizer().node_output_norms(i)));
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(outputs.edge.row(i).cwiseAbs().maxCoeff(),
              static_cast<float>(network.normalizer().edge_output_norms(i)));
  }
}

struct ConfigCase {
  const char* name;
  Aggregation aggregation;
  bool residual;
  int num_mlp_layers;
  int num_blocks;
  Activation hidden;
  Activation latent;
  int node_outputs;
  int edge_outputs;
  int max_num_levels = 0;  // multilevel cases: > 0
  int num_level_blocks = 1;
  friend void PrintTo(const ConfigCase& c, std::ostream* os) { *os << c.name; }
};

class InferenceAgreesWithTrainingPass : public ::testing::TestWithParam<ConfigCase> {};

GraphNetworkConfig MakeCaseConfig(const ConfigCase& c) {
  GraphNetworkConfig config = MakeTinyConfig(3, 2, c.node_outputs, c.edge_outputs);
  config.latent_size = 8;
  config.hidden_width = 12;
  config.aggregation = c.aggregation;
  config.residual = c.residual;
  config.num_mlp_layers = c.num_mlp_layers;
  config.num_blocks = c.num_blocks;
  config.hidden_activation = c.hidden;
  config.latent_activation = c.latent;
  config.max_num_levels = c.max_num_levels;
  config.num_level_blocks = c.num_level_blocks;
  return config;
}

// Every option, with widths that are not a multiple of the SIMD width (partial vectors), and
// again at the paper's widths (full vectors) and at widths of more than one panel of rows.
TEST_P(InferenceAgreesWithTrainingPass, FusedKernelsAgreeWithTheReferenceKernels) {
  GraphNetworkConfig config = MakeCaseConfig(GetParam());
  const Graph graph = MakeRandomGraph(300, 700, 3, 2, 12);
  ExpectFusedAgreesWithReference(MakeNetworkWithNorms(config, 11), graph);
  for (const int width : {32, 80}) {
    config.latent_size = width;
    config.hidden_width = width;
    SCOPED_TRACE("width " + std::to_string(width));
    ExpectFusedAgreesWithReference(MakeNetworkWithNorms(config, 11), graph);
  }
}

TEST_P(InferenceAgreesWithTrainingPass, OnARandomGraphLargerThanOneChunk) {
  const GraphNetworkConfig config = MakeCaseConfig(GetParam());
  const GraphNetwork network = MakeNetworkWithNorms(config, 11);
  const Graph graph = MakeRandomGraph(300, 700, 3, 2, 12);
  if (config.is_multilevel()) {
    // The coarse levels must exist for the case to test them.
    GraphHierarchy hierarchy;
    BuildGraphHierarchy(300, graph.senders, graph.receivers,
                        {config.max_num_levels, config.min_coarse_nodes}, &hierarchy);
    ASSERT_GE(hierarchy.depth(), std::min(config.max_num_levels, 3));
  }
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);
  ForwardPass pass;
  RunForwardPass(config, network.parameters().Cast<double>(), network.normalizer(), graph, &pass);
  ASSERT_EQ(outputs.node.rows(), pass.outputs.node.rows());
  ASSERT_EQ(outputs.edge.rows(), pass.outputs.edge.rows());
  for (int i = 0; i < outputs.node.rows(); ++i) {
    EXPECT_LE((outputs.node.row(i).cast<double>() - pass.outputs.node.row(i)).cwiseAbs().maxCoeff(),
              kFloatVersusDoubleTolerance * network.normalizer().node_output_norms(i));
  }
  for (int i = 0; i < outputs.edge.rows(); ++i) {
    EXPECT_LE((outputs.edge.row(i).cast<double>() - pass.outputs.edge.row(i)).cwiseAbs().maxCoeff(),
              kFloatVersusDoubleTolerance * network.normalizer().edge_output_norms(i));
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllOptions, InferenceAgreesWithTrainingPass,
    ::testing::Values(ConfigCase{"SumResidual", Aggregation::kSum, true, 2, 3, Activation::kRelu,
                                 Activation::kIdentity, 2, 3},
                      ConfigCase{"MeanResidual", Aggregation::kMean, true, 2, 2, Activation::kTanh,
                                 Activation::kIdentity, 2, 3},
                      ConfigCase{"SumNoResidual", Aggregation::kSum, false, 2, 2,
                                 Activation::kSigmoid, Activation::kTanh, 2, 3},
                      ConfigCase{"OneLayer", Aggregation::kSum, true, 1, 2, Activation::kRelu,
                                 Activation::kTanh, 2, 3},
                      ConfigCase{"ThreeLayers", Aggregation::kMean, false, 3, 1, Activation::kRelu,
                                 Activation::kIdentity, 2, 3},
                      ConfigCase{"NoBlocks", Aggregation::kSum, true, 2, 0, Activation::kRelu,
                                 Activation::kIdentity, 2, 3},
                      ConfigCase{"NodeOutputsOnly", Aggregation::kSum, true, 2, 2,
                                 Activation::kRelu, Activation::kIdentity, 4, 0},
                      ConfigCase{"EdgeOutputsOnly", Aggregation::kMean, true, 2, 2,
                                 Activation::kRelu, Activation::kIdentity, 0, 1},
                      ConfigCase{"Multilevel", Aggregation::kSum, true, 2, 1, Activation::kRelu,
                                 Activation::kIdentity, 2, 3, 32, 1},
                      ConfigCase{"MultilevelMeanNoResidual", Aggregation::kMean, false, 2, 1,
                                 Activation::kTanh, Activation::kIdentity, 2, 3, 4, 2},
                      ConfigCase{"MultilevelOneLayerNoFineBlocks", Aggregation::kSum, true, 1, 0,
                                 Activation::kSigmoid, Activation::kTanh, 2, 3, 2, 1},
                      ConfigCase{"MultilevelThreeLayersNodeOutputsOnly", Aggregation::kMean,
                                 true, 3, 2, Activation::kRelu, Activation::kIdentity, 4, 0, 3,
                                 1}),
    [](const ::testing::TestParamInfo<ConfigCase>& info) { return info.param.name; });

// The paper's network on a chain of 1000 nodes (the benchmark's graph) and on a random multigraph
// with self-loops and nodes without incoming edges.
TEST(GraphNetworkTest, FusedKernelsAgreeWithTheReferenceKernelsForThePaperNetwork) {
  const GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 21);
  ExpectFusedAgreesWithReference(network, MakeChainGraph(1000, 14, 5, 22));
  ExpectFusedAgreesWithReference(network, MakeRandomGraph(400, 1100, 14, 5, 23));
}

// The shipped rod model (models/bending.json: its trained weights and normaliser, two log10 edge
// features) on a rod-sized chain: the fused kernels give the reference kernels' guess, and both the
// double training pass's.
TEST(GraphNetworkTest, ShippedModelGivesTheSameGuessWithFusedAndReferenceKernels) {
  std::optional<GraphNetwork> network;
  std::string error;
  ASSERT_TRUE(LoadModel(SourceDir() + "/models/bending.json", &network, &error)) << error;
  const GraphNetworkConfig& config = network->config();
  Graph graph = MakeChainGraph(41, config.node_input_size, config.edge_input_size, 24);
  for (size_t f = 0; f < network->normalizer().edge_inputs.size(); ++f) {
    if (!network->normalizer().edge_inputs[f].log10) continue;
    const auto row = graph.edge_features.row(static_cast<Eigen::Index>(f));
    graph.edge_features.row(static_cast<Eigen::Index>(f)) =
        (row.array() * 2.0f + 4.0f).exp().matrix();  // positive, e^2..e^6
  }
  ASSERT_TRUE(ValidateGraph(*network, graph, &error)) << error;
  ExpectFusedAgreesWithReference(*network, graph);
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network->Predict(graph, &workspace, &outputs);
  ForwardPass pass;
  RunForwardPass(config, network->parameters().Cast<double>(), network->normalizer(), graph,
                 &pass);
  for (int i = 0; i < outputs.node.rows(); ++i) {
    EXPECT_LE((outputs.node.row(i).cast<double>() - pass.outputs.node.row(i)).cwiseAbs().maxCoeff(),
              kFloatVersusDoubleTolerance * network->normalizer().node_output_norms(i));
  }
  for (int i = 0; i < outputs.edge.rows(); ++i) {
    EXPECT_LE((outputs.edge.row(i).cast<double>() - pass.outputs.edge.row(i)).cwiseAbs().maxCoeff(),
              kFloatVersusDoubleTolerance * network->normalizer().edge_output_norms(i));
  }
}

// The multilevel network on the graphs it is meant for: a chain longer than two chunks (seven
// levels) and a grid, against the double pass, and bit-identical on repeat with a fresh workspace.
TEST(GraphNetworkTest, MultilevelInferenceAgreesWithTrainingPassOnChainAndGrid) {
  GraphNetworkConfig config = GraphNetworkConfig::Paper(3, 2, 2, 3);
  config.num_blocks = 1;
  config.max_num_levels = 32;
  const GraphNetwork network = MakeNetworkWithNorms(config, 13);
  Graph grid = MakeChainGraph(20 * 15, 3, 2, 14);
  grid.senders.clear();
  grid.receivers.clear();
  for (int row = 0; row < 15; ++row) {
    for (int column = 0; column < 20; ++column) {
      const int i = row * 20 + column;
      for (const int neighbour : {column + 1 < 20 ? i + 1 : -1, row + 1 < 15 ? i + 20 : -1}) {
        if (neighbour < 0) continue;
        grid.senders.push_back(i);
        grid.receivers.push_back(neighbour);
      }
    }
  }
  grid.edge_features = Eigen::MatrixXf::Random(2, static_cast<Eigen::Index>(grid.senders.size()));
  for (const Graph& graph : {MakeChainGraph(700, 3, 2, 15), grid}) {
    ExpectFusedAgreesWithReference(network, graph);
    const GraphOutputs outputs = ExpectRepeatable(network, graph);
    ForwardPass pass;
    RunForwardPass(config, network.parameters().Cast<double>(), network.normalizer(), graph,
                   &pass);
    ASSERT_GE(pass.hierarchy.hierarchy().depth(), 5);
    for (int i = 0; i < outputs.node.rows(); ++i) {
      EXPECT_LE(
          (outputs.node.row(i).cast<double>() - pass.outputs.node.row(i)).cwiseAbs().maxCoeff(),
          kFloatVersusDoubleTolerance * network.normalizer().node_output_norms(i));
    }
    for (int i = 0; i < outputs.edge.rows(); ++i) {
      EXPECT_LE(
          (outputs.edge.row(i).cast<double>() - pass.outputs.edge.row(i)).cwiseAbs().maxCoeff(),
          kFloatVersusDoubleTolerance * network.normalizer().edge_output_norms(i));
    }
  }
}

// What the coarse levels are for: a change at one end of a chain reaches the other end, 64 joints
// away, which three GN blocks alone (three joints of reach) cannot do.
TEST(GraphNetworkTest, MultilevelNetworkCarriesInformationAlongTheWholeChain) {
  GraphNetworkConfig config = GraphNetworkConfig::Paper(3, 2, 2, 0);
  GraphNetworkConfig multilevel = config;
  multilevel.num_blocks = 1;
  multilevel.max_num_levels = 32;
  Graph graph = MakeChainGraph(65, 3, 2, 16);
  Graph changed = graph;
  changed.node_features.col(0) *= -1.0f;
  for (const GraphNetworkConfig& c : {config, multilevel}) {
    const GraphNetwork network = MakeNetworkWithNorms(c, 17);
    InferenceWorkspace workspace;
    GraphOutputs before, after;
    network.Predict(graph, &workspace, &before);
    network.Predict(changed, &workspace, &after);
    const float change_at_far_end =
        (before.node.col(64) - after.node.col(64)).cwiseAbs().maxCoeff();
    if (c.is_multilevel()) {
      EXPECT_GT(change_at_far_end, 0.0f);
    } else {
      EXPECT_EQ(change_at_far_end, 0.0f);
    }
  }
}

TEST(GraphNetworkTest, ValidateGraphRejectsWrongFeatureSizeBeforeInference) {
  const GraphNetwork network =
      GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(14, 5, 6, 6), 1);
  const Graph graph = MakeChainGraph(10, 13, 5, 1);
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  outputs.node = Eigen::MatrixXf::Constant(1, 1, 42.0f);
  std::string error;
  EXPECT_FALSE(ValidateGraph(network, graph, &error));
  EXPECT_NE(error.find("expected 14"), std::string::npos) << error;
  EXPECT_FALSE(network.TryPredict(graph, &workspace, &outputs, &error));
  EXPECT_EQ(outputs.node(0, 0), 42.0f);  // untouched
}

TEST(GraphNetworkTest, ValidateGraphRejectsNonPositiveLogScaledFeature) {
  GraphNetwork network = GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(3, 2, 1, 1), 1);
  Normalizer normalizer = network.normalizer();
  normalizer.edge_inputs[1].log10 = true;
  std::string error;
  ASSERT_TRUE(network.SetNormalizer(normalizer, &error)) << error;
  Graph graph = MakeChainGraph(5, 3, 2, 1);
  graph.edge_features.row(1).setConstant(1e5f);
  EXPECT_TRUE(ValidateGraph(network, graph, &error)) << error;
  graph.edge_features(1, 2) = 0.0f;
  EXPECT_FALSE(ValidateGraph(network, graph, &error));
  EXPECT_NE(error.find("log10"), std::string::npos) << error;
}

TEST(GraphNetworkTest, CreateBuildsANetworkFromPiecesThatFit) {
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  const GraphNetworkParameters<float> parameters = InitializeParameters(config, 1).Cast<float>();
  std::optional<GraphNetwork> network;
  std::string error;
  ASSERT_TRUE(GraphNetwork::Create(config, parameters, Normalizer::Identity(14, 5, 6, 6), &network,
                                   &error))
      << error;
  ASSERT_TRUE(network.has_value());
  EXPECT_EQ(network->config(), config);
  EXPECT_EQ(network->metadata(), nlohmann::json::object());
  // The same weights as CreateRandom with the same seed, hence the same predictions.
  ExpectSameNetwork(*network, GraphNetwork::CreateRandom(config, 1));
}

TEST(GraphNetworkTest, CreateRejectsParametersOfTheWrongShapeAndLeavesTheOutputAlone) {
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  GraphNetworkParameters<float> parameters = InitializeParameters(config, 1).Cast<float>();
  parameters.blocks[1].node_mlp.weights[0].resize(32, 63);
  const Normalizer normalizer = Normalizer::Identity(14, 5, 6, 6);
  const GraphNetwork previous = MakeNetworkWithNorms(MakeTinyConfig(3, 2, 1, 1), 5);
  std::optional<GraphNetwork> network = previous;
  std::string error;
  EXPECT_FALSE(GraphNetwork::Create(config, parameters, normalizer, &network, &error));
  EXPECT_NE(error.find("GraphNetwork: weights.blocks[1].node_mlp[0].weight: expected shape "
                       "32x64, found 32x63"),
            std::string::npos)
      << error;
  ASSERT_TRUE(network.has_value());
  ExpectSameNetwork(*network, previous);
  // An invalid architecture and a normaliser of the wrong size are named the same way.
  GraphNetworkConfig bad_config = config;
  bad_config.num_mlp_layers = 0;
  EXPECT_FALSE(GraphNetwork::Create(bad_config, parameters, normalizer, &network, &error));
  EXPECT_NE(error.find("architecture.num_mlp_layers = 0 outside the allowed range"),
            std::string::npos)
      << error;
  ExpectSameNetwork(*network, previous);
  std::optional<GraphNetwork> empty;
  EXPECT_FALSE(GraphNetwork::Create(config, InitializeParameters(config, 1).Cast<float>(),
                                    Normalizer::Identity(14, 4, 6, 6), &empty, &error));
  EXPECT_NE(error.find("normalizer.edge_inputs: expected 5 entries, found 4"), std::string::npos)
      << error;
  EXPECT_FALSE(empty.has_value());
}

TEST(GraphNetworkTest, SetParametersRejectsMismatchesAndKeepsTheNetwork) {
  GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 3);
  const GraphNetwork before = network;
  GraphNetworkParameters<float> parameters = network.parameters();
  parameters.node_decoder.biases[1].resize(5);
  std::string error;
  EXPECT_FALSE(network.SetParameters(parameters, &error));
  EXPECT_NE(error.find("GraphNetwork::SetParameters: weights.node_decoder[1].bias: expected "
                       "shape 6, found 5"),
            std::string::npos)
      << error;
  ExpectSameNetwork(network, before);
  parameters = network.parameters();
  parameters.edge_encoder.weights[0](2, 3) = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(network.SetParameters(parameters, &error));
  EXPECT_NE(error.find("weights.edge_encoder[0].weight: contains a non-finite value"),
            std::string::npos)
      << error;
  ExpectSameNetwork(network, before);
  // Accepted weights replace the old ones.
  parameters = network.parameters();
  parameters.node_encoder.biases[0].setConstant(0.25f);
  ASSERT_TRUE(network.SetParameters(parameters, &error)) << error;
  EXPECT_EQ(network.parameters().node_encoder.biases[0], parameters.node_encoder.biases[0]);
}

TEST(GraphNetworkTest, SetNormalizerRejectsMismatchesAndKeepsTheNetwork) {
  GraphNetwork network = MakeNetworkWithNorms(GraphNetworkConfig::Paper(14, 5, 6, 6), 3);
  const GraphNetwork before = network;
  Normalizer normalizer = network.normalizer();
  normalizer.node_output_norms(4) = 0.0;
  std::string error;
  EXPECT_FALSE(network.SetNormalizer(normalizer, &error));
  EXPECT_NE(error.find("GraphNetwork::SetNormalizer: normalizer.node_output_norms[4] = 0 "
                       "(expected finite and > 0)"),
            std::string::npos)
      << error;
  ExpectSameNetwork(network, before);
  normalizer = network.normalizer();
  normalizer.node_inputs.pop_back();
  EXPECT_FALSE(network.SetNormalizer(normalizer, &error));
  EXPECT_NE(error.find("normalizer.node_inputs: expected 14 entries, found 13"),
            std::string::npos)
      << error;
  ExpectSameNetwork(network, before);
}

TEST(GraphNetworkDeathTest, CreateRandomOnAnInvalidConfigIsABugThatAborts) {
  GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  config.latent_size = 0;
  EXPECT_DEATH(GraphNetwork::CreateRandom(config, 1),
               "graph_network.cc:[0-9]+: check failed: .*architecture.latent_size = 0");
}

TEST(GraphNetworkTest, FlopCountOfThePaperArchitecture) {
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  // Per node: encoder 2(14*32 + 32*32), 3 node MLPs 2(64*32 + 32*32), decoder 2(32*32 + 32*6).
  // Per edge: encoder 2(5*32 + 32*32), 3 edge MLPs 2(96*32 + 32*32), decoder 2(32*32 + 32*6).
  const int64_t per_node =
      2 * (14 * 32 + 32 * 32) + 3 * 2 * (64 * 32 + 32 * 32) + 2 * (32 * 32 + 32 * 6);
  const int64_t per_edge =
      2 * (5 * 32 + 32 * 32) + 3 * 2 * (96 * 32 + 32 * 32) + 2 * (32 * 32 + 32 * 6);
  EXPECT_EQ(CountInferenceFlops(config, 10, 9), 10 * per_node + 9 * per_edge);
}

}  // namespace
}  // namespace gnn
