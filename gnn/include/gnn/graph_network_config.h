// The architecture of an encode-process-decode graph network (COPINGNet, Section 3.2 of the paper):
// sizes, depth, width, activations, aggregation and residuals. Everything else (weights, norms)
// follows from it.
#ifndef GNN_GRAPH_NETWORK_CONFIG_H_
#define GNN_GRAPH_NETWORK_CONFIG_H_

#include <optional>
#include <string>
#include <string_view>

#include "gnn/activation.h"

namespace gnn {

/// How a node combines the updated features of its incoming edges.
enum class Aggregation {
  kSum,   ///< sum over incoming edges (the paper's choice)
  kMean,  ///< sum divided by the in-degree (0 for a node without incoming edges)
};

/// The most coarse levels a multilevel network may have (32 halvings reach one node from any
/// graph an int can index).
inline constexpr int kMaxNumLevels = 32;

/// "sum" or "mean".
std::string_view AggregationName(Aggregation aggregation);
/// Parses "sum" / "mean"; std::nullopt otherwise.
std::optional<Aggregation> ParseAggregation(std::string_view name);

/// The architecture. Every MLP has num_mlp_layers linear layers: input -> hidden_width -> ... ->
/// output, with hidden_activation after each hidden layer. Encoder and block MLPs end with
/// latent_activation and produce latent_size features; decoder MLPs end with output_activation
/// (tanh: the network predicts output / norm in [-1, 1]).
struct GraphNetworkConfig {
  int node_input_size = 0;   ///< d_v, raw node features (>= 1).
  int edge_input_size = 0;   ///< d_e, raw edge features (>= 1).
  int node_output_size = 0;  ///< node outputs (>= 0; 0 = no node decoder).
  int edge_output_size = 0;  ///< edge outputs (>= 0; 0 = no edge decoder).
  int latent_size = 32;      ///< l, features per node/edge between blocks.
  int hidden_width = 32;     ///< width of the hidden layers of every MLP.
  int num_mlp_layers = 2;    ///< linear layers per MLP (>= 1).
  int num_blocks = 3;        ///< M, GN-blocks (>= 0).
  Activation hidden_activation = Activation::kRelu;
  Activation latent_activation = Activation::kIdentity;
  Activation output_activation = Activation::kTanh;
  Aggregation aggregation = Aggregation::kSum;
  bool residual = true;  ///< block output = block input + block update.

  // The multilevel network (graph U-Net, graph_network.h): max_num_levels = 0 is the single-level
  // network above. With max_num_levels >= 1 the graph is coarsened (graph_hierarchy.h) into up to
  // max_num_levels coarse levels; num_blocks blocks run on the graph before restriction,
  // num_level_blocks shared "coarse" blocks on every coarse level going down, and
  // num_level_blocks shared "up" blocks on every level (the graph included) after prolongation.
  int max_num_levels = 0;    ///< Coarse levels at most (0 = single-level; <= kMaxNumLevels).
  int min_coarse_nodes = 4;  ///< Coarsening stops at a level of at most this many nodes (>= 1).
  int num_level_blocks = 1;  ///< Coarse and up blocks per level (>= 1 when multilevel).

  /// The paper's best trade-off: 3 blocks, 2 layers, width 32, sum aggregation, residuals.
  static GraphNetworkConfig Paper(int node_input_size, int edge_input_size, int node_output_size,
                                  int edge_output_size);

  /// True if every field is in range; otherwise false with the field and allowed range in *error.
  bool IsValid(std::string* error) const;
  /// True for the multilevel architecture (max_num_levels > 0).
  bool is_multilevel() const { return max_num_levels > 0; }

  bool operator==(const GraphNetworkConfig&) const = default;
};

}  // namespace gnn

#endif  // GNN_GRAPH_NETWORK_CONFIG_H_
