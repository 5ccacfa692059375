// Seeded random graphs and samples shared by the gnn tests.
#ifndef GNN_TESTS_TEST_GRAPHS_H_
#define GNN_TESTS_TEST_GRAPHS_H_

#include <cstdint>
#include <random>

#include "gnn/graph.h"
#include "gnn/graph_network_config.h"

namespace gnn::testing {

/// Uniform in [low, high) from the raw engine output (portable).
inline double Uniform(std::mt19937_64& engine, double low, double high) {
  return low + (high - low) * (static_cast<double>(engine() >> 11) * 0x1.0p-53);
}

/// A chain 0 -> 1 -> ... -> n-1 (one edge per neighbour pair, as the rod's constraints).
inline Graph MakeChainGraph(int num_nodes, int node_size, int edge_size, uint64_t seed) {
  std::mt19937_64 engine(seed);
  Graph graph;
  graph.node_features.resize(node_size, num_nodes);
  graph.edge_features.resize(edge_size, num_nodes - 1);
  for (Eigen::Index i = 0; i < graph.node_features.size(); ++i) {
    graph.node_features.data()[i] = static_cast<float>(Uniform(engine, -1.0, 1.0));
  }
  for (Eigen::Index i = 0; i < graph.edge_features.size(); ++i) {
    graph.edge_features.data()[i] = static_cast<float>(Uniform(engine, -1.0, 1.0));
  }
  for (int j = 0; j + 1 < num_nodes; ++j) {
    graph.senders.push_back(j);
    graph.receivers.push_back(j + 1);
  }
  return graph;
}

/// A random multigraph: nodes with several incoming edges, some with none, and self-loops.
inline Graph MakeRandomGraph(int num_nodes, int num_edges, int node_size, int edge_size,
                             uint64_t seed) {
  std::mt19937_64 engine(seed);
  Graph graph;
  graph.node_features.resize(node_size, num_nodes);
  graph.edge_features.resize(edge_size, num_edges);
  for (Eigen::Index i = 0; i < graph.node_features.size(); ++i) {
    graph.node_features.data()[i] = static_cast<float>(Uniform(engine, -1.0, 1.0));
  }
  for (Eigen::Index i = 0; i < graph.edge_features.size(); ++i) {
    graph.edge_features.data()[i] = static_cast<float>(Uniform(engine, -1.0, 1.0));
  }
  for (int j = 0; j < num_edges; ++j) {
    graph.senders.push_back(static_cast<int>(engine() % num_nodes));
    // Node num_nodes - 1 never receives, so mean aggregation meets a zero in-degree.
    graph.receivers.push_back(static_cast<int>(engine() % std::max(1, num_nodes - 1)));
  }
  return graph;
}

/// A small architecture for fast tests.
inline GraphNetworkConfig MakeTinyConfig(int node_input_size, int edge_input_size,
                                         int node_output_size, int edge_output_size) {
  GraphNetworkConfig config = GraphNetworkConfig::Paper(node_input_size, edge_input_size,
                                                       node_output_size, edge_output_size);
  config.latent_size = 4;
  config.hidden_width = 5;
  config.num_mlp_layers = 2;
  config.num_blocks = 2;
  return config;
}

}  // namespace gnn::testing

#endif  // GNN_TESTS_TEST_GRAPHS_H_
