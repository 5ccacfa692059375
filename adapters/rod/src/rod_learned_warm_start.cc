// The rod's learned warm start: rod graph -> network -> dlambda guess (see the header).
#include "rod/rod_learned_warm_start.h"

#include <algorithm>

namespace rod {

void ToNetworkGraph(const RodGraph& rod_graph, gnn::Graph* graph) {
  graph->node_features = rod_graph.node_inputs.transpose().cast<float>();
  graph->edge_features = rod_graph.edge_inputs.transpose().cast<float>();
  graph->senders = rod_graph.senders;
  graph->receivers = rod_graph.receivers;
}

bool RodGraphEncoding::Encode(const warmstart::LinearOperator& op, const warmstart::Vector&,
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
  ToNetworkGraph(EncodeRodGraph(*context_.model, *context_.state), graph);
  encoded_model_ = context_.model;
  return true;
}

void RodGraphEncoding::Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator&,
                              const warmstart::Vector&, warmstart::Vector* guess) {
  // Edge j is joint j, whose six multipliers are rows 6j..6j+5 of the unknown.
  for (int j = 0; j < outputs.edge.cols(); ++j) {
    guess->segment<6>(6 * j) = outputs.edge.col(j).cast<double>();
  }
}

RodLearnedWarmStart::RodLearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                                         int learned_outer_iterations)
    : learned_outer_iterations_(std::max(1, learned_outer_iterations)),
      encoding_(std::make_shared<RodGraphEncoding>()),
      learned_(std::move(network), encoding_) {}

void RodLearnedWarmStart::DoPredictGuess(const warmstart::LinearOperator& op,
                                         const warmstart::Vector& rhs, warmstart::Vector* guess) {
  if (encoding_->context().outer_iteration >= learned_outer_iterations_) {
    ++num_zero_guesses_;
    return;  // the zero guess
  }
  // The inner warm start's safeguard only checks size and finiteness; this one's public entry
  // applies the configured safeguard (e.g. energy-optimal scaling) on top.
  learned_.PredictGuess(op, rhs, guess);
}

void RodLearnedWarmStart::DoObserveSolution(const warmstart::LinearOperator& op,
                                            const warmstart::Vector& rhs,
                                            const warmstart::Vector& solution) {
  learned_.ObserveSolution(op, rhs, solution);
}

}  // namespace rod
