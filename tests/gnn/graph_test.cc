// Tests of graph batching and structural validation.
#include "gnn/graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_graphs.h"

namespace gnn {
namespace {

using testing::MakeChainGraph;
using testing::MakeRandomGraph;

TEST(GraphTest, BatchGraphsConcatenatesFeaturesAndShiftsIndices) {
  const Graph a = MakeChainGraph(4, 3, 2, 1);
  const Graph b = MakeRandomGraph(5, 7, 3, 2, 2);
  Graph batch;
  GraphBatchIndex index;
  std::string error;
  ASSERT_TRUE(BatchGraphs({&a, &b}, &batch, &index, &error)) << error;
  EXPECT_EQ(batch.num_nodes(), 9);
  EXPECT_EQ(batch.num_edges(), 10);
  EXPECT_EQ(index.node_offsets, (std::vector<int>{0, 4, 9}));
  EXPECT_EQ(index.edge_offsets, (std::vector<int>{0, 3, 10}));
  EXPECT_EQ(batch.node_features.middleCols(4, 5), b.node_features);
  EXPECT_EQ(batch.edge_features.leftCols(3), a.edge_features);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(batch.senders[3 + j], b.senders[j] + 4);
    EXPECT_EQ(batch.receivers[3 + j], b.receivers[j] + 4);
  }
  EXPECT_TRUE(ValidateGraphStructure(batch, 3, 2, &error)) << error;
}

TEST(GraphTest, BatchGraphsRejectsDifferentFeatureSizes) {
  const Graph a = MakeChainGraph(4, 3, 2, 1);
  const Graph b = MakeChainGraph(4, 2, 2, 1);
  Graph batch;
  GraphBatchIndex index;
  std::string error;
  EXPECT_FALSE(BatchGraphs({&a, &b}, &batch, &index, &error));
  EXPECT_NE(error.find("graph 1"), std::string::npos) << error;
  EXPECT_EQ(batch.num_nodes(), 0);
}

TEST(GraphTest, ExtractGraphOutputsReturnsEachGraphsColumns) {
  GraphOutputs outputs;
  outputs.node = Eigen::MatrixXf::Random(2, 9);
  outputs.edge = Eigen::MatrixXf::Random(1, 10);
  GraphBatchIndex index{{0, 4, 9}, {0, 3, 10}};
  GraphOutputs second;
  ExtractGraphOutputs(outputs, index, 1, &second);
  EXPECT_EQ(second.node, outputs.node.rightCols(5));
  EXPECT_EQ(second.edge, outputs.edge.rightCols(7));
}

TEST(GraphTest, ValidationNamesWrongFeatureSizeWithExpectedAndFound) {
  const Graph graph = MakeChainGraph(4, 3, 2, 1);
  std::string error;
  EXPECT_FALSE(ValidateGraphStructure(graph, 14, 2, &error));
  EXPECT_NE(error.find("expected 14"), std::string::npos) << error;
  EXPECT_NE(error.find("found 3"), std::string::npos) << error;
}

TEST(GraphTest, ValidationRejectsOutOfRangeIndicesAndMissingReceivers) {
  Graph graph = MakeChainGraph(4, 3, 2, 1);
  std::string error;
  graph.receivers[1] = 4;
  EXPECT_FALSE(ValidateGraphStructure(graph, 3, 2, &error));
  EXPECT_NE(error.find("edge 1"), std::string::npos) << error;
  graph.receivers.pop_back();
  EXPECT_FALSE(ValidateGraphStructure(graph, 3, 2, &error));
  EXPECT_NE(error.find("senders/receivers"), std::string::npos) << error;
}

TEST(GraphTest, ValidationRejectsNonFiniteFeatures) {
  Graph graph = MakeChainGraph(4, 3, 2, 1);
  graph.edge_features(1, 2) = std::numeric_limits<float>::quiet_NaN();
  std::string error;
  EXPECT_FALSE(ValidateGraphStructure(graph, 3, 2, &error));
  EXPECT_NE(error.find("edge_features"), std::string::npos) << error;
}

}  // namespace
}  // namespace gnn
