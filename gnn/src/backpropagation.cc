// Forward pass with stored activations and the hand-written backward pass of the graph network,
// in double. The structure mirrors GraphNetwork::Predict without its splitting of the first
// layers. Products run over column chunks so Eigen's packing buffers stay on the stack.
#include "gnn/backpropagation.h"

#include <algorithm>
#include <utility>

namespace gnn {
namespace {

using Map = GrowingMatrix::Map;
using ConstMap = GrowingMatrix::ConstMap;

// 128 double columns of at most ~100 rows keep Eigen's GEMM blocks under its 128 KB stack limit.
constexpr Eigen::Index kTrainingChunk = 128;

// y = W x, chunked over the columns.
template <typename In, typename Out>
void Multiply(const Eigen::MatrixXd& weight, const In& x, Out& y) {
  for (Eigen::Index first = 0; first < x.cols(); first += kTrainingChunk) {
    const Eigen::Index count = std::min(kTrainingChunk, x.cols() - first);
    y.middleCols(first, count).noalias() = weight * x.middleCols(first, count);
  }
}

// y = W' x, chunked over the columns.
template <typename In, typename Out>
void MultiplyTransposed(const Eigen::MatrixXd& weight, const In& x, Out& y) {
  for (Eigen::Index first = 0; first < x.cols(); first += kTrainingChunk) {
    const Eigen::Index count = std::min(kTrainingChunk, x.cols() - first);
    y.middleCols(first, count).noalias() = weight.transpose() * x.middleCols(first, count);
  }
}

// dW += g x', chunked over the shared (column) dimension.
template <typename G, typename X>
void AddOuterProduct(const G& g, const X& x, Eigen::MatrixXd* weight_gradient) {
  for (Eigen::Index first = 0; first < g.cols(); first += kTrainingChunk) {
    const Eigen::Index count = std::min(kTrainingChunk, g.cols() - first);
    weight_gradient->noalias() +=
        g.middleCols(first, count) * x.middleCols(first, count).transpose();
  }
}

// Runs `mlp` on activations->values[0] (already filled), storing every layer's output.
void ForwardMlp(const MlpParameters<double>& mlp, Activation hidden, Activation last,
                MlpActivations* activations) {
  const int num_layers = mlp.num_layers();
  activations->values.resize(num_layers + 1);
  const Eigen::Index cols = activations->values[0].cols();
  for (int i = 0; i < num_layers; ++i) {
    Map output = activations->values[i + 1].Resize(mlp.weights[i].rows(), cols);
    const ConstMap input = std::as_const(activations->values[i]).view();
    Multiply(mlp.weights[i], input, output);
    output.colwise() += mlp.biases[i];
    ApplyActivation(i == num_layers - 1 ? last : hidden, output);
  }
}

// Accumulates the parameter gradient of `mlp` into *gradient given `output_gradient` (d loss /
// d output; overwritten). If input_gradient is not null, resizes it and writes d loss / d input.
void BackwardMlp(const MlpParameters<double>& mlp, Activation hidden, Activation last,
                 const MlpActivations& activations, GrowingMatrix* output_gradient,
                 MlpParameters<double>* gradient, GrowingMatrix* input_gradient,
                 BackwardBuffers* buffers) {
  const int num_layers = mlp.num_layers();
  const Eigen::Index cols = output_gradient->cols();
  GrowingMatrix* current = output_gradient;
  GrowingMatrix* scratch[2] = {&buffers->scratch_a, &buffers->scratch_b};
  int next_scratch = 0;
  for (int i = num_layers - 1; i >= 0; --i) {
    Map g = current->view();
    MultiplyByActivationDerivative(i == num_layers - 1 ? last : hidden,
                                   activations.values[i + 1].view(), g);
    AddOuterProduct(g, activations.values[i].view(), &gradient->weights[i]);
    gradient->biases[i] += g.rowwise().sum();
    if (i == 0 && input_gradient == nullptr) break;
    GrowingMatrix* next = i == 0 ? input_gradient : scratch[next_scratch];
    next_scratch = 1 - next_scratch;
    Map next_view = next->Resize(mlp.weights[i].cols(), cols);
    MultiplyTransposed(mlp.weights[i], ConstMap(g.data(), g.rows(), g.cols()), next_view);
    current = next;
  }
}

void Standardise(const std::vector<FeatureTransform>& transforms, const Eigen::MatrixXf& raw,
                 GrowingMatrix* standardised) {
  Map view = standardised->Resize(raw.rows(), raw.cols());
  Normalizer::StandardiseInputs<double>(transforms, raw, view);
}

// 1 / in-degree per node (0 without incoming edges).
void ComputeInverseInDegree(const std::vector<int>& receivers, int n, Eigen::VectorXd* inverse) {
  inverse->setZero(n);
  for (const int receiver : receivers) (*inverse)(receiver) += 1.0;
  for (int i = 0; i < n; ++i) {
    double& d = (*inverse)(i);
    d = d > 0.0 ? 1.0 / d : 0.0;
  }
}

// One GN-block on `level`'s nodes and edges (in place), storing its MLPs' activations.
void ForwardBlock(const GraphNetworkConfig& config, const BlockParameters<double>& block,
                  const std::vector<int>& senders, const std::vector<int>& receivers,
                  LevelPass* level, MlpActivations* edge_mlp, MlpActivations* node_mlp) {
  const int l = config.latent_size;
  const Activation hidden = config.hidden_activation;
  const Activation latent = config.latent_activation;
  Map nodes = level->nodes.view();
  Map edges = level->edges.view();
  const Eigen::Index n = nodes.cols();
  const Eigen::Index m = edges.cols();
  edge_mlp->values.resize(1);
  Map edge_input = edge_mlp->values[0].Resize(3 * l, m);
  edge_input.topRows(l) = edges;
  for (Eigen::Index j = 0; j < m; ++j) {
    edge_input.col(j).segment(l, l) = nodes.col(senders[j]);
    edge_input.col(j).tail(l) = nodes.col(receivers[j]);
  }
  ForwardMlp(block.edge_mlp, hidden, latent, edge_mlp);
  const ConstMap updated_edges = std::as_const(edge_mlp->values.back()).view();

  node_mlp->values.resize(1);
  Map node_input = node_mlp->values[0].Resize(2 * l, n);
  node_input.topRows(l) = nodes;
  node_input.bottomRows(l).setZero();
  for (Eigen::Index j = 0; j < m; ++j) {
    node_input.col(receivers[j]).tail(l) += updated_edges.col(j);
  }
  if (config.aggregation == Aggregation::kMean) {
    for (Eigen::Index i = 0; i < n; ++i) node_input.col(i).tail(l) *= level->inverse_in_degree(i);
  }
  ForwardMlp(block.node_mlp, hidden, latent, node_mlp);
  const ConstMap updated_nodes = std::as_const(node_mlp->values.back()).view();
  if (config.residual) {
    edges += updated_edges;
    nodes += updated_nodes;
  } else {
    edges = updated_edges;
    nodes = updated_nodes;
  }
}

// The blocks of one stage (down or up) of a level, in order.
void ForwardBlocks(const GraphNetworkConfig& config,
                   const std::vector<BlockParameters<double>>& blocks,
                   const std::vector<int>& senders, const std::vector<int>& receivers,
                   LevelPass* level, std::vector<MlpActivations>* edge_mlps,
                   std::vector<MlpActivations>* node_mlps) {
  edge_mlps->resize(blocks.size());
  node_mlps->resize(blocks.size());
  for (size_t k = 0; k < blocks.size(); ++k) {
    ForwardBlock(config, blocks[k], senders, receivers, level, &(*edge_mlps)[k],
                 &(*node_mlps)[k]);
  }
}

// Backward through one block: node_gradient / edge_gradient hold d loss / d block output on entry
// and d loss / d block input on return.
void BackwardBlock(const GraphNetworkConfig& config, const BlockParameters<double>& block,
                   const std::vector<int>& senders, const std::vector<int>& receivers,
                   const LevelPass& level, const MlpActivations& edge_mlp,
                   const MlpActivations& node_mlp, GrowingMatrix* node_gradient_buffer,
                   GrowingMatrix* edge_gradient_buffer, BlockParameters<double>* gradient,
                   BackwardBuffers* buffers) {
  const int l = config.latent_size;
  const Activation hidden = config.hidden_activation;
  const Activation latent = config.latent_activation;
  BackwardBuffers& b = *buffers;
  Map node_gradient = node_gradient_buffer->view();
  Map edge_gradient = edge_gradient_buffer->view();
  const Eigen::Index n = node_gradient.cols();
  const Eigen::Index m = edge_gradient.cols();
  // V_{k+1} = V_k + V'_k (residual) or V'_k: the update receives the output's gradient.
  b.updated_node_gradient.Resize(l, n) = node_gradient;
  Map updated_edge_gradient = b.updated_edge_gradient.Resize(l, m);
  updated_edge_gradient = edge_gradient;
  if (!config.residual) {
    node_gradient.setZero();
    edge_gradient.setZero();
  }
  BackwardMlp(block.node_mlp, hidden, latent, node_mlp, &b.updated_node_gradient,
              &gradient->node_mlp, &b.node_input_gradient, &b);
  Map node_input_gradient = b.node_input_gradient.view();
  node_gradient += node_input_gradient.topRows(l);
  auto aggregated_gradient = node_input_gradient.bottomRows(l);
  if (config.aggregation == Aggregation::kMean) {
    for (Eigen::Index i = 0; i < n; ++i) aggregated_gradient.col(i) *= level.inverse_in_degree(i);
  }
  for (Eigen::Index j = 0; j < m; ++j) {
    updated_edge_gradient.col(j) += aggregated_gradient.col(receivers[j]);
  }
  BackwardMlp(block.edge_mlp, hidden, latent, edge_mlp, &b.updated_edge_gradient,
              &gradient->edge_mlp, &b.edge_input_gradient, &b);
  const Map edge_input_gradient = b.edge_input_gradient.view();
  edge_gradient += edge_input_gradient.topRows(l);
  for (Eigen::Index j = 0; j < m; ++j) {
    node_gradient.col(senders[j]) += edge_input_gradient.col(j).segment(l, l);
    node_gradient.col(receivers[j]) += edge_input_gradient.col(j).tail(l);
  }
}

// The blocks of one stage in reverse order.
void BackwardBlocks(const GraphNetworkConfig& config,
                    const std::vector<BlockParameters<double>>& blocks,
                    const std::vector<int>& senders, const std::vector<int>& receivers,
                    const LevelPass& level, const std::vector<MlpActivations>& edge_mlps,
                    const std::vector<MlpActivations>& node_mlps, int level_index,
                    std::vector<BlockParameters<double>>* gradient, BackwardBuffers* buffers) {
  for (int k = static_cast<int>(blocks.size()) - 1; k >= 0; --k) {
    BackwardBlock(config, blocks[k], senders, receivers, level, edge_mlps[k], node_mlps[k],
                  &buffers->node_gradients[level_index], &buffers->edge_gradients[level_index],
                  &(*gradient)[k], buffers);
  }
}

// Mean restriction of nodes and edges from `finer` to `coarse` (as Restrict in graph_network.cc).
void ForwardRestriction(const CoarseLevel& level, const LevelPass& finer, LevelPass* coarse) {
  const ConstMap finer_nodes = finer.nodes.view();
  const ConstMap finer_edges = finer.edges.view();
  Map nodes = coarse->nodes.Resize(finer_nodes.rows(), level.num_nodes);
  Map edges = coarse->edges.Resize(finer_edges.rows(), level.num_edges());
  nodes.setZero();
  edges.setZero();
  for (Eigen::Index i = 0; i < finer_nodes.cols(); ++i) {
    nodes.col(level.parent[i]) += finer_nodes.col(i);
  }
  for (int c = 0; c < level.num_nodes; ++c) nodes.col(c) /= level.num_children[c];
  for (Eigen::Index j = 0; j < finer_edges.cols(); ++j) {
    if (level.edge_pair[j] >= 0) edges.col(2 * level.edge_pair[j]) += finer_edges.col(j);
  }
  for (size_t u = 0; u < level.pair_size.size(); ++u) {
    edges.col(2 * u) /= level.pair_size[u];
    edges.col(2 * u + 1) = edges.col(2 * u);
  }
}

// Adds the restriction's transpose of the coarse gradients to the finer gradients.
void BackwardRestriction(const CoarseLevel& level, const GrowingMatrix& coarse_node_gradient,
                         const GrowingMatrix& coarse_edge_gradient,
                         GrowingMatrix* finer_node_gradient, GrowingMatrix* finer_edge_gradient) {
  const ConstMap coarse_nodes = coarse_node_gradient.view();
  const ConstMap coarse_edges = coarse_edge_gradient.view();
  Map finer_nodes = finer_node_gradient->view();
  Map finer_edges = finer_edge_gradient->view();
  for (Eigen::Index i = 0; i < finer_nodes.cols(); ++i) {
    const int c = level.parent[i];
    finer_nodes.col(i) += coarse_nodes.col(c) / level.num_children[c];
  }
  for (Eigen::Index j = 0; j < finer_edges.cols(); ++j) {
    const int u = level.edge_pair[j];
    if (u < 0) continue;
    finer_edges.col(j) += (coarse_edges.col(2 * u) + coarse_edges.col(2 * u + 1)) /
                          level.pair_size[u];
  }
}

}  // namespace

void RunForwardPass(const GraphNetworkConfig& config,
                    const GraphNetworkParameters<double>& parameters, const Normalizer& normalizer,
                    const Graph& graph, ForwardPass* pass) {
  const int n = graph.num_nodes();
  const int m = graph.num_edges();
  const int l = config.latent_size;
  const Activation hidden = config.hidden_activation;
  const Activation latent = config.latent_activation;
  pass->node_encoder.values.resize(1);
  pass->edge_encoder.values.resize(1);
  Standardise(normalizer.node_inputs, graph.node_features, &pass->node_encoder.values[0]);
  Standardise(normalizer.edge_inputs, graph.edge_features, &pass->edge_encoder.values[0]);
  ForwardMlp(parameters.node_encoder, hidden, latent, &pass->node_encoder);
  ForwardMlp(parameters.edge_encoder, hidden, latent, &pass->edge_encoder);
  const GraphHierarchy* hierarchy = nullptr;
  if (config.is_multilevel()) {
    hierarchy = &pass->hierarchy.Get(n, graph.senders, graph.receivers,
                                     {config.max_num_levels, config.min_coarse_nodes});
  }
  const int depth = hierarchy != nullptr ? hierarchy->depth() : 0;
  if (static_cast<int>(pass->levels.size()) < depth + 1) pass->levels.resize(depth + 1);
  LevelPass& fine = pass->levels[0];
  fine.nodes.Resize(l, n) = pass->node_encoder.values.back().view();
  fine.edges.Resize(l, m) = pass->edge_encoder.values.back().view();
  ComputeInverseInDegree(graph.receivers, n, &fine.inverse_in_degree);
  ForwardBlocks(config, parameters.blocks, graph.senders, graph.receivers, &fine,
                &fine.down_edge_mlps, &fine.down_node_mlps);

  auto senders_of = [&](int k) -> const std::vector<int>& {
    return k == 0 ? graph.senders : hierarchy->levels[k - 1].senders;
  };
  auto receivers_of = [&](int k) -> const std::vector<int>& {
    return k == 0 ? graph.receivers : hierarchy->levels[k - 1].receivers;
  };
  for (int k = 1; k <= depth; ++k) {
    const CoarseLevel& level = hierarchy->levels[k - 1];
    LevelPass& coarse = pass->levels[k];
    ForwardRestriction(level, pass->levels[k - 1], &coarse);
    ComputeInverseInDegree(level.receivers, level.num_nodes, &coarse.inverse_in_degree);
    ForwardBlocks(config, parameters.coarse_blocks, level.senders, level.receivers, &coarse,
                  &coarse.down_edge_mlps, &coarse.down_node_mlps);
  }
  for (int k = depth; k >= 1; --k) {
    const CoarseLevel& level = hierarchy->levels[k - 1];
    LevelPass& finer = pass->levels[k - 1];
    const ConstMap coarse_nodes = std::as_const(pass->levels[k].nodes).view();
    Map finer_nodes = finer.nodes.view();
    finer.prolongation.values.resize(1);
    Map input = finer.prolongation.values[0].Resize(2 * l, finer_nodes.cols());
    input.topRows(l) = finer_nodes;
    for (Eigen::Index i = 0; i < finer_nodes.cols(); ++i) {
      input.col(i).tail(l) = coarse_nodes.col(level.parent[i]);
    }
    ForwardMlp(parameters.prolongation, hidden, latent, &finer.prolongation);
    finer_nodes += finer.prolongation.values.back().view();
    ForwardBlocks(config, parameters.up_blocks, senders_of(k - 1), receivers_of(k - 1), &finer,
                  &finer.up_edge_mlps, &finer.up_node_mlps);
  }

  const ConstMap nodes = std::as_const(fine.nodes).view();
  const ConstMap edges = std::as_const(fine.edges).view();
  pass->outputs.node.resize(config.node_output_size, n);
  pass->outputs.edge.resize(config.edge_output_size, m);
  if (config.node_output_size > 0) {
    pass->node_decoder.values.resize(1);
    pass->node_decoder.values[0].Resize(l, n) = nodes;
    ForwardMlp(parameters.node_decoder, hidden, config.output_activation, &pass->node_decoder);
    pass->outputs.node = pass->node_decoder.values.back().view().array().colwise() *
                         normalizer.node_output_norms.array();
  }
  if (config.edge_output_size > 0) {
    pass->edge_decoder.values.resize(1);
    pass->edge_decoder.values[0].Resize(l, m) = edges;
    ForwardMlp(parameters.edge_decoder, hidden, config.output_activation, &pass->edge_decoder);
    pass->outputs.edge = pass->edge_decoder.values.back().view().array().colwise() *
                         normalizer.edge_output_norms.array();
  }
}

void RunBackwardPass(const GraphNetworkConfig& config,
                     const GraphNetworkParameters<double>& parameters, const Normalizer& normalizer,
                     const Graph& graph, const ForwardPass& pass,
                     const GraphValues& output_gradient, GraphNetworkParameters<double>* gradient,
                     BackwardBuffers* buffers) {
  const int n = graph.num_nodes();
  const int m = graph.num_edges();
  const int l = config.latent_size;
  const Activation hidden = config.hidden_activation;
  const Activation latent = config.latent_activation;
  const GraphHierarchy* hierarchy = config.is_multilevel() ? &pass.hierarchy.hierarchy() : nullptr;
  const int depth = hierarchy != nullptr ? hierarchy->depth() : 0;
  BackwardBuffers& b = *buffers;
  if (static_cast<int>(b.node_gradients.size()) < depth + 1) {
    b.node_gradients.resize(depth + 1);
    b.edge_gradients.resize(depth + 1);
  }
  b.node_gradients[0].Resize(l, n).setZero();
  b.edge_gradients[0].Resize(l, m).setZero();
  // y = t .* norm, so d/dt = d/dy .* norm.
  if (config.node_output_size > 0) {
    b.decoder_gradient.Resize(config.node_output_size, n) =
        output_gradient.node.array().colwise() * normalizer.node_output_norms.array();
    BackwardMlp(parameters.node_decoder, hidden, config.output_activation, pass.node_decoder,
                &b.decoder_gradient, &gradient->node_decoder, &b.node_gradients[0], &b);
  }
  if (config.edge_output_size > 0) {
    b.decoder_gradient.Resize(config.edge_output_size, m) =
        output_gradient.edge.array().colwise() * normalizer.edge_output_norms.array();
    BackwardMlp(parameters.edge_decoder, hidden, config.output_activation, pass.edge_decoder,
                &b.decoder_gradient, &gradient->edge_decoder, &b.edge_gradients[0], &b);
  }

  auto senders_of = [&](int k) -> const std::vector<int>& {
    return k == 0 ? graph.senders : hierarchy->levels[k - 1].senders;
  };
  auto receivers_of = [&](int k) -> const std::vector<int>& {
    return k == 0 ? graph.receivers : hierarchy->levels[k - 1].receivers;
  };
  // Up the hierarchy's reverse: each level's up blocks, then its prolongation, which hands the
  // coarser level the gradient of its final latent nodes (its final edges are unused: zero).
  for (int k = 0; k < depth; ++k) {
    const CoarseLevel& level = hierarchy->levels[k];
    const LevelPass& finer = pass.levels[k];
    BackwardBlocks(config, parameters.up_blocks, senders_of(k), receivers_of(k), finer,
                   finer.up_edge_mlps, finer.up_node_mlps, k, &gradient->up_blocks, &b);
    // V = V_before + P([V_before; V_coarse(parent)]): the update receives V's gradient.
    Map node_gradient = b.node_gradients[k].view();
    b.updated_node_gradient.Resize(l, node_gradient.cols()) = node_gradient;
    BackwardMlp(parameters.prolongation, hidden, latent, finer.prolongation,
                &b.updated_node_gradient, &gradient->prolongation, &b.node_input_gradient, &b);
    const ConstMap input_gradient = std::as_const(b.node_input_gradient).view();
    node_gradient += input_gradient.topRows(l);
    Map coarse_gradient = b.node_gradients[k + 1].Resize(l, level.num_nodes);
    coarse_gradient.setZero();
    b.edge_gradients[k + 1].Resize(l, level.num_edges()).setZero();
    for (Eigen::Index i = 0; i < node_gradient.cols(); ++i) {
      coarse_gradient.col(level.parent[i]) += input_gradient.col(i).tail(l);
    }
  }
  // Down the hierarchy's reverse: coarse blocks, then the restriction back to the finer level.
  for (int k = depth; k >= 1; --k) {
    const CoarseLevel& level = hierarchy->levels[k - 1];
    const LevelPass& coarse = pass.levels[k];
    BackwardBlocks(config, parameters.coarse_blocks, level.senders, level.receivers, coarse,
                   coarse.down_edge_mlps, coarse.down_node_mlps, k, &gradient->coarse_blocks, &b);
    BackwardRestriction(level, b.node_gradients[k], b.edge_gradients[k], &b.node_gradients[k - 1],
                        &b.edge_gradients[k - 1]);
  }
  BackwardBlocks(config, parameters.blocks, graph.senders, graph.receivers, pass.levels[0],
                 pass.levels[0].down_edge_mlps, pass.levels[0].down_node_mlps, 0,
                 &gradient->blocks, &b);
  BackwardMlp(parameters.node_encoder, hidden, latent, pass.node_encoder, &b.node_gradients[0],
              &gradient->node_encoder, nullptr, &b);
  BackwardMlp(parameters.edge_encoder, hidden, latent, pass.edge_encoder, &b.edge_gradients[0],
              &gradient->edge_encoder, nullptr, &b);
}

double EvaluateLossAndGradient(const GraphNetworkConfig& config,
                               const GraphNetworkParameters<double>& parameters,
                               const Normalizer& normalizer, const Graph& graph,
                               const GraphValues& target, const Loss& loss, LossContext context,
                               GraphNetworkParameters<double>* gradient,
                               TrainingWorkspace* workspace) {
  ForwardPass& pass = workspace->pass;
  RunForwardPass(config, parameters, normalizer, graph, &pass);
  context.node_output_norms = &normalizer.node_output_norms;
  context.edge_output_norms = &normalizer.edge_output_norms;
  if (gradient == nullptr) return loss.Evaluate(pass.outputs, target, context, nullptr);
  GraphValues& output_gradient = workspace->output_gradient;
  const double value = loss.Evaluate(pass.outputs, target, context, &output_gradient);
  RunBackwardPass(config, parameters, normalizer, graph, pass, output_gradient, gradient,
                  &workspace->backward);
  return value;
}

double EvaluateLossAndGradient(const GraphNetworkConfig& config,
                               const GraphNetworkParameters<double>& parameters,
                               const Normalizer& normalizer, const Graph& graph,
                               const GraphValues& target, const Loss& loss, LossContext context,
                               GraphNetworkParameters<double>* gradient) {
  TrainingWorkspace workspace;
  return EvaluateLossAndGradient(config, parameters, normalizer, graph, target, loss, context,
                                 gradient, &workspace);
}

}  // namespace gnn
