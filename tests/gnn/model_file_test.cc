// Tests of the JSON model file: bit-identical round trip, and clear errors for malformed files
// (missing keys, wrong shapes, NaN weights, truncated text, wrong version or names).
#include "gnn/model_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "test_graphs.h"

namespace gnn {
namespace {

using nlohmann::json;
using testing::MakeChainGraph;

GraphNetwork MakeModel() {
  GraphNetwork network = GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(14, 5, 6, 6), 100);
  Normalizer normalizer = network.normalizer();
  normalizer.edge_inputs[3] = {true, 5.0, 0.6};  // a log10-scaled modulus
  normalizer.node_inputs[0] = {false, 0.123456789012345, 3.3};
  normalizer.node_output_norms.setLinSpaced(6, 1e-4, 3e-2);
  normalizer.edge_output_norms.setLinSpaced(6, 1e-7, 1e-3);
  network.SetNormalizer(normalizer);
  *network.mutable_metadata() = {
      {"data", "bending rods, 256 samples"}, {"command", "rodsim train --seed 7"}, {"seed", 7}};
  return network;
}

Graph MakeModelGraph() {
  Graph graph = MakeChainGraph(30, 14, 5, 101);
  for (int j = 0; j < graph.num_edges(); ++j) {
    graph.edge_features(3, j) = std::pow(10.0f, 5.0f + 2.0f * graph.edge_features(3, j));
  }
  return graph;
}

std::string ErrorOf(const json& model) {
  try {
    ModelFromJson(model, "test.json");
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "";
}

void ExpectErrorContains(const json& model, const std::string& expected) {
  const std::string error = ErrorOf(model);
  EXPECT_NE(error.find(expected), std::string::npos)
      << "error \"" << error << "\" does not contain \"" << expected << "\"";
}

TEST(ModelFileTest, SaveAndLoadGiveBitIdenticalPredictions) {
  const GraphNetwork network = MakeModel();
  const std::string path =
      (std::filesystem::temp_directory_path() / "gnn_model_file_test.json").string();
  SaveModel(network, path);
  const GraphNetwork loaded = LoadModel(path);
  std::filesystem::remove(path);
  EXPECT_EQ(loaded.config(), network.config());
  EXPECT_EQ(loaded.normalizer(), network.normalizer());
  EXPECT_EQ(loaded.metadata(), network.metadata());
  const Graph graph = MakeModelGraph();
  InferenceWorkspace workspace;
  GraphOutputs before, after;
  network.Predict(graph, &workspace, &before);
  loaded.Predict(graph, &workspace, &after);
  ASSERT_EQ(before.node.size(), after.node.size());
  ASSERT_EQ(before.edge.size(), after.edge.size());
  EXPECT_EQ(0, std::memcmp(before.node.data(), after.node.data(), 4 * before.node.size()));
  EXPECT_EQ(0, std::memcmp(before.edge.data(), after.edge.data(), 4 * before.edge.size()));
  Eigen::VectorXd weights_before, weights_after;
  network.parameters().ToFlat(&weights_before);
  loaded.parameters().ToFlat(&weights_after);
  EXPECT_EQ(weights_before, weights_after);
}

TEST(ModelFileTest, DocumentHasEveryTopLevelKey) {
  const json model = ModelToJson(MakeModel());
  for (const char* key :
       {"format", "format_version", "architecture", "normalizer", "weights", "metadata"}) {
    EXPECT_TRUE(model.contains(key)) << key;
  }
  EXPECT_EQ(model["format_version"], kModelFormatVersion);
  EXPECT_EQ(model["weights"]["blocks"][2]["edge_mlp"][0]["weight"].size(), 32u);
  EXPECT_EQ(model["weights"]["blocks"][2]["edge_mlp"][0]["weight"][0].size(), 96u);
}

TEST(ModelFileTest, MissingKeyIsNamed) {
  json model = ModelToJson(MakeModel());
  model["architecture"].erase("num_blocks");
  ExpectErrorContains(model, "test.json: architecture.num_blocks: missing key");
  model = ModelToJson(MakeModel());
  model["weights"]["blocks"][1].erase("node_mlp");
  ExpectErrorContains(model, "weights.blocks[1].node_mlp: missing key");
  model = ModelToJson(MakeModel());
  model.erase("normalizer");
  ExpectErrorContains(model, "normalizer: missing key");
}

TEST(ModelFileTest, WrongShapeNamesKeyExpectedAndFound) {
  json model = ModelToJson(MakeModel());
  for (json& row : model["weights"]["blocks"][0]["edge_mlp"][0]["weight"])
    row.erase(row.size() - 1);
  ExpectErrorContains(model,
                      "weights.blocks[0].edge_mlp[0].weight: expected shape 32x96, found 32x95");
  model = ModelToJson(MakeModel());
  model["weights"]["node_decoder"][1]["bias"].push_back(0.0);
  ExpectErrorContains(model, "weights.node_decoder[1].bias: expected shape 6, found 7");
  model = ModelToJson(MakeModel());
  model["normalizer"]["edge_inputs"].erase(0);
  ExpectErrorContains(model, "normalizer.edge_inputs: expected 5 entries, found 4");
  model = ModelToJson(MakeModel());
  model["weights"]["node_encoder"][0]["weight"][3].push_back(1.0);  // a ragged row
  ExpectErrorContains(model, "weights.node_encoder[0].weight[3]: expected a row of 14 numbers");
}

TEST(ModelFileTest, ArchitectureAndWeightsMustAgree) {
  json model = ModelToJson(MakeModel());
  model["architecture"]["num_blocks"] = 2;
  ExpectErrorContains(model, "weights.blocks: expected an array of 2 blocks");
  model = ModelToJson(MakeModel());
  model["architecture"]["latent_size"] = 0;
  ExpectErrorContains(model, "architecture.latent_size = 0 outside the allowed range");
}

TEST(ModelFileTest, NanAndOverflowingWeightsAreRejected) {
  // nlohmann-json writes NaN and infinity as null: go through the text as a file would.
  json model = ModelToJson(MakeModel());
  model["weights"]["blocks"][2]["node_mlp"][1]["weight"][4][7] = std::nan("");
  ExpectErrorContains(json::parse(model.dump()),
                      "weights.blocks[2].node_mlp[1].weight[4][7]: expected a finite number, "
                      "found null");
  ExpectErrorContains(model, "weights.blocks[2].node_mlp[1].weight[4][7]: expected a finite");
  model = ModelToJson(MakeModel());
  model["weights"]["edge_encoder"][0]["bias"][0] = 1e300;
  ExpectErrorContains(model, "weights.edge_encoder[0].bias[0]: value 1e+300 overflows float32");
  model = ModelToJson(MakeModel());
  model["normalizer"]["node_inputs"][2]["std"] = 0.0;
  ExpectErrorContains(model, "normalizer.node_inputs[2].std: expected > 0");
  model = ModelToJson(MakeModel());
  model["normalizer"]["edge_output_norms"][5] = -1.0;
  ExpectErrorContains(model, "normalizer.edge_output_norms[5] = -1");
}

TEST(ModelFileTest, TruncatedFileIsReportedAsInvalidJson) {
  const std::string text = ModelToJson(MakeModel()).dump();
  try {
    ParseModel(text.substr(0, text.size() / 2), "cut.json");
    FAIL() << "expected ModelFileError";
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("cut.json: not valid JSON"), std::string::npos)
        << e.what();
  }
}

TEST(ModelFileTest, WrongFormatVersionAndNamesAreRejected) {
  json model = ModelToJson(MakeModel());
  model["format_version"] = 2;
  ExpectErrorContains(model, "format_version: expected 1, found 2");
  model = ModelToJson(MakeModel());
  model["format"] = "something-else";
  ExpectErrorContains(model, "format: expected \"warmstart-gnn-model\"");
  model = ModelToJson(MakeModel());
  model["architecture"]["hidden_activation"] = "gelu";
  ExpectErrorContains(model, "architecture.hidden_activation: unknown activation \"gelu\"");
  model = ModelToJson(MakeModel());
  model["architecture"]["aggregation"] = "max";
  ExpectErrorContains(model, "architecture.aggregation: unknown aggregation \"max\"");
  model = ModelToJson(MakeModel());
  model["architecture"]["residual"] = "yes";
  ExpectErrorContains(model, "architecture.residual: expected true or false");
  ExpectErrorContains(json::array(), "<root>: expected a JSON object");
}

TEST(ModelFileTest, MissingFileIsReportedAndTryLoadDoesNotThrow) {
  std::optional<GraphNetwork> network;
  std::string error;
  EXPECT_FALSE(TryLoadModel("/nonexistent/model.json", &network, &error));
  EXPECT_FALSE(network.has_value());
  EXPECT_NE(error.find("/nonexistent/model.json: cannot open"), std::string::npos) << error;
}

TEST(ModelFileTest, LoadedModelRejectsAGraphItDoesNotMatch) {
  const GraphNetwork network = ParseModel(ModelToJson(MakeModel()).dump());
  Graph graph = MakeModelGraph();
  std::string error;
  EXPECT_TRUE(ValidateGraph(network, graph, &error)) << error;
  graph.edge_features.conservativeResize(4, Eigen::NoChange);
  EXPECT_FALSE(ValidateGraph(network, graph, &error));
  EXPECT_NE(error.find("graph.edge_features: expected 5 rows (features), found 4"),
            std::string::npos)
      << error;
}

}  // namespace
}  // namespace gnn
