// Batching of graphs and the structural validation every graph passes before inference.
#include "gnn/graph.h"

#include <sstream>

namespace gnn {
namespace {

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

}  // namespace

bool BatchGraphs(const std::vector<const Graph*>& graphs, Graph* batch, GraphBatchIndex* index,
                 std::string* error) {
  if (graphs.empty()) return Fail(error, "BatchGraphs: no graphs given");
  const Eigen::Index node_size = graphs[0]->node_features.rows();
  const Eigen::Index edge_size = graphs[0]->edge_features.rows();
  int num_nodes = 0;
  int num_edges = 0;
  for (size_t g = 0; g < graphs.size(); ++g) {
    const Graph& graph = *graphs[g];
    if (graph.node_features.rows() != node_size || graph.edge_features.rows() != edge_size) {
      std::ostringstream message;
      message << "BatchGraphs: graph " << g << " has feature sizes " << graph.node_features.rows()
              << " (nodes) and " << graph.edge_features.rows() << " (edges), expected " << node_size
              << " and " << edge_size << " as graph 0";
      return Fail(error, message.str());
    }
    num_nodes += graph.num_nodes();
    num_edges += graph.num_edges();
  }
  batch->node_features.resize(node_size, num_nodes);
  batch->edge_features.resize(edge_size, num_edges);
  batch->senders.resize(num_edges);
  batch->receivers.resize(num_edges);
  index->node_offsets.assign(1, 0);
  index->edge_offsets.assign(1, 0);
  int node_offset = 0;
  int edge_offset = 0;
  for (const Graph* graph : graphs) {
    batch->node_features.middleCols(node_offset, graph->num_nodes()) = graph->node_features;
    batch->edge_features.middleCols(edge_offset, graph->num_edges()) = graph->edge_features;
    for (int j = 0; j < graph->num_edges(); ++j) {
      batch->senders[edge_offset + j] = graph->senders[j] + node_offset;
      batch->receivers[edge_offset + j] = graph->receivers[j] + node_offset;
    }
    node_offset += graph->num_nodes();
    edge_offset += graph->num_edges();
    index->node_offsets.push_back(node_offset);
    index->edge_offsets.push_back(edge_offset);
  }
  return true;
}

bool ValidateGraphStructure(const Graph& graph, int node_input_size, int edge_input_size,
                            std::string* error) {
  std::ostringstream message;
  if (graph.node_features.rows() != node_input_size) {
    message << "graph.node_features: expected " << node_input_size << " rows (features), found "
            << graph.node_features.rows();
    return Fail(error, message.str());
  }
  if (graph.edge_features.rows() != edge_input_size) {
    message << "graph.edge_features: expected " << edge_input_size << " rows (features), found "
            << graph.edge_features.rows();
    return Fail(error, message.str());
  }
  const int num_nodes = graph.num_nodes();
  const int num_edges = graph.num_edges();
  if (static_cast<int>(graph.senders.size()) != num_edges ||
      static_cast<int>(graph.receivers.size()) != num_edges) {
    message << "graph.senders/receivers: expected " << num_edges
            << " entries (one per edge), found " << graph.senders.size() << " and "
            << graph.receivers.size();
    return Fail(error, message.str());
  }
  for (int j = 0; j < num_edges; ++j) {
    if (graph.senders[j] < 0 || graph.senders[j] >= num_nodes || graph.receivers[j] < 0 ||
        graph.receivers[j] >= num_nodes) {
      message << "graph edge " << j << ": sender " << graph.senders[j] << " / receiver "
              << graph.receivers[j] << " outside the allowed range [0, " << num_nodes << ")";
      return Fail(error, message.str());
    }
  }
  if (!graph.node_features.allFinite()) return Fail(error, "graph.node_features: not finite");
  if (!graph.edge_features.allFinite()) return Fail(error, "graph.edge_features: not finite");
  return true;
}

}  // namespace gnn
