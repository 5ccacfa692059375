// The rod's learned warm start: rod graph -> network -> dlambda guess (see the header).
#include "rod/rod_learned_warm_start.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include "gnn/model_file.h"

namespace rod {

void ToNetworkGraph(const RodGraph& rod_graph, gnn::Graph* graph) {
  graph->node_features = rod_graph.node_inputs.transpose().cast<float>();
  graph->edge_features = rod_graph.edge_inputs.transpose().cast<float>();
  graph->senders = rod_graph.senders;
  graph->receivers = rod_graph.receivers;
}

bool RodGraphEncoding::Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                              gnn::Graph* graph, std::string* error) {
  if (context_.model == nullptr || context_.state == nullptr) {
    *error = "no rod context: the rod learned warm start must be driven by RodSimulator";
    return false;
  }
  if (op.rows() != context_.model->num_constraint_rows()) {
    *error = "system has " + std::to_string(op.rows()) + " rows, the rod model " +
             std::to_string(context_.model->num_constraint_rows());
    return false;
  }
  // The base guesses are histories of first-iteration solutions: they belong to slot 0 only (a
  // network asked for later slots gets none, as on a first step).
  base_.resize(0);
  if (context_.outer_iteration == 0) base_guess_.Form(op, rhs, &base_);
  const RodGraph rod_graph =
      EncodeRodGraph(*context_.model, *context_.state, encoding_, &base_, &rhs);
  output_scale_ = rod_graph.output_scale;
  ToNetworkGraph(rod_graph, graph);
  encoded_model_ = context_.model;
  return true;
}

void RodGraphEncoding::Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator&,
                              const warmstart::Vector&, warmstart::Vector* guess) {
  // Edge j is joint j, whose six multipliers are rows 6j..6j+5 of the unknown.
  const bool correction = encoding_.has_base_guess() && base_.size() == guess->size();
  for (int j = 0; j < outputs.edge.cols(); ++j) {
    guess->segment<6>(6 * j) = output_scale_ * outputs.edge.col(j).cast<double>();
    if (correction) guess->segment<6>(6 * j) += base_.segment<6>(6 * j);
  }
}

void RodGraphEncoding::Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                               const warmstart::Vector& solution) {
  if (context_.outer_iteration == 0) base_guess_.Observe(op, rhs, solution);
}

void RodBaseGuess::Form(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                        warmstart::Vector* base) {
  base->resize(0);
  if (encoding_.target == RodTarget::kCorrectionToPrevious) {
    *base = previous_;
  } else if (encoding_.target == RodTarget::kCorrectionToProjection) {
    projection_.PredictGuess(op, rhs, base);
  }
}

void RodBaseGuess::Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                           const warmstart::Vector& solution) {
  if (encoding_.target == RodTarget::kCorrectionToPrevious) previous_ = solution;
  if (encoding_.target == RodTarget::kCorrectionToProjection) {
    projection_.ObserveSolution(op, rhs, solution);
  }
}

void RodBaseGuess::Reset() {
  previous_.resize(0);
  projection_.Reset();
}

bridge::EncodingShape RodEncodingShape(const RodEncoding& encoding) {
  return {RodGraph::kNodeInputSize, encoding.edge_input_size(), RodGraph::kNodeOutputSize,
          RodGraph::kEdgeOutputSize};
}

bool RodCorrectionNetwork::Predict(const RodModel& model, const RodState& state,
                                   std::vector<Vector6>* correction) {
  const auto start = std::chrono::steady_clock::now();
  ToNetworkGraph(EncodeRodGraph(model, state, model_.encoding), &graph_);
  std::string error;
  const bool ok = gnn::ValidateGraph(*model_.network, graph_, &error);
  if (ok) model_.network->Predict(graph_, &workspace_, &outputs_);
  inference_seconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!ok || !outputs_.node.allFinite()) return false;
  correction->resize(static_cast<size_t>(outputs_.node.cols()));
  for (Eigen::Index s = 0; s < outputs_.node.cols(); ++s) {
    (*correction)[s] = outputs_.node.col(s).cast<double>();
  }
  return true;
}

