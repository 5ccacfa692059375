// The rod's learned warm start: rod graph -> network -> dlambda guess (see the header).
#include "rod/rod_learned_warm_start.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include <Eigen/Cholesky>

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
  const RodStepContext* context = RodContextOf(op);
  if (context == nullptr || context->state == nullptr) {
    *error = "no rod context: the rod learned warm start needs a rod::ProjectionSystem driven by "
             "a step";
    return false;
  }
  const auto& system = static_cast<const ProjectionSystem&>(op);
  const RodModel& model = *context->model;
  // Edge j (joint j) must have a block of the system: the network predicts joints only.
  if (!FindJointBlocks(system, model, &joint_blocks_, error)) return false;
  joint_offsets_.resize(joint_blocks_.size());
  for (size_t j = 0; j < joint_blocks_.size(); ++j) {
    joint_offsets_[j] = system.block_offset(joint_blocks_[j]);
  }
  // The base guesses are histories of first-iteration solutions: they belong to outer iteration
  // 0 only (a network asked for later ones gets none, as on a first step), unless this encoding
  // serves one slot of every outer iteration (its history is then that slot's).
  base_.resize(0);
  if (context->outer_iteration == 0 || every_outer_iteration_) base_guess_.Form(op, rhs, &base_);
  // The residual input's S x product is part of the guess's time (encoding).
  if (encoding_.residual_input) {
    ScaledBaseResidual(system, rhs, base_, joint_blocks_, &residual_, &residual_features_);
  }
  const RodGraph rod_graph = EncodeRodGraph(model, *context->state, encoding_, &base_, &rhs,
                                            &residual_features_);
  output_scale_ = rod_graph.output_scale;
  ToNetworkGraph(rod_graph, graph);
  encoded_model_ = last_model_;
  last_model_ = context->model;
  return true;
}

void RodGraphEncoding::Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator&,
                              const warmstart::Vector&, warmstart::Vector* guess) {
  // Edge j is joint j, whose six multipliers are the rows of its block; rows of other blocks
  // (contacts) keep the zero guess.
  const bool correction = encoding_.has_base_guess() && base_.size() == guess->size();
  for (int j = 0; j < outputs.edge.cols(); ++j) {
    const int offset = joint_offsets_[j];
    guess->segment<6>(offset) = output_scale_ * outputs.edge.col(j).cast<double>();
    if (correction) guess->segment<6>(offset) += base_.segment<6>(offset);
  }
}

void RodGraphEncoding::Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                               const warmstart::Vector& solution) {
  const RodStepContext* context = RodContextOf(op);
  // A step start observes only what the projection hands it: each step's final multipliers.
  if (context != nullptr &&
      (context->outer_iteration == 0 || every_outer_iteration_ || encoding_.predicts_step())) {
    base_guess_.Observe(op, rhs, solution);
  }
}

bool FindJointBlocks(const ProjectionSystem& system, const RodModel& model,
                     std::vector<int>* joint_blocks, std::string* error) {
  joint_blocks->assign(model.num_joints(), -1);
  for (int b = 0; b < system.num_blocks(); ++b) {
    const ConstraintBlock& block = system.blocks()[b];
    if (block.key.kind == ConstraintKind::kJoint &&
        block.key.first < static_cast<std::uint32_t>(model.num_joints())) {
      (*joint_blocks)[block.key.first] = b;
    }
  }
  for (int j = 0; j < model.num_joints(); ++j) {
    if ((*joint_blocks)[j] < 0) {
      *error = "joint " + std::to_string(j) + " has no rows in the system";
      return false;
    }
  }
  return true;
}

void ScaledBaseResidual(const ProjectionSystem& system, const warmstart::Vector& rhs,
                        const warmstart::Vector& base, const std::vector<int>& joint_blocks,
                        warmstart::Vector* residual, Eigen::VectorXd* features) {
  residual->resize(rhs.size());
  if (base.size() == rhs.size()) {
    system.Apply(base, *residual);
    *residual = rhs - *residual;
  } else {
    *residual = rhs;
  }
  const int m = static_cast<int>(joint_blocks.size());
  features->resize(6 * m);
  for (int j = 0; j < m; ++j) {
    const int b = joint_blocks[j];
    const Eigen::LLT<Matrix6> cholesky(system.diagonal_blocks()[b]);
    if (cholesky.info() == Eigen::Success) {
      features->segment<6>(6 * j) = cholesky.solve(residual->segment<6>(system.block_offset(b)));
    } else {
      features->segment<6>(6 * j).setZero();
    }
  }
}

