// The weights of a graph network, templated on the scalar type: float for inference, double for
// training and gradient checks. Layout, random initialisation, conversion and flattening (Adam
// works on one flat vector).
#ifndef GNN_NETWORK_PARAMETERS_H_
#define GNN_NETWORK_PARAMETERS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "gnn/graph_network_config.h"

namespace gnn {

/// One MLP: weights[i] is out_i x in_i (PyTorch's Linear layout), biases[i] has out_i entries.
template <typename Scalar>
struct MlpParameters {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  std::vector<Matrix> weights;
  std::vector<Vector> biases;

  int num_layers() const { return static_cast<int>(weights.size()); }
  int input_size() const { return weights.empty() ? 0 : static_cast<int>(weights[0].cols()); }
  int output_size() const { return weights.empty() ? 0 : static_cast<int>(weights.back().rows()); }
};

/// One GN-block. The edge MLP's first layer reads [edge; sender node; receiver node] (3l inputs),
/// the node MLP's first layer reads [node; aggregated updated edges] (2l inputs).
template <typename Scalar>
struct BlockParameters {
  MlpParameters<Scalar> edge_mlp;
  MlpParameters<Scalar> node_mlp;
};

/// All weights. A decoder of an output size 0 has no layers. The last three groups belong to the
/// multilevel network and are empty for a single-level one (max_num_levels = 0).
template <typename Scalar>
struct GraphNetworkParameters {
  MlpParameters<Scalar> node_encoder;
  MlpParameters<Scalar> edge_encoder;
  std::vector<BlockParameters<Scalar>> blocks;  ///< num_blocks, on the graph itself.
  MlpParameters<Scalar> node_decoder;
  MlpParameters<Scalar> edge_decoder;
  /// num_level_blocks blocks run on every coarse level after restriction (shared by the levels).
  std::vector<BlockParameters<Scalar>> coarse_blocks;
  /// Input [V_fine; V_coarse of the node's parent] (2l) -> l, added to V_fine.
  MlpParameters<Scalar> prolongation;
  /// num_level_blocks blocks run on every level (the graph too) after prolongation.
  std::vector<BlockParameters<Scalar>> up_blocks;

  /// Calls visit(name, matrix) for every weight matrix and bias vector in a fixed order.
  /// Names look like "blocks[1].edge_mlp[0].weight" (used in model-file error messages).
  template <typename Self, typename Visitor>
  static void VisitArrays(Self& self, Visitor&& visit);
  /// Calls visit(matrix) in the same order, without building names (the hot path of training).
  template <typename Self, typename Visitor>
  static void ForEachArray(Self& self, Visitor&& visit);

  /// Total number of scalars.
  int64_t NumScalars() const;
  /// Writes all scalars in VisitArrays order into `flat` (resized), converted to double.
  void ToFlat(Eigen::VectorXd* flat) const;
  /// Reads all scalars in VisitArrays order from `flat` (NumScalars() entries).
  void FromFlat(const Eigen::VectorXd& flat);
  /// Sets every scalar to zero, keeping the shapes.
  void SetZero();