RodNetwork LoadRodNetwork(const std::string& path, std::string* error) {
  RodNetwork model;
  std::optional<gnn::GraphNetwork> network;
  if (!gnn::TryLoadModel(path, &network, error)) return model;
  const nlohmann::json& metadata = network->metadata();
  RodEncoding encoding;
  std::string encoding_error;
  if (!RodEncoding::FromJson(metadata.is_object() && metadata.contains("rod_encoding")
                                 ? metadata["rod_encoding"]
                                 : nlohmann::json(),
                             &encoding, &encoding_error)) {
    *error = path + ": metadata." + encoding_error;
    return model;
  }
  std::string shape_error;
  if (!bridge::NetworkFitsShape(*network, RodEncodingShape(encoding), &shape_error)) {
    *error = path + ": " + shape_error + " (rod encoding " + encoding.ToJson().dump() + ")";
    return model;
  }
  model.network = std::make_shared<const gnn::GraphNetwork>(std::move(*network));
  model.encoding = encoding;
  return model;
}

RodLearnedWarmStart::RodLearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                                         int learned_outer_iterations, const RodEncoding& encoding)
    : learned_outer_iterations_(std::max(1, learned_outer_iterations)),
      encoding_(std::make_shared<RodGraphEncoding>(encoding)),
      learned_(std::move(network), encoding_) {}

void RodLearnedWarmStart::DoPredictGuess(const warmstart::LinearOperator& op,
                                         const warmstart::Vector& rhs, warmstart::Vector* guess) {
  const int slot = encoding_->context().outer_iteration;
  if (slot >= learned_outer_iterations_) {
    if (warmstart::WarmStart* later = LaterSlot(slot)) {
      later->PredictGuess(op, rhs, guess);
      return;
    }
    ++num_zero_guesses_;
    return;  // the zero guess
  }
  // The inner warm start's safeguard only checks size and finiteness; this one's public entry
  // applies the configured safeguard (e.g. energy-optimal scaling) on top.
  if (combined_ != nullptr) {
    combined_->PredictGuess(op, rhs, guess);
  } else {
    learned_.PredictGuess(op, rhs, guess);
  }
}

bool RodLearnedWarmStart::SetLaterSlots(const warmstart::ClassicalWarmStartOptions& options,
                                        std::string* error) {
  if (!options.IsValid(error)) return false;
  later_options_ = options;
  later_slots_.clear();
  return true;
}

warmstart::WarmStart* RodLearnedWarmStart::LaterSlot(int slot) {
  if (!later_options_.has_value() || later_options_->type == warmstart::WarmStartType::kZero) {
    return nullptr;
  }
  if (later_slots_.size() <= static_cast<size_t>(slot)) later_slots_.resize(slot + 1);
  if (later_slots_[slot] == nullptr) {
    std::string error;  // the options were validated in SetLaterSlots
    later_slots_[slot] = warmstart::CreateClassicalWarmStart(*later_options_, &error);
  }
  return later_slots_[slot].get();
}

bool RodLearnedWarmStart::CombineWithClassical(const warmstart::ClassicalWarmStartOptions& options,
                                               std::string* error) {
  std::unique_ptr<warmstart::WarmStart> companion =
      warmstart::CreateClassicalWarmStart(options, error);
  if (companion == nullptr) return false;
  companion_ = std::move(companion);
  combined_ = std::make_unique<warmstart::GalerkinCombinationWarmStart>(
      std::vector<warmstart::WarmStart*>{&learned_, companion_.get()});
  return true;
}

void RodLearnedWarmStart::DoObserveSolution(const warmstart::LinearOperator& op,
                                            const warmstart::Vector& rhs,
                                            const warmstart::Vector& solution) {
  const int slot = encoding_->context().outer_iteration;
  if (slot >= learned_outer_iterations_) {
    if (warmstart::WarmStart* later = LaterSlot(slot)) later->ObserveSolution(op, rhs, solution);
  }
  // The companion keeps the first slot's history only; the encoding filters by slot itself.
  if (combined_ != nullptr && slot == 0) {
    combined_->ObserveSolution(op, rhs, solution);
  } else {
    learned_.ObserveSolution(op, rhs, solution);
  }
}

}  // namespace rod
