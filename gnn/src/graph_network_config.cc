// Validation and names of the architecture settings.
#include "gnn/graph_network_config.h"

#include <sstream>

namespace gnn {

std::string_view AggregationName(Aggregation aggregation) {
  return aggregation == Aggregation::kMean ? "mean" : "sum";
}

std::optional<Aggregation> ParseAggregation(std::string_view name) {
  if (name == "sum") return Aggregation::kSum;
  if (name == "mean") return Aggregation::kMean;
  return std::nullopt;
}

GraphNetworkConfig GraphNetworkConfig::Paper(int node_input_size, int edge_input_size,
                                             int node_output_size, int edge_output_size) {
  GraphNetworkConfig config;
  config.node_input_size = node_input_size;
  config.edge_input_size = edge_input_size;
  config.node_output_size = node_output_size;
  config.edge_output_size = edge_output_size;
  return config;
}

bool GraphNetworkConfig::IsValid(std::string* error) const {
  // Upper limits only catch corrupted files; they are far above any useful network.
  constexpr int kMaxSize = 1 << 16;
  constexpr int kMaxNumLayersOrBlocks = 1024;
  struct Range {
    const char* name;
    int value;
    int min;
    int max;
  };
  const Range ranges[] = {
      {"node_input_size", node_input_size, 1, kMaxSize},
      {"edge_input_size", edge_input_size, 1, kMaxSize},
      {"node_output_size", node_output_size, 0, kMaxSize},
      {"edge_output_size", edge_output_size, 0, kMaxSize},
      {"latent_size", latent_size, 1, kMaxSize},
      {"hidden_width", hidden_width, 1, kMaxSize},
      {"num_mlp_layers", num_mlp_layers, 1, kMaxNumLayersOrBlocks},
      {"num_blocks", num_blocks, 0, kMaxNumLayersOrBlocks},
      {"max_num_levels", max_num_levels, 0, kMaxNumLevels},
      // Only a multilevel network uses these two (a single-level model file does not store them).
      {"min_coarse_nodes", min_coarse_nodes, 1, 1 << 30},
      {"num_level_blocks", num_level_blocks, 1, kMaxNumLayersOrBlocks},
  };
  for (const Range& range : ranges) {
    if (range.value < range.min || range.value > range.max) {
      if (error != nullptr) {
        std::ostringstream message;
        message << "architecture." << range.name << " = " << range.value
                << " outside the allowed range [" << range.min << ", " << range.max << "]";
        *error = message.str();
      }
      return false;
    }
  }
  return true;
}

}  // namespace gnn
