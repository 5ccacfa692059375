// Float32 inference of the graph network over preallocated, chunked buffers (see the design note
// in graph_network.h), and the consistency checks of its pieces.
#include "gnn/graph_network.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <sstream>

#include "internal/check.h"
#include "internal/dense_kernel.h"

namespace gnn {
namespace internal {

// One block's layers for the fused kernels: the edge MLP with its first layer reduced to the edge
// columns W_e (no bias: it rides on the projections), the projection [W_s; W_r] with bias [b; 0],
// and the node MLP.
struct PackedBlock {
  std::vector<PackedLayer> edge_mlp;
  PackedLayer projection;
  std::vector<PackedLayer> node_mlp;
};

struct PackedNetwork {
  std::vector<PackedLayer> node_encoder, edge_encoder, node_decoder, edge_decoder, prolongation;
  // blocks, then coarse_blocks, then up_blocks (the slots of projection_weights_).
  std::vector<PackedBlock> blocks;
  Eigen::VectorXf node_output_norms, edge_output_norms;  // padded to a multiple of kLanes
  // The normaliser's input transforms as float vectors (the reference path's constants).
  struct Standardisation {
    Eigen::VectorXf mean, inverse_std;
    std::vector<int> log10_rows;
  };
  Standardisation node_inputs, edge_inputs;
};

}  // namespace internal
namespace {

using internal::kLanes;
using internal::kTileColumns;
using internal::Packet;
using internal::PackedLayer;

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

// The nodes, edges and buffers of one level: the graph itself or a coarse level.
struct LevelView {
  int num_nodes;
  int num_edges;
  const std::vector<int>* senders;
  const std::vector<int>* receivers;
  Eigen::MatrixXf* node_state;               // 2l x capacity: [V; aggregated E']
  Eigen::MatrixXf* edges;                    // l x capacity
  const Eigen::VectorXf* inverse_in_degree;  // capacity (mean aggregation)
};

// Scratch buffers shared by all levels (sized for the graph, the largest level).
struct ChunkBuffers {
  Eigen::MatrixXf* projections;
  Eigen::MatrixXf* chunk_a;
  Eigen::MatrixXf* chunk_b;
  Eigen::MatrixXf* chunk_c;
  Eigen::MatrixXf* chunk_d;
};

// Activates the first layer's output `first_layer` (in chunk_a) and runs the MLP's other layers
// into chunk_d; a one-layer MLP's output stays where it is. Returns the MLP's output.
StridedMap RunRemainingLayers(const GraphNetworkConfig& config, const MlpParameters<float>& mlp,
                              StridedMap& first_layer, const ChunkBuffers& buffers) {
  const bool single_layer = mlp.num_layers() == 1;
  ApplyActivationToView(single_layer ? config.latent_activation : config.hidden_activation,
                        first_layer);
  if (single_layer) return first_layer;
  StridedMap output = View(*buffers.chunk_d, config.latent_size, 0, first_layer.cols());
  const ConstStridedMap input(first_layer.data(), first_layer.rows(), first_layer.cols(),
                              Eigen::OuterStride<>(buffers.chunk_a->rows()));
  RunMlp(mlp, 1, config.hidden_activation, config.latent_activation, input, output,
         buffers.chunk_b, buffers.chunk_c);
  return output;
}

// state += update (residual) or state = update.
void UpdateState(bool residual, const StridedMap& update, StridedMap state) {
  if (residual) {
    state += update;
  } else {
    state = update;
  }
}

// One GN-block (design note of graph_network.h, stage 3) on a level's nodes and edges, in place.
void RunBlock(const GraphNetworkConfig& config, const BlockParameters<float>& block,
              const Eigen::MatrixXf& projection_weight, const Eigen::VectorXf& projection_bias,
              const LevelView& level, const ChunkBuffers& buffers) {
  const int n = level.num_nodes;
  const int m = level.num_edges;
  const int l = config.latent_size;
  const std::vector<int>& senders = *level.senders;
  const std::vector<int>& receivers = *level.receivers;
  Eigen::MatrixXf& node_state = *level.node_state;
  Eigen::MatrixXf& edges_state = *level.edges;
  const Eigen::VectorXf& inverse_in_degree = *level.inverse_in_degree;
  Eigen::MatrixXf& projections = *buffers.projections;
  Eigen::MatrixXf& chunk_a = *buffers.chunk_a;
  const MlpParameters<float>& edge_mlp = block.edge_mlp;
  const MlpParameters<float>& node_mlp = block.node_mlp;
  const Eigen::MatrixXf& edge_weight = edge_mlp.weights[0];
  const Eigen::Index first_width = edge_weight.rows();
  // Sender and receiver projections once per node; the bias rides on the sender projection.
  for (int first = 0; first < n; first += kChunkColumns) {
    const int columns = std::min(kChunkColumns, n - first);
    StridedMap projected = View(projections, 2 * first_width, first, columns);
    projected.colwise() = projection_bias;
    projected.noalias() += projection_weight * ConstView(node_state, l, first, columns);
  }
  StridedMap aggregated(node_state.data() + l, l, n, Eigen::OuterStride<>(2 * l));
  aggregated.setZero();
  const float* projection_data = projections.data();
  const Eigen::Index projection_stride = projections.rows();
  for (int first = 0; first < m; first += kChunkColumns) {
    const int columns = std::min(kChunkColumns, m - first);
    StridedMap hidden_values = View(chunk_a, first_width, 0, columns);
    hidden_values.noalias() = edge_weight.leftCols(l) * ConstView(edges_state, l, first, columns);
    for (int k = 0; k < columns; ++k) {
      const int j = first + k;
      hidden_values.col(k) +=
          Eigen::Map<const Eigen::VectorXf>(projection_data + senders[j] * projection_stride,
                                            first_width) +
          Eigen::Map<const Eigen::VectorXf>(
              projection_data + receivers[j] * projection_stride + first_width, first_width);
    }
    const StridedMap updated = RunRemainingLayers(config, edge_mlp, hidden_values, buffers);
    for (int k = 0; k < columns; ++k)
      aggregated.col(receivers[first + k]) += updated.col(k);
    UpdateState(config.residual, updated, View(edges_state, l, first, columns));
  }
  if (config.aggregation == Aggregation::kMean) {
    aggregated = aggregated * inverse_in_degree.head(n).asDiagonal();
  }
  const Eigen::MatrixXf& node_weight = node_mlp.weights[0];
  const Eigen::Index node_first_width = node_weight.rows();
  for (int first = 0; first < n; first += kChunkColumns) {
    const int columns = std::min(kChunkColumns, n - first);
    StridedMap hidden_values = View(chunk_a, node_first_width, 0, columns);
    hidden_values.colwise() = node_mlp.biases[0];
    hidden_values.noalias() += node_weight * ConstView(node_state, 2 * l, first, columns);
    const StridedMap updated = RunRemainingLayers(config, node_mlp, hidden_values, buffers);
    UpdateState(config.residual, updated, View(node_state, l, first, columns));
  }
}


// ---- The fused kernels (internal/dense_kernel.h): the default path. ----

std::vector<PackedLayer> PackMlp(const MlpParameters<float>& mlp) {
  std::vector<PackedLayer> layers;
  for (int i = 0; i < mlp.num_layers(); ++i) {
    layers.push_back(internal::PackLayer(mlp.weights[i], mlp.biases[i]));
  }
  return layers;
}

internal::PackedNetwork::Standardisation PackStandardisation(
    const std::vector<FeatureTransform>& transforms) {
  internal::PackedNetwork::Standardisation result;
  const Eigen::Index size = static_cast<Eigen::Index>(transforms.size());
  result.mean.resize(size);
  result.inverse_std.resize(size);
  for (Eigen::Index f = 0; f < size; ++f) {
    result.mean(f) = static_cast<float>(transforms[f].mean);
    result.inverse_std(f) = static_cast<float>(1.0 / transforms[f].std);
    if (transforms[f].log10) result.log10_rows.push_back(static_cast<int>(f));
  }
  return result;
}

// Normalizer::StandardiseInputs column by column (the same float operations, (x - mean) *
// inverse_std, so bit-identical), instead of one strided pass per feature; log10 rows are then
// redone row by row as the normaliser does.
void StandardiseFused(const internal::PackedNetwork::Standardisation& standardisation,
                      const Eigen::MatrixXf& raw, Eigen::MatrixXf* standardised) {
  const Eigen::Index rows = raw.rows();
  const Eigen::Index columns = raw.cols();
  Eigen::Map<Eigen::MatrixXf> out(standardised->data(), rows, columns);
  out.noalias() = ((raw.colwise() - standardisation.mean).array().colwise() *
                   standardisation.inverse_std.array())
                      .matrix();
  for (const int f : standardisation.log10_rows) {
    const float mean = standardisation.mean(f);
    const float inverse_std = standardisation.inverse_std(f);
    out.row(f) = ((raw.row(f).array().log10() - mean) * inverse_std).matrix();
  }
}

Eigen::VectorXf PadVector(const Eigen::VectorXf& values) {
  Eigen::VectorXf padded = Eigen::VectorXf::Zero((values.size() + kLanes - 1) / kLanes * kLanes);
  padded.head(values.size()) = values;
  return padded;
}

// Runs `mlp` over all `count` columns of x (stride x_stride) tile by tile; last_epilogue(column,
// r, value) receives the activated output with the column's index in [0, count). A one-layer MLP
// goes through a scratch tile, so that an epilogue may overwrite its own input (the residual
// update in place) even when the layer has more than one panel of rows.
template <typename Epilogue>
void RunMlpFused(const std::vector<PackedLayer>& mlp, Activation hidden, Activation last,
                 const float* x, Eigen::Index x_stride, int count, const ChunkBuffers& buffers,
                 Epilogue&& last_epilogue) {
  for (int first = 0; first < count; first += kTileColumns) {
    const int columns = std::min(kTileColumns, count - first);
    internal::RunMlpTile(
        mlp, hidden, last, x + first * x_stride, x_stride, columns, internal::BiasInit(mlp[0]),
        [&](int c, int r, Packet value) { last_epilogue(first + c, r, value); },
        /*through_tile=*/mlp.size() == 1, buffers.chunk_a->data(), buffers.chunk_b->data(),
        buffers.chunk_c->data(), buffers.chunk_a->rows());
  }
}

// Stores value, or adds it to what is there (residual), into `rows` floats at data.
inline void StoreOrAdd(bool add, float* data, int rows, Packet value) {
  internal::StoreRows(data, rows,
                      add ? Eigen::internal::padd(internal::LoadRows(data, rows), value) : value);
}

// One GN-block on a level with the fused kernels: the same stages as RunBlock. The block's input
// edges are read from edges_in (same layout as level.edges) when it is not null, and its output
// edges written to level.edges, which saves copying the encoded edges before the first block.
void RunBlockFused(const GraphNetworkConfig& config, const internal::PackedBlock& block,
                   const LevelView& level, const ChunkBuffers& buffers,
                   const float* edges_in = nullptr) {
  const int n = level.num_nodes;
  const int m = level.num_edges;
  const int l = config.latent_size;
  const int* senders = level.senders->data();
  const int* receivers = level.receivers->data();
  float* node_state = level.node_state->data();
  const Eigen::Index node_stride = level.node_state->rows();  // 2l
  float* edges = level.edges->data();
  const Eigen::Index edge_stride = level.edges->rows();  // l
  const float* input_edges = edges_in != nullptr ? edges_in : edges;
  float* projections = buffers.projections->data();
  const Eigen::Index projection_stride = buffers.projections->rows();
  const int first_width = block.edge_mlp[0].num_outputs;
  // Sender and receiver projections once per node; the bias rides on the sender projection.
  internal::RunLayer(block.projection, node_state, node_stride, n,
                     internal::BiasInit(block.projection),
                     internal::StoreEpilogue(block.projection, Activation::kIdentity, projections,
                                             projection_stride));
  StridedMap aggregated(node_state + l, l, n, Eigen::OuterStride<>(node_stride));
  aggregated.setZero();
  // Edges: the first layer starts from the gathered projections, the last one adds its output to
  // the receiver's aggregate and to (or over) the edge state, in edge order.
  const bool residual = config.residual;
  const std::vector<PackedLayer>& edge_mlp = block.edge_mlp;
  float* scratch_a = buffers.chunk_a->data();
  float* scratch_b = buffers.chunk_b->data();
  const Eigen::Index scratch_stride = buffers.chunk_a->rows();
  for (int first = 0; first < m; first += kTileColumns) {
    const int columns = std::min(kTileColumns, m - first);
    auto gather = [&](int c, int r) {
      const int j = first + c;
      const int rows = internal::VectorRows(first_width, r);
      return Eigen::internal::padd(
          internal::LoadRows(projections + senders[j] * projection_stride + r * kLanes, rows),
          internal::LoadRows(
              projections + receivers[j] * projection_stride + first_width + r * kLanes, rows));
    };
    auto scatter = [&](int c, int r, Packet value) {
      const int j = first + c;
      const int rows = internal::VectorRows(l, r);
      StoreOrAdd(true, node_state + receivers[j] * node_stride + l + r * kLanes, rows, value);
      const Eigen::Index offset = j * edge_stride + r * kLanes;
      internal::StoreRows(
          edges + offset, rows,
          residual ? Eigen::internal::padd(internal::LoadRows(input_edges + offset, rows), value)
                   : value);
    };
    // A one-layer MLP goes through the scratch tile: its epilogue overwrites the edges it reads.
    internal::RunMlpTile(edge_mlp, config.hidden_activation, config.latent_activation,
                         input_edges + first * edge_stride, edge_stride, columns, gather, scatter,
                         /*through_tile=*/edge_mlp.size() == 1, scratch_a, scratch_b,
                         buffers.chunk_c->data(), scratch_stride);
  }
  if (config.aggregation == Aggregation::kMean) {
    aggregated = aggregated * level.inverse_in_degree->head(n).asDiagonal();
  }
  // Nodes: [V; A] -> V' added to (or written over) V in place.
  RunMlpFused(block.node_mlp, config.hidden_activation, config.latent_activation, node_state,
              node_stride, n, buffers, [&](int i, int r, Packet value) {
                StoreOrAdd(residual, node_state + i * node_stride + r * kLanes,
                           internal::VectorRows(l, r), value);
              });
}

// 1 / in-degree of each of the n nodes (0 without incoming edges) into the head of *inverse.
void ComputeInverseInDegree(const std::vector<int>& receivers, int n, Eigen::VectorXf* inverse) {
  auto degree = inverse->head(n);
  degree.setZero();
  for (const int receiver : receivers) degree(receiver) += 1.0f;
  for (int i = 0; i < n; ++i) degree(i) = degree(i) > 0.0f ? 1.0f / degree(i) : 0.0f;
}

// Grows a buffer to rows x at least cols (contents lost on growth, kept otherwise).
void GrowColumns(Eigen::MatrixXf* matrix, Eigen::Index rows, Eigen::Index cols) {
  if (matrix->rows() != rows || matrix->cols() < cols) matrix->resize(rows, cols);
}

// V_coarse = mean of the children's V; E_coarse (both edges of a pair) = mean of the finer edges
// merged into the pair.
void Restrict(const CoarseLevel& level, int l, const LevelView& finer, const LevelView& coarse) {
  StridedMap coarse_nodes = View(*coarse.node_state, l, 0, coarse.num_nodes);
  coarse_nodes.setZero();
  const ConstStridedMap finer_nodes = ConstView(*finer.node_state, l, 0, finer.num_nodes);
  for (int i = 0; i < finer.num_nodes; ++i) coarse_nodes.col(level.parent[i]) += finer_nodes.col(i);
  for (int c = 0; c < coarse.num_nodes; ++c) {
    if (level.num_children[c] > 1) coarse_nodes.col(c) *= 1.0f / level.num_children[c];
  }
  StridedMap coarse_edges = View(*coarse.edges, l, 0, coarse.num_edges);
  coarse_edges.setZero();
  const ConstStridedMap finer_edges = ConstView(*finer.edges, l, 0, finer.num_edges);
  for (int j = 0; j < finer.num_edges; ++j) {
    const int pair = level.edge_pair[j];
    if (pair >= 0) coarse_edges.col(2 * pair) += finer_edges.col(j);
  }
  for (size_t pair = 0; pair < level.pair_size.size(); ++pair) {
    coarse_edges.col(2 * pair) *= 1.0f / level.pair_size[pair];
    coarse_edges.col(2 * pair + 1) = coarse_edges.col(2 * pair);
  }
}

// Copies each finer node's parent latent into the lower half of its node state (free between
// blocks): the prolongation MLP's input [V_finer; V_parent].
void CopyParentLatents(int l, const CoarseLevel& level, const LevelView& finer,
                       const LevelView& coarse) {
  Eigen::MatrixXf& state = *finer.node_state;
  for (int i = 0; i < finer.num_nodes; ++i) {
    state.col(i).tail(l) = coarse.node_state->col(level.parent[i]).head(l);
  }
}

// V_finer += MLP_prolongation([V_finer; V_coarse of the parent]), chunk by chunk. The parent's
// latent is copied into the finer node state's lower half (free between blocks).
void Prolong(const GraphNetworkConfig& config, const MlpParameters<float>& prolongation,
             const CoarseLevel& level, const LevelView& finer, const LevelView& coarse,
             const ChunkBuffers& buffers) {
  const int l = config.latent_size;
  Eigen::MatrixXf& state = *finer.node_state;
  CopyParentLatents(l, level, finer, coarse);
  for (int first = 0; first < finer.num_nodes; first += kChunkColumns) {
    const int columns = std::min(kChunkColumns, finer.num_nodes - first);
    StridedMap update = View(*buffers.chunk_d, l, 0, columns);
    RunMlp(prolongation, 0, config.hidden_activation, config.latent_activation,
           ConstView(state, 2 * l, first, columns), update, buffers.chunk_a, buffers.chunk_b);
    View(state, l, first, columns) += update;
  }
}

// Prolong with the fused kernels: the update is added to V_finer in the MLP's epilogue.
void ProlongFused(const GraphNetworkConfig& config, const std::vector<PackedLayer>& prolongation,
                  const CoarseLevel& level, const LevelView& finer, const LevelView& coarse,
                  const ChunkBuffers& buffers) {
  const int l = config.latent_size;
  Eigen::MatrixXf& state = *finer.node_state;
  CopyParentLatents(l, level, finer, coarse);
  float* data = state.data();
  const Eigen::Index stride = state.rows();
  RunMlpFused(prolongation, config.hidden_activation, config.latent_activation, data, stride,
              finer.num_nodes, buffers, [&](int i, int r, Packet value) {
                StoreOrAdd(true, data + i * stride + r * kLanes, internal::VectorRows(l, r),
                           value);
              });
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
  auto check_blocks = [&](const char* name, const std::vector<BlockParameters<float>>& blocks,
                          int expected) {
    if (static_cast<int>(blocks.size()) != expected) {
      if (error != nullptr) {
        *error = std::string("weights.") + name + ": expected " + std::to_string(expected) +
                 " blocks, found " + std::to_string(blocks.size());
      }
      return false;
    }
    for (int k = 0; k < expected; ++k) {
      const std::string prefix = std::string(name) + "[" + std::to_string(k) + "].";
      if (!CheckMlp(prefix + "edge_mlp", blocks[k].edge_mlp, MlpLayerSizes(config, 3 * l, l),
                    error) ||
          !CheckMlp(prefix + "node_mlp", blocks[k].node_mlp, MlpLayerSizes(config, 2 * l, l),
                    error)) {
        return false;
      }
    }
    return true;
  };
  if (!check_blocks("blocks", parameters.blocks, config.num_blocks)) return false;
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
  // The multilevel groups; empty (no blocks, no layers) for a single-level network.
  const bool multilevel = config.is_multilevel();
  if (!check_blocks("coarse_blocks", parameters.coarse_blocks,
                    multilevel ? config.num_level_blocks : 0) ||
      !CheckMlp("prolongation", parameters.prolongation,
                multilevel ? MlpLayerSizes(config, 2 * l, l) : std::vector<int>(1, 2 * l),
                error) ||
      !check_blocks("up_blocks", parameters.up_blocks, multilevel ? config.num_level_blocks : 0)) {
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
  std::vector<const BlockParameters<float>*> all_blocks;
  for (const auto* group :
       {&parameters_.blocks, &parameters_.coarse_blocks, &parameters_.up_blocks}) {
    for (const BlockParameters<float>& block : *group) all_blocks.push_back(&block);
  }
  for (const BlockParameters<float>* block : all_blocks) {
    const Eigen::MatrixXf& weight = block->edge_mlp.weights[0];
    const Eigen::Index width = weight.rows();
    Eigen::MatrixXf projection(2 * width, l);
    projection.topRows(width) = weight.middleCols(l, l);
    projection.bottomRows(width) = weight.rightCols(l);
    Eigen::VectorXf bias = Eigen::VectorXf::Zero(2 * width);
    bias.head(width) = block->edge_mlp.biases[0];
    projection_weights_.push_back(std::move(projection));
    projection_biases_.push_back(std::move(bias));
  }
  node_output_norms_ = normalizer_.node_output_norms.cast<float>();
  edge_output_norms_ = normalizer_.edge_output_norms.cast<float>();
  auto packed = std::make_shared<internal::PackedNetwork>();
  packed->node_encoder = PackMlp(parameters_.node_encoder);
  packed->edge_encoder = PackMlp(parameters_.edge_encoder);
  packed->node_decoder = PackMlp(parameters_.node_decoder);
  packed->edge_decoder = PackMlp(parameters_.edge_decoder);
  packed->prolongation = PackMlp(parameters_.prolongation);
  for (size_t b = 0; b < all_blocks.size(); ++b) {
    internal::PackedBlock block;
    block.edge_mlp = PackMlp(all_blocks[b]->edge_mlp);
    const Eigen::MatrixXf& weight = all_blocks[b]->edge_mlp.weights[0];
    block.edge_mlp[0] =
        internal::PackLayer(weight.leftCols(l), Eigen::VectorXf::Zero(weight.rows()));
    block.projection = internal::PackLayer(projection_weights_[b], projection_biases_[b]);
    block.node_mlp = PackMlp(all_blocks[b]->node_mlp);
    packed->blocks.push_back(std::move(block));
  }
  packed->node_inputs = PackStandardisation(normalizer_.node_inputs);
  packed->edge_inputs = PackStandardisation(normalizer_.edge_inputs);
  packed->node_output_norms = PadVector(node_output_norms_);
  packed->edge_output_norms = PadVector(edge_output_norms_);
  packed_ = std::move(packed);
  id_ = next_network_id.fetch_add(1);
}

void GraphNetwork::Predict(const Graph& graph, InferenceWorkspace* workspace, GraphOutputs* outputs,
                           bool reuse_encoded_edges) const noexcept {
  assert(ValidateGraph(*this, graph, nullptr));
  const int n = graph.num_nodes();
  const int m = graph.num_edges();
  InferenceWorkspace& w = *workspace;
  w.Reserve(config_, n, m);

  // 1-2. Standardise and encode.
  Encode(graph, &w, reuse_encoded_edges);
  if (config_.aggregation == Aggregation::kMean &&
      (config_.num_blocks > 0 || config_.is_multilevel())) {
    ComputeInverseInDegree(graph.receivers, n, &w.inverse_in_degree_);
  }

  // 3. GN-blocks on the graph, then (multilevel) down the hierarchy and back up.
  const LevelView fine{n, m, &graph.senders, &graph.receivers, &w.node_state_, &w.edges_,
                       &w.inverse_in_degree_};
  ChunkBuffers chunks{&w.projections_, &w.chunk_a_, &w.chunk_b_, &w.chunk_c_, &w.chunk_d_};
  for (size_t k = 0; k < parameters_.blocks.size(); ++k) {
    if (w.use_reference_kernels_) {
      RunBlock(config_, parameters_.blocks[k], projection_weights_[k], projection_biases_[k],
               fine, chunks);
    } else {
      // The first block reads the encoded edges where the encoder left them.
      RunBlockFused(config_, packed_->blocks[k], fine, chunks,
                    k == 0 ? w.encoded_edges_.data() : nullptr);
    }
  }
  if (config_.is_multilevel()) RunHierarchy(graph, &w);

  // 4. Decode and scale by the norms.
  Decode(n, m, &w, outputs);
}

void GraphNetwork::Encode(const Graph& graph, InferenceWorkspace* workspace,
                          bool reuse_encoded_edges) const noexcept {
  InferenceWorkspace& w = *workspace;
  const int n = graph.num_nodes();
  const int m = graph.num_edges();
  const int l = config_.latent_size;
  const Activation hidden = config_.hidden_activation;
  const Activation latent = config_.latent_activation;
  const bool reference = w.use_reference_kernels_;
  const ChunkBuffers chunks{&w.projections_, &w.chunk_a_, &w.chunk_b_, &w.chunk_c_, &w.chunk_d_};
  if (reference) {
    StridedMap node_inputs = View(w.node_inputs_, config_.node_input_size, 0, n);
    Normalizer::StandardiseInputs<float>(normalizer_.node_inputs, graph.node_features, node_inputs);
  } else {
    StandardiseFused(packed_->node_inputs, graph.node_features, &w.node_inputs_);
  }
  if (reference) {
    RunMlpChunked(parameters_.node_encoder, hidden, latent, w.node_inputs_, &w.node_state_, n,
                  &w.chunk_a_, &w.chunk_b_);
  } else {
    float* state = w.node_state_.data();
    const Eigen::Index stride = w.node_state_.rows();
    RunMlpFused(packed_->node_encoder, hidden, latent, w.node_inputs_.data(),
                w.node_inputs_.rows(), n, chunks, [&](int i, int r, Packet value) {
                  internal::StoreRows(state + i * stride + r * kLanes, internal::VectorRows(l, r),
                                      value);
                });
  }
  const bool cache_hit =
      reuse_encoded_edges && w.cached_num_edges_ == m && w.cached_network_id_ == id_;
  if (!cache_hit) {
    if (reference) {
      StridedMap edge_inputs = View(w.edge_inputs_, config_.edge_input_size, 0, m);
      Normalizer::StandardiseInputs<float>(normalizer_.edge_inputs, graph.edge_features,
                                           edge_inputs);
    } else {
      StandardiseFused(packed_->edge_inputs, graph.edge_features, &w.edge_inputs_);
    }
    if (reference) {
      RunMlpChunked(parameters_.edge_encoder, hidden, latent, w.edge_inputs_, &w.encoded_edges_,
                    m, &w.chunk_a_, &w.chunk_b_);
    } else {
      float* encoded = w.encoded_edges_.data();
      const Eigen::Index stride = w.encoded_edges_.rows();
      RunMlpFused(packed_->edge_encoder, hidden, latent, w.edge_inputs_.data(),
                  w.edge_inputs_.rows(), m, chunks, [&](int j, int r, Packet value) {
                    internal::StoreRows(encoded + j * stride + r * kLanes,
                                        internal::VectorRows(l, r), value);
                  });
    }
    w.cached_num_edges_ = m;
    w.cached_network_id_ = id_;
  }
  // The fused blocks read the first block's edges from the cache (RunBlockFused's edges_in).
  if (reference || config_.num_blocks == 0) {
    View(w.edges_, l, 0, m) = ConstView(w.encoded_edges_, l, 0, m);
  }
}

void GraphNetwork::Decode(int num_nodes, int num_edges, InferenceWorkspace* workspace,
                          GraphOutputs* outputs) const noexcept {
  InferenceWorkspace& w = *workspace;
  const int n = num_nodes;
  const int m = num_edges;
  const Activation hidden = config_.hidden_activation;
  const Activation output_activation = config_.output_activation;
  outputs->node.resize(config_.node_output_size, n);
  outputs->edge.resize(config_.edge_output_size, m);
  if (w.use_reference_kernels_) {
    if (config_.node_output_size > 0) {
      RunMlpChunked(parameters_.node_decoder, hidden, output_activation, w.node_state_,
                    &outputs->node, n, &w.chunk_a_, &w.chunk_b_);
      outputs->node.array().colwise() *= node_output_norms_.array();
    }
    if (config_.edge_output_size > 0) {
      RunMlpChunked(parameters_.edge_decoder, hidden, output_activation, w.edges_,
                    &outputs->edge, m, &w.chunk_a_, &w.chunk_b_);
      outputs->edge.array().colwise() *= edge_output_norms_.array();
    }
    return;
  }
  const ChunkBuffers chunks{&w.projections_, &w.chunk_a_, &w.chunk_b_, &w.chunk_c_, &w.chunk_d_};
  // The activated output times the norms, stored straight into the outputs.
  auto decode = [&](const std::vector<PackedLayer>& mlp, const Eigen::VectorXf& norms,
                    const Eigen::MatrixXf& input, int count, Eigen::MatrixXf* output) {
    float* data = output->data();
    const int rows = static_cast<int>(output->rows());
    const float* norm = norms.data();
    RunMlpFused(mlp, hidden, output_activation, input.data(), input.rows(), count, chunks,
                [&](int i, int r, Packet value) {
                  internal::StoreRows(
                      data + static_cast<Eigen::Index>(i) * rows + r * kLanes,
                      internal::VectorRows(rows, r),
                      Eigen::internal::pmul(value,
                                            Eigen::internal::ploadu<Packet>(norm + r * kLanes)));
                });
  };
  if (config_.node_output_size > 0) {
    decode(packed_->node_decoder, packed_->node_output_norms, w.node_state_, n, &outputs->node);
  }
  if (config_.edge_output_size > 0) {
    decode(packed_->edge_decoder, packed_->edge_output_norms, w.edges_, m, &outputs->edge);
  }
}

void GraphNetwork::RunHierarchy(const Graph& graph, InferenceWorkspace* workspace) const noexcept {
  InferenceWorkspace& w = *workspace;
  const int l = config_.latent_size;
  const GraphHierarchy& hierarchy =
      w.hierarchy_.Get(graph.num_nodes(), graph.senders, graph.receivers,
                       {config_.max_num_levels, config_.min_coarse_nodes});
  const int depth = hierarchy.depth();
  if (static_cast<int>(w.levels_.size()) < depth) w.levels_.resize(depth);
  // views[0] is the graph, views[k] coarse level k.
  std::array<LevelView, kMaxNumLevels + 1> views;
  views[0] = {graph.num_nodes(), graph.num_edges(), &graph.senders, &graph.receivers,
              &w.node_state_, &w.edges_, &w.inverse_in_degree_};
  for (int k = 1; k <= depth; ++k) {
    const CoarseLevel& level = hierarchy.levels[k - 1];
    InferenceWorkspace::Level& buffers = w.levels_[k - 1];
    GrowColumns(&buffers.node_state, 2 * l, level.num_nodes);
    GrowColumns(&buffers.edges, l, level.num_edges());
    if (buffers.inverse_in_degree.size() < level.num_nodes) {
      buffers.inverse_in_degree.resize(level.num_nodes);
    }
    views[k] = {level.num_nodes,     level.num_edges(),   &level.senders,
                &level.receivers,    &buffers.node_state, &buffers.edges,
                &buffers.inverse_in_degree};
  }
  const ChunkBuffers chunks{&w.projections_, &w.chunk_a_, &w.chunk_b_, &w.chunk_c_, &w.chunk_d_};
  const int coarse_slot = config_.num_blocks;
  const int up_slot = coarse_slot + config_.num_level_blocks;
  auto run_blocks = [&](const std::vector<BlockParameters<float>>& blocks, int first_slot,
                        const LevelView& view) {
    for (size_t b = 0; b < blocks.size(); ++b) {
      if (w.use_reference_kernels_) {
        RunBlock(config_, blocks[b], projection_weights_[first_slot + b],
                 projection_biases_[first_slot + b], view, chunks);
      } else {
        RunBlockFused(config_, packed_->blocks[first_slot + b], view, chunks);
      }
    }
  };
  for (int k = 1; k <= depth; ++k) {
    Restrict(hierarchy.levels[k - 1], l, views[k - 1], views[k]);
    if (config_.aggregation == Aggregation::kMean) {
      ComputeInverseInDegree(*views[k].receivers, views[k].num_nodes,
                             &w.levels_[k - 1].inverse_in_degree);
    }
    run_blocks(parameters_.coarse_blocks, coarse_slot, views[k]);
  }
  for (int k = depth; k >= 1; --k) {
    if (w.use_reference_kernels_) {
      Prolong(config_, parameters_.prolongation, hierarchy.levels[k - 1], views[k - 1], views[k],
              chunks);
    } else {
      ProlongFused(config_, packed_->prolongation, hierarchy.levels[k - 1], views[k - 1],
                   views[k], chunks);
    }
    run_blocks(parameters_.up_blocks, up_slot, views[k - 1]);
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

int64_t CountInferenceFlops(const GraphNetworkConfig& config, int64_t num_nodes, int64_t num_edges,
                            const GraphHierarchy* hierarchy) {
  auto mlp_flops = [&config](int input_size, int output_size) {
    const std::vector<int> sizes = MlpLayerSizes(config, input_size, output_size);
    int64_t flops = 0;
    for (size_t i = 0; i + 1 < sizes.size(); ++i) flops += 2LL * sizes[i] * sizes[i + 1];
    return flops;
  };
  const int l = config.latent_size;
  auto block_flops = [&](int64_t nodes, int64_t edges) {
    return edges * mlp_flops(3 * l, l) + nodes * mlp_flops(2 * l, l);
  };
  int64_t flops = num_nodes * mlp_flops(config.node_input_size, l) +
                  num_edges * mlp_flops(config.edge_input_size, l);
  flops += config.num_blocks * block_flops(num_nodes, num_edges);
  if (config.node_output_size > 0) flops += num_nodes * mlp_flops(l, config.node_output_size);
  if (config.edge_output_size > 0) flops += num_edges * mlp_flops(l, config.edge_output_size);
  if (config.is_multilevel() && hierarchy != nullptr) {
    int64_t finer_nodes = num_nodes;
    int64_t finer_edges = num_edges;
    for (const CoarseLevel& level : hierarchy->levels) {
      // Coarse blocks on this level; prolongation and up blocks on the finer one.
      flops += config.num_level_blocks * (block_flops(level.num_nodes, level.num_edges()) +
                                          block_flops(finer_nodes, finer_edges));
      flops += finer_nodes * mlp_flops(2 * l, l);
      finer_nodes = level.num_nodes;
      finer_edges = level.num_edges();
    }
  }
  return flops;
}

}  // namespace gnn
