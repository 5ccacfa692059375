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

  /// The paper's best trade-off: 3 blocks, 2 layers, width 32, sum aggregation, residuals.
  static GraphNetworkConfig Paper(int node_input_size, int edge_input_size, int node_output_size,
                                  int edge_output_size);

  /// True if every field is in range; otherwise false with the field and allowed range in *error.
  bool IsValid(std::string* error) const;

  bool operator==(const GraphNetworkConfig&) const = default;
};

}  // namespace gnn

#endif  // GNN_GRAPH_NETWORK_CONFIG_H_
