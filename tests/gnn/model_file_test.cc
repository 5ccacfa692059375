// Tests of the JSON model file: bit-identical round trip, and clear errors for malformed files
// (missing keys, wrong shapes, NaN weights, truncated text, wrong version or names) and files that
// cannot be read or written, each returned as false with a message and the output untouched.
#include "gnn/model_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>

#include "expect_same_network.h"
#include "test_graphs.h"

namespace gnn {
namespace {

using nlohmann::json;
using testing::ExpectSameNetwork;
using testing::MakeChainGraph;

GraphNetwork MakeModel() {
  GraphNetwork network = GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(14, 5, 6, 6), 100);
  Normalizer normalizer = network.normalizer();
  normalizer.edge_inputs[3] = {true, 5.0, 0.6};  // a log10-scaled modulus
  normalizer.node_inputs[0] = {false, 0.123456789012345, 3.3};
  normalizer.node_output_norms.setLinSpaced(6, 1e-4, 3e-2);
  normalizer.edge_output_norms.setLinSpaced(6, 1e-7, 1e-3);
  std::string error;
  EXPECT_TRUE(network.SetNormalizer(normalizer, &error)) << error;
  *network.mutable_metadata() = {
      {"data", "bending rods, 256 samples"}, {"command", "rodsim train --seed 7"}, {"seed", 7},
      {"note", "E in N/m\xc2\xb2 \xf0\x9f\x98\x80"}};  // UTF-8 with 2- and 4-byte characters
  return network;
}

Graph MakeModelGraph() {
  Graph graph = MakeChainGraph(30, 14, 5, 101);
  for (int j = 0; j < graph.num_edges(); ++j) {
    graph.edge_features(3, j) = std::pow(10.0f, 5.0f + 2.0f * graph.edge_features(3, j));
  }
  return graph;
}

// A multilevel network (version 2) with the same normaliser and metadata.
GraphNetwork MakeMultilevelModel() {
  const GraphNetwork single_level = MakeModel();
  GraphNetworkConfig config = single_level.config();
  config.num_blocks = 1;
  config.max_num_levels = 5;
  config.min_coarse_nodes = 3;
  config.num_level_blocks = 2;
  GraphNetwork network = GraphNetwork::CreateRandom(config, 102);
  std::string error;
  EXPECT_TRUE(network.SetNormalizer(single_level.normalizer(), &error)) << error;
  *network.mutable_metadata() = single_level.metadata();
  return network;
}

// What a failed load must leave in its output: a different, recognisable network.
GraphNetwork MakeOtherModel() {
  GraphNetwork network = GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(3, 2, 1, 1), 7);
  *network.mutable_metadata() = {{"previous", true}};
  return network;
}

// ModelFromJson must reject `model` with a message containing `expected` and leave the network
// it was given in place.
void ExpectErrorContains(const json& model, const std::string& expected) {
  const GraphNetwork previous = MakeOtherModel();
  std::optional<GraphNetwork> network = previous;
  std::string error;
  EXPECT_FALSE(ModelFromJson(model, "test.json", &network, &error));
  EXPECT_NE(error.find(expected), std::string::npos)
      << "error \"" << error << "\" does not contain \"" << expected << "\"";
  ASSERT_TRUE(network.has_value());
  ExpectSameNetwork(*network, previous);
}

TEST(ModelFileTest, SaveAndLoadGiveBitIdenticalPredictions) {
  const GraphNetwork network = MakeModel();
  const std::string path =
      (std::filesystem::temp_directory_path() / "gnn_model_file_test.json").string();
  std::string error;
  ASSERT_TRUE(SaveModel(network, path, &error)) << error;
  std::optional<GraphNetwork> loaded_network = MakeOtherModel();
  ASSERT_TRUE(LoadModel(path, &loaded_network, &error)) << error;
  std::filesystem::remove(path);
  ASSERT_TRUE(loaded_network.has_value());
  const GraphNetwork& loaded = *loaded_network;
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
  // A single-level network keeps the version-1 document (older readers load it).
  EXPECT_EQ(model["format_version"], kSingleLevelModelFormatVersion);
  EXPECT_FALSE(model["architecture"].contains("max_num_levels"));
  EXPECT_FALSE(model["weights"].contains("prolongation"));
  EXPECT_EQ(model["weights"]["blocks"][2]["edge_mlp"][0]["weight"].size(), 32u);
  EXPECT_EQ(model["weights"]["blocks"][2]["edge_mlp"][0]["weight"][0].size(), 96u);
}

