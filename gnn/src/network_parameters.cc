// Shapes, initialisation and flattening of the graph network's weights.
#include "gnn/network_parameters.h"

#include <cmath>
#include <random>

namespace gnn {
namespace {

// A uniform double in [0, 1) from the top 53 bits: the same on every standard library, unlike
// std::uniform_real_distribution.
double UniformUnit(std::mt19937_64& engine) {
  return static_cast<double>(engine() >> 11) * 0x1.0p-53;
}

MlpParameters<double> MakeMlp(const std::vector<int>& sizes, std::mt19937_64* engine) {
  MlpParameters<double> mlp;
  for (size_t i = 0; i + 1 < sizes.size(); ++i) {
    const int fan_in = sizes[i];
    const int fan_out = sizes[i + 1];
    Eigen::MatrixXd weight(fan_out, fan_in);
    if (engine != nullptr) {
      const double limit = std::sqrt(6.0 / (fan_in + fan_out));  // Glorot uniform.
      for (int c = 0; c < fan_in; ++c) {
        for (int r = 0; r < fan_out; ++r) weight(r, c) = (2 * UniformUnit(*engine) - 1) * limit;
      }
    } else {
      weight.setZero();
    }
    mlp.weights.push_back(weight);
    mlp.biases.push_back(Eigen::VectorXd::Zero(fan_out));
  }
  return mlp;
}

GraphNetworkParameters<double> MakeParameters(const GraphNetworkConfig& config,
                                              std::mt19937_64* engine) {
  const int l = config.latent_size;
  GraphNetworkParameters<double> parameters;
  parameters.node_encoder = MakeMlp(MlpLayerSizes(config, config.node_input_size, l), engine);
  parameters.edge_encoder = MakeMlp(MlpLayerSizes(config, config.edge_input_size, l), engine);
  auto make_blocks = [&](int num_blocks) {
    std::vector<BlockParameters<double>> blocks;
    for (int k = 0; k < num_blocks; ++k) {
      BlockParameters<double> block;
      block.edge_mlp = MakeMlp(MlpLayerSizes(config, 3 * l, l), engine);
      block.node_mlp = MakeMlp(MlpLayerSizes(config, 2 * l, l), engine);
      blocks.push_back(std::move(block));
    }
    return blocks;
  };
  parameters.blocks = make_blocks(config.num_blocks);
  if (config.node_output_size > 0) {
    parameters.node_decoder = MakeMlp(MlpLayerSizes(config, l, config.node_output_size), engine);
  }
  if (config.edge_output_size > 0) {
    parameters.edge_decoder = MakeMlp(MlpLayerSizes(config, l, config.edge_output_size), engine);
  }
  // Drawn after the single-level groups, which therefore get the same weights for a seed.
  if (config.is_multilevel()) {
    parameters.coarse_blocks = make_blocks(config.num_level_blocks);
    parameters.prolongation = MakeMlp(MlpLayerSizes(config, 2 * l, l), engine);
    parameters.up_blocks = make_blocks(config.num_level_blocks);
  }
  return parameters;
}

}  // namespace

std::vector<int> MlpLayerSizes(const GraphNetworkConfig& config, int input_size, int output_size) {
  std::vector<int> sizes(config.num_mlp_layers + 1, config.hidden_width);
  sizes.front() = input_size;
  sizes.back() = output_size;
  return sizes;
}

GraphNetworkParameters<double> InitializeParameters(const GraphNetworkConfig& config,
                                                    uint64_t seed) {
  std::mt19937_64 engine(seed);
  return MakeParameters(config, &engine);
}

GraphNetworkParameters<double> ZeroParameters(const GraphNetworkConfig& config) {
  return MakeParameters(config, nullptr);
}

template <typename Scalar>
int64_t GraphNetworkParameters<Scalar>::NumScalars() const {
  int64_t count = 0;
  ForEachArray(*this, [&count](const auto& array) { count += array.size(); });
  return count;
}

template <typename Scalar>
void GraphNetworkParameters<Scalar>::ToFlat(Eigen::VectorXd* flat) const {
  flat->resize(NumScalars());
  Eigen::Index offset = 0;
  ForEachArray(*this, [&](const auto& array) {
    flat->segment(offset, array.size()) =
        Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(array.data(), array.size())
            .template cast<double>();
    offset += array.size();
  });
}

template <typename Scalar>
void GraphNetworkParameters<Scalar>::FromFlat(const Eigen::VectorXd& flat) {
  Eigen::Index offset = 0;
  ForEachArray(*this, [&](auto& array) {
    Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(array.data(), array.size()) =
        flat.segment(offset, array.size()).template cast<Scalar>();
    offset += array.size();
  });
}

template <typename Scalar>
void GraphNetworkParameters<Scalar>::SetZero() {
  ForEachArray(*this, [](auto& array) { array.setZero(); });
}

template struct GraphNetworkParameters<float>;
template struct GraphNetworkParameters<double>;

}  // namespace gnn
