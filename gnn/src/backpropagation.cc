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
  Map nodes = pass->nodes.Resize(l, n);
  Map edges = pass->edges.Resize(l, m);
  nodes = pass->node_encoder.values.back().view();
  edges = pass->edge_encoder.values.back().view();

  pass->inverse_in_degree.setZero(n);
  for (int j = 0; j < m; ++j) pass->inverse_in_degree(graph.receivers[j]) += 1.0;
  for (int i = 0; i < n; ++i) {
    double& d = pass->inverse_in_degree(i);
    d = d > 0.0 ? 1.0 / d : 0.0;
  }

  pass->block_edge_mlps.resize(config.num_blocks);
  pass->block_node_mlps.resize(config.num_blocks);
  for (int k = 0; k < config.num_blocks; ++k) {
    MlpActivations& edge_mlp = pass->block_edge_mlps[k];
    edge_mlp.values.resize(1);
    Map edge_input = edge_mlp.values[0].Resize(3 * l, m);
    edge_input.topRows(l) = edges;
    for (int j = 0; j < m; ++j) {
      edge_input.col(j).segment(l, l) = nodes.col(graph.senders[j]);
      edge_input.col(j).tail(l) = nodes.col(graph.receivers[j]);
    }
    ForwardMlp(parameters.blocks[k].edge_mlp, hidden, latent, &edge_mlp);
    const ConstMap updated_edges = std::as_const(edge_mlp.values.back()).view();

    MlpActivations& node_mlp = pass->block_node_mlps[k];
    node_mlp.values.resize(1);
    Map node_input = node_mlp.values[0].Resize(2 * l, n);
    node_input.topRows(l) = nodes;
    node_input.bottomRows(l).setZero();
    for (int j = 0; j < m; ++j) {
      node_input.col(graph.receivers[j]).tail(l) += updated_edges.col(j);
    }
    if (config.aggregation == Aggregation::kMean) {
      for (int i = 0; i < n; ++i) node_input.col(i).tail(l) *= pass->inverse_in_degree(i);
    }
    ForwardMlp(parameters.blocks[k].node_mlp, hidden, latent, &node_mlp);
    const ConstMap updated_nodes = std::as_const(node_mlp.values.back()).view();
    if (config.residual) {
      edges += updated_edges;
      nodes += updated_nodes;
    } else {
      edges = updated_edges;
      nodes = updated_nodes;
    }
  }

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
  BackwardBuffers& b = *buffers;
  b.node_gradient.Resize(l, n).setZero();
  b.edge_gradient.Resize(l, m).setZero();
  // y = t .* norm, so d/dt = d/dy .* norm.
  if (config.node_output_size > 0) {
    b.decoder_gradient.Resize(config.node_output_size, n) =
        output_gradient.node.array().colwise() * normalizer.node_output_norms.array();
    BackwardMlp(parameters.node_decoder, hidden, config.output_activation, pass.node_decoder,
                &b.decoder_gradient, &gradient->node_decoder, &b.node_gradient, &b);
  }
  if (config.edge_output_size > 0) {
    b.decoder_gradient.Resize(config.edge_output_size, m) =
        output_gradient.edge.array().colwise() * normalizer.edge_output_norms.array();
    BackwardMlp(parameters.edge_decoder, hidden, config.output_activation, pass.edge_decoder,
                &b.decoder_gradient, &gradient->edge_decoder, &b.edge_gradient, &b);
  }

  for (int k = config.num_blocks - 1; k >= 0; --k) {
    // V_{k+1} = V_k + V'_k (residual) or V'_k: the update receives the output's gradient.
    Map node_gradient = b.node_gradient.view();
    Map edge_gradient = b.edge_gradient.view();
    b.updated_node_gradient.Resize(l, n) = node_gradient;
    Map updated_edge_gradient = b.updated_edge_gradient.Resize(l, m);
    updated_edge_gradient = edge_gradient;
    if (!config.residual) {
      node_gradient.setZero();
      edge_gradient.setZero();
    }
    BackwardMlp(parameters.blocks[k].node_mlp, hidden, latent, pass.block_node_mlps[k],
                &b.updated_node_gradient, &gradient->blocks[k].node_mlp, &b.node_input_gradient,
                &b);
    Map node_input_gradient = b.node_input_gradient.view();
    node_gradient += node_input_gradient.topRows(l);
    auto aggregated_gradient = node_input_gradient.bottomRows(l);
    if (config.aggregation == Aggregation::kMean) {
      for (int i = 0; i < n; ++i) aggregated_gradient.col(i) *= pass.inverse_in_degree(i);
    }
    for (int j = 0; j < m; ++j) {
      updated_edge_gradient.col(j) += aggregated_gradient.col(graph.receivers[j]);
    }
    BackwardMlp(parameters.blocks[k].edge_mlp, hidden, latent, pass.block_edge_mlps[k],
                &b.updated_edge_gradient, &gradient->blocks[k].edge_mlp, &b.edge_input_gradient,
                &b);
    const Map edge_input_gradient = b.edge_input_gradient.view();
    edge_gradient += edge_input_gradient.topRows(l);
    for (int j = 0; j < m; ++j) {
      node_gradient.col(graph.senders[j]) += edge_input_gradient.col(j).segment(l, l);
      node_gradient.col(graph.receivers[j]) += edge_input_gradient.col(j).tail(l);
    }
  }
  BackwardMlp(parameters.node_encoder, hidden, latent, pass.node_encoder, &b.node_gradient,
              &gradient->node_encoder, nullptr, &b);
  BackwardMlp(parameters.edge_encoder, hidden, latent, pass.edge_encoder, &b.edge_gradient,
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
