// Assertions the gnn tests share: two networks or two outputs are the same, bit for bit.
#ifndef GNN_TESTS_EXPECT_SAME_NETWORK_H_
#define GNN_TESTS_EXPECT_SAME_NETWORK_H_

#include <gtest/gtest.h>

#include <cstring>

#include "gnn/graph_network.h"
#include "test_graphs.h"

namespace gnn::testing {

inline void ExpectBitIdentical(const GraphOutputs& a, const GraphOutputs& b) {
  ASSERT_EQ(a.node.rows(), b.node.rows());
  ASSERT_EQ(a.node.cols(), b.node.cols());
  ASSERT_EQ(a.edge.rows(), b.edge.rows());
  ASSERT_EQ(a.edge.cols(), b.edge.cols());
  EXPECT_EQ(0, std::memcmp(a.node.data(), b.node.data(), sizeof(float) * a.node.size()));
  EXPECT_EQ(0, std::memcmp(a.edge.data(), b.edge.data(), sizeof(float) * a.edge.size()));
}

/// Same architecture, normaliser, metadata and weights, and bit-identical predictions.
inline void ExpectSameNetwork(const GraphNetwork& actual, const GraphNetwork& expected) {
  ASSERT_EQ(actual.config(), expected.config());
  EXPECT_EQ(actual.normalizer(), expected.normalizer());
  EXPECT_EQ(actual.metadata(), expected.metadata());
  Eigen::VectorXd actual_weights, expected_weights;
  actual.parameters().ToFlat(&actual_weights);
  expected.parameters().ToFlat(&expected_weights);
  EXPECT_EQ(actual_weights, expected_weights);
  const GraphNetworkConfig& config = expected.config();
  const Graph graph = MakeChainGraph(20, config.node_input_size, config.edge_input_size, 6);
  InferenceWorkspace workspace;
  GraphOutputs actual_outputs, expected_outputs;
  actual.Predict(graph, &workspace, &actual_outputs);
  expected.Predict(graph, &workspace, &expected_outputs);
  ExpectBitIdentical(actual_outputs, expected_outputs);
}

}  // namespace gnn::testing

#endif  // GNN_TESTS_EXPECT_SAME_NETWORK_H_