void RodBaseGuess::Form(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                        warmstart::Vector* base) {
  base->resize(0);
  if (encoding_.target == RodTarget::kCorrectionToPrevious ||
      encoding_.target == RodTarget::kStepCorrectionToPrevious) {
    *base = previous_;
  } else if (encoding_.target == RodTarget::kCorrectionToProjection) {
    projection_.PredictGuess(op, rhs, base);
  }
}

void RodBaseGuess::Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                           const warmstart::Vector& solution) {
  if (encoding_.target == RodTarget::kCorrectionToPrevious ||
      encoding_.target == RodTarget::kStepCorrectionToPrevious) {
    previous_ = solution;
  }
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
  if (!gnn::LoadModel(path, &network, error)) return model;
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
                                         const RodEncoding& encoding)
    : encoding_(std::make_shared<RodGraphEncoding>(encoding)),
      learned_(std::move(network), encoding_) {}

void RodLearnedWarmStart::DoPredictGuess(const warmstart::LinearOperator& op,
                                         const warmstart::Vector& rhs, warmstart::Vector* guess) {
  // The inner warm start's safeguard only checks size and finiteness; this one's public entry
  // applies the configured safeguard (e.g. energy-optimal scaling) on top.
  if (combined_ != nullptr) {
    combined_->PredictGuess(op, rhs, guess);
  } else {
    learned_.PredictGuess(op, rhs, guess);
  }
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
  if (combined_ != nullptr) {
    combined_->ObserveSolution(op, rhs, solution);
  } else {
    learned_.ObserveSolution(op, rhs, solution);
  }
}

std::unique_ptr<warmstart::OuterIterationWarmStart> MakeLearnedWarmStart(
    const RodNetwork& network, const warmstart::SafeguardOptions& safeguard,
    const warmstart::ClassicalWarmStartOptions& later, int num_outer_iterations,
    const warmstart::ClassicalWarmStartOptions* combine_with, std::string* error,
    OuterIterationSet served) {
  if (network.network == nullptr) {
    if (error != nullptr) *error = "no network";
    return nullptr;
  }
  if (!CheckNetworkRole(network.encoding, /*step_start=*/false, error)) return nullptr;
  const bool every = served == OuterIterationSet::kAll;
  auto make_learned = [&]() -> std::unique_ptr<RodLearnedWarmStart> {
    auto learned = std::make_unique<RodLearnedWarmStart>(network);
    learned->set_safeguard_options(safeguard);
    learned->set_every_outer_iteration(every);
    if (combine_with != nullptr && !learned->CombineWithClassical(*combine_with, error)) {
      return nullptr;
    }
    return learned;
  };
  std::vector<std::unique_ptr<warmstart::WarmStart>> slots;
  slots.push_back(make_learned());
  if (slots.back() == nullptr) return nullptr;
  for (int k = 1; k < num_outer_iterations; ++k) {
    if (every) {
      slots.push_back(make_learned());
    } else {
      slots.push_back(warmstart::CreateClassicalWarmStart(later, error));
    }
    if (slots.back() == nullptr) return nullptr;
  }
  return std::make_unique<warmstart::OuterIterationWarmStart>(std::move(slots));
}

bool CheckNetworkRole(const RodEncoding& encoding, bool step_start, std::string* error) {
  if (encoding.predicts_step() == step_start) return true;
  if (error != nullptr) {
    *error = std::string("rod_encoding.target: '") + RodTargetToString(encoding.target) + "' " +
             (step_start ? "predicts the solve of an outer iteration (rodsim --model, evaluate "
                           "--models); the step's start needs 'step_correction_to_previous'"
                         : "predicts the step's final multipliers, the step's start (rodsim "
                           "--step-model, evaluate --step-models), not the guess of an outer "
                           "iteration's solve");
  }
  return false;
}

std::unique_ptr<RodLearnedWarmStart> MakeLearnedStepStart(const RodNetwork& network,
                                                          std::string* error) {
  if (network.network == nullptr) {
    if (error != nullptr) *error = "no network";
    return nullptr;
  }
  if (!CheckNetworkRole(network.encoding, /*step_start=*/true, error)) return nullptr;
  // No safeguard beyond size and finiteness: the step's merit check is the safeguard, and an
  // energy-optimal scaling in the first system would rescale the non-linear part as well.
  return std::make_unique<RodLearnedWarmStart>(network);
}

}  // namespace rod