TEST(ModelFileTest, MultilevelModelIsVersionTwoAndRoundTripsBitIdentically) {
  const GraphNetwork network = MakeMultilevelModel();
  const json model = ModelToJson(network);
  EXPECT_EQ(model["format_version"], kModelFormatVersion);
  EXPECT_EQ(model["architecture"]["max_num_levels"], 5);
  EXPECT_EQ(model["architecture"]["min_coarse_nodes"], 3);
  EXPECT_EQ(model["architecture"]["num_level_blocks"], 2);
  EXPECT_EQ(model["weights"]["coarse_blocks"].size(), 2u);
  EXPECT_EQ(model["weights"]["up_blocks"].size(), 2u);
  EXPECT_EQ(model["weights"]["prolongation"][0]["weight"][0].size(), 64u);  // [V; V_parent]
  // Through the text, as a file: the exact floats survive ParseModel.
  std::optional<GraphNetwork> loaded = MakeOtherModel();
  std::string error;
  ASSERT_TRUE(ParseModel(model.dump(1), "multilevel.json", &loaded, &error)) << error;
  ASSERT_TRUE(loaded.has_value());
  ExpectSameNetwork(*loaded, network);
  // Predictions on a graph with several coarse levels too (ExpectSameNetwork's has 20 nodes).
  const Graph graph = MakeChainGraph(500, 14, 5, 103);
  InferenceWorkspace workspace;
  GraphOutputs before, after;
  network.Predict(graph, &workspace, &before);
  loaded->Predict(graph, &workspace, &after);
  testing::ExpectBitIdentical(before, after);
}

TEST(ModelFileTest, BadMultilevelKeysAreNamedWithTheAllowedRange) {
  const json good = ModelToJson(MakeMultilevelModel());
  json model = good;
  model["architecture"].erase("num_level_blocks");
  ExpectErrorContains(model, "test.json: architecture.num_level_blocks: missing key");
  model = good;
  model["architecture"]["max_num_levels"] = 40;
  ExpectErrorContains(
      model, "test.json: architecture.max_num_levels = 40 outside the allowed range [0, 32]");
  model = good;
  model["architecture"]["min_coarse_nodes"] = 0;
  ExpectErrorContains(model, "architecture.min_coarse_nodes = 0 outside the allowed range [1, ");
  model = good;
  model["architecture"]["num_level_blocks"] = 1;
  ExpectErrorContains(model,
                      "weights.coarse_blocks: expected an array of 1 blocks "
                      "(architecture.num_level_blocks), found an array of 2 entries");
  model = good;
  model["weights"].erase("prolongation");
  ExpectErrorContains(model, "test.json: weights.prolongation: missing key");
  model = good;
  for (json& row : model["weights"]["up_blocks"][1]["node_mlp"][0]["weight"]) row.push_back(0.0);
  ExpectErrorContains(model,
                      "weights.up_blocks[1].node_mlp[0].weight: expected shape 32x64, found 32x65");
  model = good;
  model["weights"]["coarse_blocks"][0]["edge_mlp"][1]["bias"][2] = "x";
  ExpectErrorContains(
      model, "weights.coarse_blocks[0].edge_mlp[1].bias[2]: expected a number, found \"x\"");
  // A version-1 document is single-level whatever extra keys it holds.
  model = good;
  model["format_version"] = 1;
  std::optional<GraphNetwork> loaded;
  std::string error;
  ASSERT_TRUE(ModelFromJson(model, "test.json", &loaded, &error)) << error;
  EXPECT_FALSE(loaded->config().is_multilevel());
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
  // Beyond int64 nlohmann-json stores the number unsigned; it must not wrap to -1.
  model = ModelToJson(MakeModel());
  model["architecture"]["num_blocks"] = std::numeric_limits<uint64_t>::max();
  ExpectErrorContains(model,
                      "architecture.num_blocks: integer out of range: 18446744073709551615");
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
  const GraphNetwork previous = MakeOtherModel();
  std::optional<GraphNetwork> network = previous;
  std::string error;
  EXPECT_FALSE(ParseModel(text.substr(0, text.size() / 2), "cut.json", &network, &error));
  // The parser's own message (position and what it expected) follows the source.
  EXPECT_NE(error.find("cut.json: not valid JSON (truncated or corrupted file?): "
                       "[json.exception.parse_error.101] parse error at line 1, column "),
            std::string::npos)
      << error;
  ASSERT_TRUE(network.has_value());
  ExpectSameNetwork(*network, previous);
  EXPECT_FALSE(ParseModel(text + " trailing", "long.json", &network, &error));
  EXPECT_NE(error.find("long.json: not valid JSON"), std::string::npos) << error;
  EXPECT_NE(error.find("expected end of input"), std::string::npos) << error;
  ExpectSameNetwork(*network, previous);
}

