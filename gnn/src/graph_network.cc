// Float32 inference of the graph network over preallocated, chunked buffers (see the design note
// in graph_network.h), and the consistency checks of its pieces.
#include "gnn/graph_network.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <sstream>

#include "internal/check.h"

namespace gnn {
namespace {

using StridedMap = Eigen::Map<Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
using ConstStridedMap = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;

// Columns [first, first + count) and the top `rows` rows of `matrix`, as a strided view.
StridedMap View(Eigen::MatrixXf& matrix, Eigen::Index rows, Eigen::Index first,
                Eigen::Index count) {
  return StridedMap(matrix.data() + first * matrix.rows(), rows, count,
                    Eigen::OuterStride<>(matrix.rows()));
}
ConstStridedMap ConstView(const Eigen::MatrixXf& matrix, Eigen::Index rows, Eigen::Index first,
                          Eigen::Index count) {
  return ConstStridedMap(matrix.data() + first * matrix.rows(), rows, count,
                         Eigen::OuterStride<>(matrix.rows()));
}

// Applies the activation; a contiguous block is treated as one vector so that narrow outputs
// (the 6-row decoders) still use full SIMD packets.
void ApplyActivationToView(Activation activation, StridedMap& y) {
  if (y.outerStride() == y.rows()) {
    Eigen::Map<Eigen::VectorXf> linear(y.data(), y.size());
    ApplyActivation(activation, linear);
  } else {
    ApplyActivation(activation, y);
  }
}

// y = activation(W x + b). Writing the bias first and accumulating the product avoids the
// separate zeroing pass of `y = W x` and a second pass for the bias.
void DenseLayer(const Eigen::MatrixXf& weight, const Eigen::VectorXf& bias, Activation activation,
                const ConstStridedMap& x, StridedMap& y) {
  y.colwise() = bias;
  y.noalias() += weight * x;
  ApplyActivationToView(activation, y);
}

// Runs layers [first_layer, L) of `mlp` on x, writing the last layer into y and intermediates
// into the two scratch buffers (which must not hold x or y).
void RunMlp(const MlpParameters<float>& mlp, int first_layer, Activation hidden_activation,
            Activation last_activation, const ConstStridedMap& x, StridedMap& y,
            Eigen::MatrixXf* scratch_a, Eigen::MatrixXf* scratch_b) {
  const int num_layers = mlp.num_layers();
  const Eigen::Index num_columns = x.cols();
  const float* input_data = x.data();
  Eigen::Index input_rows = x.rows();
  Eigen::Index input_stride = x.outerStride();
  Eigen::MatrixXf* scratch[2] = {scratch_a, scratch_b};
  for (int i = first_layer; i < num_layers; ++i) {
    const ConstStridedMap input(input_data, input_rows, num_columns,
                                Eigen::OuterStride<>(input_stride));
    if (i == num_layers - 1) {
      DenseLayer(mlp.weights[i], mlp.biases[i], last_activation, input, y);
    } else {
      Eigen::MatrixXf& buffer = *scratch[(i - first_layer) % 2];
      StridedMap output = View(buffer, mlp.weights[i].rows(), 0, num_columns);
      DenseLayer(mlp.weights[i], mlp.biases[i], hidden_activation, input, output);
      input_data = buffer.data();
      input_rows = output.rows();
      input_stride = buffer.rows();
    }
  }
}

// Runs a whole MLP over all columns of `x` (rows x count) into `y`, chunk by chunk.
void RunMlpChunked(const MlpParameters<float>& mlp, Activation hidden_activation,
                   Activation last_activation, const Eigen::MatrixXf& x, Eigen::MatrixXf* y,
                   Eigen::Index count, Eigen::MatrixXf* scratch_a, Eigen::MatrixXf* scratch_b) {
  for (Eigen::Index first = 0; first < count; first += kChunkColumns) {
    const Eigen::Index columns = std::min<Eigen::Index>(kChunkColumns, count - first);
    const ConstStridedMap input = ConstView(x, mlp.input_size(), first, columns);
    StridedMap output = View(*y, mlp.output_size(), first, columns);
    RunMlp(mlp, 0, hidden_activation, last_activation, input, output, scratch_a, scratch_b);
  }
}

std::atomic<uint64_t> next_network_id{1};

bool CheckMlp(const std::string& name, const MlpParameters<float>& mlp,
              const std::vector<int>& sizes, std::string* error) {
  std::ostringstream message;
  const int expected_layers = static_cast<int>(sizes.size()) - 1;
  if (mlp.num_layers() != expected_layers ||
      static_cast<int>(mlp.biases.size()) != expected_layers) {
    message << "weights." << name << ": expected " << expected_layers << " layers, found "
            << mlp.weights.size() << " weights and " << mlp.biases.size() << " biases";
  } else {
    for (int i = 0; i < expected_layers && message.str().empty(); ++i) {
      const std::string key = "weights." + name + "[" + std::to_string(i) + "]";
      if (mlp.weights[i].rows() != sizes[i + 1] || mlp.weights[i].cols() != sizes[i]) {
        message << key << ".weight: expected shape " << sizes[i + 1] << "x" << sizes[i]
                << ", found " << mlp.weights[i].rows() << "x" << mlp.weights[i].cols();
      } else if (mlp.biases[i].size() != sizes[i + 1]) {
        message << key << ".bias: expected shape " << sizes[i + 1] << ", found "
                << mlp.biases[i].size();
      } else if (!mlp.weights[i].allFinite()) {
        message << key << ".weight: contains a non-finite value";
      } else if (!mlp.biases[i].allFinite()) {
        message << key << ".bias: contains a non-finite value";
      }
    }
  }
  if (message.str().empty()) return true;
  if (error != nullptr) *error = message.str();
  return false;
}

}  // namespace

void InferenceWorkspace::Reserve(const GraphNetworkConfig& config, int num_nodes, int num_edges) {
  if (config == config_ && num_nodes <= node_capacity_ && num_edges <= edge_capacity_) return;
  if (!(config == config_)) {
    node_capacity_ = -1;
    edge_capacity_ = -1;
    cached_num_edges_ = -1;
    config_ = config;
  }
  const int l = config.latent_size;
  const int first_width = config.num_mlp_layers > 1 ? config.hidden_width : l;
  const int max_width =
      std::max({config.hidden_width, l, config.node_output_size, config.edge_output_size});
  if (num_nodes > node_capacity_) {
    node_capacity_ = num_nodes;
    node_inputs_.resize(config.node_input_size, num_nodes);
    node_state_.resize(2 * l, num_nodes);
    projections_.resize(2 * first_width, num_nodes);
    inverse_in_degree_.resize(num_nodes);
  }
  if (num_edges > edge_capacity_) {
    edge_capacity_ = num_edges;
    edge_inputs_.resize(config.edge_input_size, num_edges);
    edges_.resize(l, num_edges);
    // Growing loses the cache's content.
    encoded_edges_.resize(l, num_edges);
    cached_num_edges_ = -1;
  }
  if (chunk_a_.rows() != max_width) {
    chunk_a_.resize(max_width, kChunkColumns);
    chunk_b_.resize(max_width, kChunkColumns);
    chunk_c_.resize(max_width, kChunkColumns);
    chunk_d_.resize(max_width, kChunkColumns);
  }
}

GraphNetwork::GraphNetwork(const GraphNetworkConfig& config,
                           const GraphNetworkParameters<float>& parameters,
                           const Normalizer& normalizer)
    : config_(config),
      parameters_(parameters),
      normalizer_(normalizer),
      metadata_(nlohmann::json::object()) {
  UpdateDerivedData();
}

bool GraphNetwork::Create(const GraphNetworkConfig& config,
                          const GraphNetworkParameters<float>& parameters,
                          const Normalizer& normalizer, std::optional<GraphNetwork>* network,
                          std::string* error) {
  std::string problem;
  if (!CheckConsistency(config, parameters, normalizer, &problem)) {
    if (error != nullptr) *error = "GraphNetwork: " + problem;
    return false;
  }
  network->emplace(GraphNetwork(config, parameters, normalizer));
  return true;
}

GraphNetwork GraphNetwork::CreateRandom(const GraphNetworkConfig& config, uint64_t seed) {
  std::string error;
  GNN_CHECK(config.IsValid(&error), "GraphNetwork::CreateRandom: " + error);
  return GraphNetwork(config, InitializeParameters(config, seed).Cast<float>(),
                      Normalizer::Identity(config.node_input_size, config.edge_input_size,
                                           config.node_output_size, config.edge_output_size));
}

bool GraphNetwork::CheckConsistency(const GraphNetworkConfig& config,
                                    const GraphNetworkParameters<float>& parameters,
                                    const Normalizer& normalizer, std::string* error) {
  if (!config.IsValid(error)) return false;
  const int l = config.latent_size;
  if (!CheckMlp("node_encoder", parameters.node_encoder,
                MlpLayerSizes(config, config.node_input_size, l), error) ||
      !CheckMlp("edge_encoder", parameters.edge_encoder,
                MlpLayerSizes(config, config.edge_input_size, l), error)) {
    return false;
  }
  if (static_cast<int>(parameters.blocks.size()) != config.num_blocks) {
    if (error != nullptr) {
      *error = "weights.blocks: expected " + std::to_string(config.num_blocks) + " blocks, found " +
               std::to_string(parameters.blocks.size());
    }
    return false;
  }
  for (int k = 0; k < config.num_blocks; ++k) {
    const std::string prefix = "blocks[" + std::to_string(k) + "].";
    if (!CheckMlp(prefix + "edge_mlp", parameters.blocks[k].edge_mlp,
                  MlpLayerSizes(config, 3 * l, l), error) ||
        !CheckMlp(prefix + "node_mlp", parameters.blocks[k].node_mlp,
                  MlpLayerSizes(config, 2 * l, l), error)) {
      return false;
    }
  }
  const std::vector<int> no_layers(1, l);
  if (!CheckMlp("node_decoder", parameters.node_decoder,
                config.node_output_size > 0 ? MlpLayerSizes(config, l, config.node_output_size)
                                            : no_layers,
                error) ||
      !CheckMlp("edge_decoder", parameters.edge_decoder,
                config.edge_output_size > 0 ? MlpLayerSizes(config, l, config.edge_output_size)
                                            : no_layers,
                error)) {
    return false;
  }
  return normalizer.IsValid(config.node_input_size, config.edge_input_size, config.node_output_size,
                            config.edge_output_size, error);
}

bool GraphNetwork::SetParameters(const GraphNetworkParameters<float>& parameters,
                                 std::string* error) {
  std::string problem;
  if (!CheckConsistency(config_, parameters, normalizer_, &problem)) {
    if (error != nullptr) *error = "GraphNetwork::SetParameters: " + problem;
    return false;
  }
  parameters_ = parameters;
  UpdateDerivedData();
  return true;
}

bool GraphNetwork::SetNormalizer(const Normalizer& normalizer, std::string* error) {
  std::string problem;
  if (!CheckConsistency(config_, parameters_, normalizer, &problem)) {
    if (error != nullptr) *error = "GraphNetwork::SetNormalizer: " + problem;
    return false;
  }
  normalizer_ = normalizer;
  UpdateDerivedData();
  return true;
}

void GraphNetwork::UpdateDerivedData() {
  const int l = config_.latent_size;
  projection_weights_.clear();
  projection_biases_.clear();
  for (const BlockParameters<float>& block : parameters_.blocks) {
    const Eigen::MatrixXf& weight = block.edge_mlp.weights[0];
    const Eigen::Index width = weight.rows();
    Eigen::MatrixXf projection(2 * width, l);
    projection.topRows(width) = weight.middleCols(l, l);
    projection.bottomRows(width) = weight.rightCols(l);
    Eigen::VectorXf bias = Eigen::VectorXf::Zero(2 * width);
    bias.head(width) = block.edge_mlp.biases[0];
    projection_weights_.push_back(std::move(projection));
    projection_biases_.push_back(std::move(bias));
  }
  node_output_norms_ = normalizer_.node_output_norms.cast<float>();
  edge_output_norms_ = normalizer_.edge_output_norms.cast<float>();
  id_ = next_network_id.fetch_add(1);
}

void GraphNetwork::Predict(const Graph& graph, InferenceWorkspace* workspace, GraphOutputs* outputs,
                           bool reuse_encoded_edges) const noexcept {
  assert(ValidateGraph(*this, graph, nullptr));
  const int n = graph.num_nodes();
  const int m = graph.num_edges();
  const int l = config_.latent_size;
  InferenceWorkspace& w = *workspace;
  w.Reserve(config_, n, m);
  const Activation hidden = config_.hidden_activation;
  const Activation latent = config_.latent_activation;

  // 1-2. Standardise and encode.
  {
    StridedMap node_inputs = View(w.node_inputs_, config_.node_input_size, 0, n);
    Normalizer::StandardiseInputs<float>(normalizer_.node_inputs, graph.node_features, node_inputs);
  }
  RunMlpChunked(parameters_.node_encoder, hidden, latent, w.node_inputs_, &w.node_state_, n,
                &w.chunk_a_, &w.chunk_b_);
  const bool cache_hit =
      reuse_encoded_edges && w.cached_num_edges_ == m && w.cached_network_id_ == id_;
  if (!cache_hit) {
    StridedMap edge_inputs = View(w.edge_inputs_, config_.edge_input_size, 0, m);
    Normalizer::StandardiseInputs<float>(normalizer_.edge_inputs, graph.edge_features, edge_inputs);
    RunMlpChunked(parameters_.edge_encoder, hidden, latent, w.edge_inputs_, &w.encoded_edges_, m,
                  &w.chunk_a_, &w.chunk_b_);
    w.cached_num_edges_ = m;
    w.cached_network_id_ = id_;
  }
  View(w.edges_, l, 0, m) = ConstView(w.encoded_edges_, l, 0, m);

  if (config_.aggregation == Aggregation::kMean && config_.num_blocks > 0) {
    auto degree = w.inverse_in_degree_.head(n);
    degree.setZero();
    for (int j = 0; j < m; ++j) degree(graph.receivers[j]) += 1.0f;
    for (int i = 0; i < n; ++i) degree(i) = degree(i) > 0.0f ? 1.0f / degree(i) : 0.0f;
  }

  // 3. GN-blocks.
  for (size_t block_index = 0; block_index < parameters_.blocks.size(); ++block_index) {
    const BlockParameters<float>& block = parameters_.blocks[block_index];
    const MlpParameters<float>& edge_mlp = block.edge_mlp;
    const MlpParameters<float>& node_mlp = block.node_mlp;
    const bool edge_single_layer = edge_mlp.num_layers() == 1;
    const bool node_single_layer = node_mlp.num_layers() == 1;
    const Eigen::MatrixXf& edge_weight = edge_mlp.weights[0];
    const Eigen::Index first_width = edge_weight.rows();
    const Eigen::MatrixXf& projection_weight = projection_weights_[block_index];
    // Sender and receiver projections once per node; the bias rides on the sender projection.
    for (int first = 0; first < n; first += kChunkColumns) {
      const int columns = std::min(kChunkColumns, n - first);
      StridedMap projections = View(w.projections_, 2 * first_width, first, columns);
      projections.colwise() = projection_biases_[block_index];
      projections.noalias() += projection_weight * ConstView(w.node_state_, l, first, columns);
    }
    StridedMap aggregated(w.node_state_.data() + l, l, n, Eigen::OuterStride<>(2 * l));
    aggregated.setZero();
    const float* projection_data = w.projections_.data();
    const Eigen::Index projection_stride = w.projections_.rows();
    for (int first = 0; first < m; first += kChunkColumns) {
      const int columns = std::min(kChunkColumns, m - first);
      StridedMap hidden_values = View(w.chunk_a_, first_width, 0, columns);
      hidden_values.noalias() = edge_weight.leftCols(l) * ConstView(w.edges_, l, first, columns);
      for (int k = 0; k < columns; ++k) {
        const int j = first + k;
        hidden_values.col(k) +=
            Eigen::Map<const Eigen::VectorXf>(
                projection_data + graph.senders[j] * projection_stride, first_width) +
            Eigen::Map<const Eigen::VectorXf>(
                projection_data + graph.receivers[j] * projection_stride + first_width,
                first_width);
      }
      ApplyActivationToView(edge_single_layer ? latent : hidden, hidden_values);
      StridedMap updated = edge_single_layer ? hidden_values : View(w.chunk_d_, l, 0, columns);
      if (!edge_single_layer) {
        const ConstStridedMap input(hidden_values.data(), first_width, columns,
                                    Eigen::OuterStride<>(w.chunk_a_.rows()));
        RunMlp(edge_mlp, 1, hidden, latent, input, updated, &w.chunk_b_, &w.chunk_c_);
      }
      for (int k = 0; k < columns; ++k)
        aggregated.col(graph.receivers[first + k]) += updated.col(k);
      StridedMap edges = View(w.edges_, l, first, columns);
      if (config_.residual) {
        edges += updated;
      } else {
        edges = updated;
      }
    }
    if (config_.aggregation == Aggregation::kMean) {
      aggregated = aggregated * w.inverse_in_degree_.head(n).asDiagonal();
    }
    const Eigen::MatrixXf& node_weight = node_mlp.weights[0];
    const Eigen::Index node_first_width = node_weight.rows();
    for (int first = 0; first < n; first += kChunkColumns) {
      const int columns = std::min(kChunkColumns, n - first);
      StridedMap hidden_values = View(w.chunk_a_, node_first_width, 0, columns);
      hidden_values.colwise() = node_mlp.biases[0];
      hidden_values.noalias() += node_weight * ConstView(w.node_state_, 2 * l, first, columns);
      ApplyActivationToView(node_single_layer ? latent : hidden, hidden_values);
      StridedMap updated = node_single_layer ? hidden_values : View(w.chunk_d_, l, 0, columns);
      if (!node_single_layer) {
        const ConstStridedMap input(hidden_values.data(), node_first_width, columns,
                                    Eigen::OuterStride<>(w.chunk_a_.rows()));
        RunMlp(node_mlp, 1, hidden, latent, input, updated, &w.chunk_b_, &w.chunk_c_);
      }
      StridedMap nodes = View(w.node_state_, l, first, columns);
      if (config_.residual) {
        nodes += updated;
      } else {
        nodes = updated;
      }
    }
  }

  // 4. Decode and scale by the norms.
  outputs->node.resize(config_.node_output_size, n);
  outputs->edge.resize(config_.edge_output_size, m);
  if (config_.node_output_size > 0) {
    RunMlpChunked(parameters_.node_decoder, hidden, config_.output_activation, w.node_state_,
                  &outputs->node, n, &w.chunk_a_, &w.chunk_b_);
    outputs->node.array().colwise() *= node_output_norms_.array();
  }
  if (config_.edge_output_size > 0) {
    RunMlpChunked(parameters_.edge_decoder, hidden, config_.output_activation, w.edges_,
                  &outputs->edge, m, &w.chunk_a_, &w.chunk_b_);
    outputs->edge.array().colwise() *= edge_output_norms_.array();
  }
}

bool GraphNetwork::TryPredict(const Graph& graph, InferenceWorkspace* workspace,
                              GraphOutputs* outputs, std::string* error) const {
  if (!ValidateGraph(*this, graph, error)) return false;
  Predict(graph, workspace, outputs);
  return true;
}

bool ValidateGraph(const GraphNetwork& network, const Graph& graph, std::string* error) {
  const GraphNetworkConfig& config = network.config();
  if (!ValidateGraphStructure(graph, config.node_input_size, config.edge_input_size, error)) {
    return false;
  }
  auto check_positive = [error](const std::vector<FeatureTransform>& transforms,
                                const Eigen::MatrixXf& features, const char* key) {
    for (size_t f = 0; f < transforms.size(); ++f) {
      if (!transforms[f].log10) continue;
      for (Eigen::Index j = 0; j < features.cols(); ++j) {
        if (!(features(f, j) > 0.0f)) {
          if (error != nullptr) {
            std::ostringstream message;
            message << "graph." << key << "(" << f << ", " << j << ") = " << features(f, j)
                    << ": feature " << f << " is log10-scaled and must be > 0";
            *error = message.str();
          }
          return false;
        }
      }
    }
    return true;
  };
  return check_positive(network.normalizer().node_inputs, graph.node_features, "node_features") &&
         check_positive(network.normalizer().edge_inputs, graph.edge_features, "edge_features");
}

int64_t CountInferenceFlops(const GraphNetworkConfig& config, int64_t num_nodes,
                            int64_t num_edges) {
  auto mlp_flops = [&config](int input_size, int output_size) {
    const std::vector<int> sizes = MlpLayerSizes(config, input_size, output_size);
    int64_t flops = 0;
    for (size_t i = 0; i + 1 < sizes.size(); ++i) flops += 2LL * sizes[i] * sizes[i + 1];
    return flops;
  };
  const int l = config.latent_size;
  int64_t flops = num_nodes * mlp_flops(config.node_input_size, l) +
                  num_edges * mlp_flops(config.edge_input_size, l);
  flops += config.num_blocks * (num_edges * mlp_flops(3 * l, l) + num_nodes * mlp_flops(2 * l, l));
  if (config.node_output_size > 0) flops += num_nodes * mlp_flops(l, config.node_output_size);
  if (config.edge_output_size > 0) flops += num_edges * mlp_flops(l, config.edge_output_size);
  return flops;
}

}  // namespace gnn
