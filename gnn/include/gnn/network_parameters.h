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

/// All weights. A decoder of an output size 0 has no layers.
template <typename Scalar>
struct GraphNetworkParameters {
  MlpParameters<Scalar> node_encoder;
  MlpParameters<Scalar> edge_encoder;
  std::vector<BlockParameters<Scalar>> blocks;
  MlpParameters<Scalar> node_decoder;
  MlpParameters<Scalar> edge_decoder;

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
  visit_mlp("node_encoder", self.node_encoder);
  visit_mlp("edge_encoder", self.edge_encoder);
  for (size_t k = 0; k < self.blocks.size(); ++k) {
    const std::string prefix = "blocks[" + std::to_string(k) + "].";
    visit_mlp(prefix + "edge_mlp", self.blocks[k].edge_mlp);
    visit_mlp(prefix + "node_mlp", self.blocks[k].node_mlp);
  }
  visit_mlp("node_decoder", self.node_decoder);
  visit_mlp("edge_decoder", self.edge_decoder);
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
  visit_mlp(self.node_encoder);
  visit_mlp(self.edge_encoder);
  for (auto& block : self.blocks) {
    visit_mlp(block.edge_mlp);
    visit_mlp(block.node_mlp);
  }
  visit_mlp(self.node_decoder);
  visit_mlp(self.edge_decoder);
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
  GraphNetworkParameters<Other> result;
  result.node_encoder = cast_mlp(node_encoder);
  result.edge_encoder = cast_mlp(edge_encoder);
  for (const auto& block : blocks) {
    result.blocks.push_back({cast_mlp(block.edge_mlp), cast_mlp(block.node_mlp)});
  }
  result.node_decoder = cast_mlp(node_decoder);
  result.edge_decoder = cast_mlp(edge_decoder);
  return result;
}

extern template struct GraphNetworkParameters<float>;
extern template struct GraphNetworkParameters<double>;

}  // namespace gnn

#endif  // GNN_NETWORK_PARAMETERS_H_
