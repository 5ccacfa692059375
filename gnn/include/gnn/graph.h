// The graph type the network consumes and produces: per-node and per-edge feature matrices with one
// column per node/edge, plus sender and receiver index arrays. Many graphs form one batch by
// concatenation (BatchGraphs), so one GEMM covers all nodes of all graphs.
#ifndef GNN_GRAPH_H_
#define GNN_GRAPH_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gnn {

/// A directed graph with features. Features are stored with one COLUMN per node or edge
/// (d_v x n and d_e x m, column-major), the layout every layer of the network works in.
/// Edge j goes from node senders[j] to node receivers[j]; indices are 0-based.
struct Graph {
  Eigen::MatrixXf node_features;  ///< d_v x n raw (unnormalised) node inputs.
  Eigen::MatrixXf edge_features;  ///< d_e x m raw (unnormalised) edge inputs.
  std::vector<int> senders;       ///< m sender node indices.
  std::vector<int> receivers;     ///< m receiver node indices.

  int num_nodes() const { return static_cast<int>(node_features.cols()); }
  int num_edges() const { return static_cast<int>(edge_features.cols()); }
};

/// Network outputs (or training targets, or loss gradients) of one graph, in physical units:
/// one column per node (d_v_out x n) and per edge (d_e_out x m). A size-0 output has 0 rows.
template <typename Scalar>
struct GraphOutputsT {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> node;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> edge;
};
/// Inference outputs (float).
using GraphOutputs = GraphOutputsT<float>;
/// Training targets, predictions seen by a loss, and loss gradients (double).
using GraphValues = GraphOutputsT<double>;

/// Where each graph of a batch sits in the concatenated graph: graph g owns nodes
/// [node_offsets[g], node_offsets[g+1]) and edges [edge_offsets[g], edge_offsets[g+1]).
struct GraphBatchIndex {
  std::vector<int> node_offsets;  ///< num_graphs + 1 entries, starting at 0.
  std::vector<int> edge_offsets;  ///< num_graphs + 1 entries, starting at 0.
  int num_graphs() const { return static_cast<int>(node_offsets.size()) - 1; }
};

/// Concatenates `graphs` into one graph `batch` with shifted sender/receiver indices. All graphs
/// must have the same feature sizes (checked: returns false and sets *error otherwise, batch
/// untouched). `index` receives the offsets. Allocates only when `batch` must grow.
bool BatchGraphs(const std::vector<const Graph*>& graphs, Graph* batch, GraphBatchIndex* index,
                 std::string* error);

/// Copies graph g's columns of the batched `outputs` into `graph_outputs`.
template <typename Scalar>
void ExtractGraphOutputs(const GraphOutputsT<Scalar>& outputs, const GraphBatchIndex& index, int g,
                         GraphOutputsT<Scalar>* graph_outputs) {
  const int node_begin = index.node_offsets[g];
  const int edge_begin = index.edge_offsets[g];
  graph_outputs->node = outputs.node.middleCols(node_begin, index.node_offsets[g + 1] - node_begin);
  graph_outputs->edge = outputs.edge.middleCols(edge_begin, index.edge_offsets[g + 1] - edge_begin);
}

/// Checks the structure of `graph` against the expected feature sizes: feature row counts,
/// senders/receivers sizes equal to the edge count, indices in [0, n), finite features.
/// Returns false and writes what is wrong (field, expected, found) into *error (may be null).
bool ValidateGraphStructure(const Graph& graph, int node_input_size, int edge_input_size,
                            std::string* error);

}  // namespace gnn

#endif  // GNN_GRAPH_H_