  /// The same weights in another scalar type.
  template <typename Other>
  GraphNetworkParameters<Other> Cast() const;
};

/// The layer sizes [in, hidden_width, ..., out] (num_mlp_layers + 1 entries) of one MLP.
std::vector<int> MlpLayerSizes(const GraphNetworkConfig& config, int input_size, int output_size);

/// Parameters of the right shapes for `config`: Glorot-uniform weights drawn from a 64-bit Mersenne
/// twister seeded with `seed` (the same seed gives the same weights), zero biases.
/// `config` must be valid.
GraphNetworkParameters<double> InitializeParameters(const GraphNetworkConfig& config,
                                                    uint64_t seed);

/// Zero parameters of the right shapes for `config`.
GraphNetworkParameters<double> ZeroParameters(const GraphNetworkConfig& config);

// ---- Implementation of the templates. ----

template <typename Scalar>
template <typename Self, typename Visitor>
void GraphNetworkParameters<Scalar>::VisitArrays(Self& self, Visitor&& visit) {
  auto visit_mlp = [&visit](const std::string& name, auto& mlp) {
    for (size_t i = 0; i < mlp.weights.size(); ++i) {
      const std::string prefix = name + "[" + std::to_string(i) + "].";
      visit(prefix + "weight", mlp.weights[i]);
      visit(prefix + "bias", mlp.biases[i]);
    }
  };
  auto visit_blocks = [&visit_mlp](const std::string& name, auto& blocks) {
    for (size_t k = 0; k < blocks.size(); ++k) {
      const std::string prefix = name + "[" + std::to_string(k) + "].";
      visit_mlp(prefix + "edge_mlp", blocks[k].edge_mlp);
      visit_mlp(prefix + "node_mlp", blocks[k].node_mlp);
    }
  };
  visit_mlp("node_encoder", self.node_encoder);
  visit_mlp("edge_encoder", self.edge_encoder);
  visit_blocks("blocks", self.blocks);
  visit_mlp("node_decoder", self.node_decoder);
  visit_mlp("edge_decoder", self.edge_decoder);
  // After the single-level groups, so that their order (and seeded initialisation) is unchanged.
  visit_blocks("coarse_blocks", self.coarse_blocks);
  visit_mlp("prolongation", self.prolongation);
  visit_blocks("up_blocks", self.up_blocks);
}

template <typename Scalar>
template <typename Self, typename Visitor>
void GraphNetworkParameters<Scalar>::ForEachArray(Self& self, Visitor&& visit) {
  auto visit_mlp = [&visit](auto& mlp) {
    for (size_t i = 0; i < mlp.weights.size(); ++i) {
      visit(mlp.weights[i]);
      visit(mlp.biases[i]);
    }
  };
  auto visit_blocks = [&visit_mlp](auto& blocks) {
    for (auto& block : blocks) {
      visit_mlp(block.edge_mlp);
      visit_mlp(block.node_mlp);
    }
  };
  visit_mlp(self.node_encoder);
  visit_mlp(self.edge_encoder);
  visit_blocks(self.blocks);
  visit_mlp(self.node_decoder);
  visit_mlp(self.edge_decoder);
  visit_blocks(self.coarse_blocks);
  visit_mlp(self.prolongation);
  visit_blocks(self.up_blocks);
}

template <typename Scalar>
template <typename Other>
GraphNetworkParameters<Other> GraphNetworkParameters<Scalar>::Cast() const {
  auto cast_mlp = [](const MlpParameters<Scalar>& mlp) {
    MlpParameters<Other> result;
    for (const auto& weight : mlp.weights) result.weights.push_back(weight.template cast<Other>());
    for (const auto& bias : mlp.biases) result.biases.push_back(bias.template cast<Other>());
    return result;
  };
  auto cast_blocks = [&cast_mlp](const std::vector<BlockParameters<Scalar>>& blocks) {
    std::vector<BlockParameters<Other>> result;
    for (const auto& block : blocks) {
      result.push_back({cast_mlp(block.edge_mlp), cast_mlp(block.node_mlp)});
    }
    return result;
  };
  GraphNetworkParameters<Other> result;
  result.node_encoder = cast_mlp(node_encoder);
  result.edge_encoder = cast_mlp(edge_encoder);
  result.blocks = cast_blocks(blocks);
  result.node_decoder = cast_mlp(node_decoder);
  result.edge_decoder = cast_mlp(edge_decoder);
  result.coarse_blocks = cast_blocks(coarse_blocks);
  result.prolongation = cast_mlp(prolongation);
  result.up_blocks = cast_blocks(up_blocks);
  return result;
}

extern template struct GraphNetworkParameters<float>;
extern template struct GraphNetworkParameters<double>;

}  // namespace gnn

#endif  // GNN_NETWORK_PARAMETERS_H_