TEST(ModelFileTest, NumberBeyondTheDoubleRangeIsReportedAsInvalidJson) {
  // nlohmann-json reports this one as out_of_range, not as a parse error.
  std::string text = ModelToJson(MakeModel()).dump();
  text.replace(text.find("\"std\":") + 6, 0, "1e999,\"_\":");
  const GraphNetwork previous = MakeOtherModel();
  std::optional<GraphNetwork> network = previous;
  std::string error;
  EXPECT_FALSE(ParseModel(text, "big.json", &network, &error));
  EXPECT_NE(error.find("big.json: not valid JSON (truncated or corrupted file?): "
                       "[json.exception.out_of_range.406] number overflow parsing '1e999'"),
            std::string::npos)
      << error;
  ExpectSameNetwork(*network, previous);
}

TEST(ModelFileTest, WrongFormatVersionAndNamesAreRejected) {
  json model = ModelToJson(MakeModel());
  model["format_version"] = 3;
  ExpectErrorContains(model, "format_version: expected 1 or 2, found 3");
  // Version 2 requires the multilevel keys a version-1 document does not have.
  model = ModelToJson(MakeModel());
  model["format_version"] = 2;
  ExpectErrorContains(model, "test.json: architecture.max_num_levels: missing key");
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

TEST(ModelFileTest, MissingFileIsReportedAndTheOutputIsUntouched) {
  std::optional<GraphNetwork> network;
  std::string error;
  EXPECT_FALSE(LoadModel("/nonexistent/model.json", &network, &error));
  EXPECT_FALSE(network.has_value());
  EXPECT_NE(error.find("/nonexistent/model.json: cannot open the file for reading"),
            std::string::npos)
      << error;
  const GraphNetwork previous = MakeOtherModel();
  network = previous;
  EXPECT_FALSE(LoadModel("/nonexistent/model.json", &network, &error));
  ASSERT_TRUE(network.has_value());
  ExpectSameNetwork(*network, previous);
}

TEST(ModelFileTest, UnwritableFileIsReported) {
  std::string error;
  EXPECT_FALSE(SaveModel(MakeModel(), "/nonexistent/model.json", &error));
  EXPECT_NE(error.find("/nonexistent/model.json: cannot open the file for writing"),
            std::string::npos)
      << error;
}

TEST(ModelFileTest, MetadataTheLoaderWouldRejectIsNotWrittenAndTheFileIsKept) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "gnn_model_file_test_metadata.json").string();
  const GraphNetwork saved = MakeModel();
  std::string error;
  ASSERT_TRUE(SaveModel(saved, path, &error)) << error;
  GraphNetwork network = MakeModel();
  (*network.mutable_metadata())["command"] = "rodsim train --out \xff.json";  // not UTF-8
  EXPECT_FALSE(SaveModel(network, path, &error));
  EXPECT_NE(error.find(path + ": metadata.command: invalid UTF-8 in a string"), std::string::npos)
      << error;
  *network.mutable_metadata() = {{"runs", {"ok", "\xe2\x82"}}};  // a truncated 3-byte sequence
  EXPECT_FALSE(SaveModel(network, path, &error));
  EXPECT_NE(error.find(path + ": metadata.runs[1]: invalid UTF-8 in a string"), std::string::npos)
      << error;
  *network.mutable_metadata() = {{"\xed\xa0\x80", 1}};  // an encoded surrogate as a key
  EXPECT_FALSE(SaveModel(network, path, &error));
  EXPECT_NE(error.find(path + ": metadata: invalid UTF-8 in a key"), std::string::npos) << error;
  *network.mutable_metadata() = json::array({1, 2});
  EXPECT_FALSE(SaveModel(network, path, &error));
  EXPECT_NE(error.find(path + ": metadata: expected an object, found an array of 2 entries"),
            std::string::npos)
      << error;
  // The file still holds the model saved first.
  std::optional<GraphNetwork> loaded;
  ASSERT_TRUE(LoadModel(path, &loaded, &error)) << error;
  std::filesystem::remove(path);
  ExpectSameNetwork(*loaded, saved);
}

TEST(ModelFileTest, LoadedModelRejectsAGraphItDoesNotMatch) {
  std::optional<GraphNetwork> parsed;
  std::string error;
  ASSERT_TRUE(ParseModel(ModelToJson(MakeModel()).dump(), "model", &parsed, &error)) << error;
  const GraphNetwork& network = *parsed;
  Graph graph = MakeModelGraph();
  EXPECT_TRUE(ValidateGraph(network, graph, &error)) << error;
  graph.edge_features.conservativeResize(4, Eigen::NoChange);
  EXPECT_FALSE(ValidateGraph(network, graph, &error));
  EXPECT_NE(error.find("graph.edge_features: expected 5 rows (features), found 4"),
            std::string::npos)
      << error;
}

}  // namespace
}  // namespace gnn
