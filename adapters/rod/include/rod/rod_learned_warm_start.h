// The learned warm start for rods (COPINGNet, the paper's Eq. 1-2): the rod graph encoding of
// rod_graph.h fed to a gnn::GraphNetwork through the bridge, with the predicted dlambda (edge
// outputs, one 6-vector per joint) as the initial guess of the projection solve.
//
// Design note. The simulator hands the current state to the warm start before every prediction
// (RodContextConsumer); RodGraphEncoding turns it into the network's graph and the edge outputs
// back into dlambda in joint order, which is the unknown's ordering. The paper predicts for every
// outer iteration, but the network does not know which one it is in: by the second outer
// iteration the correction is orders of magnitude smaller than the first (performance_notes.md),
// so a network trained on first iterations would be a poor guess there. `learned_outer_iterations`
// limits the network to the first slots; later slots get the zero guess. Every guess passes the
// safeguard of WarmStart::PredictGuess like any other.
#pragma once

#include <memory>
#include <string>

#include "bridge/learned_warm_start.h"
#include "rod/rod_graph.h"
#include "rod/rod_simulator.h"

namespace rod {

/// The feature sizes of the rod encoding, for bridge::LoadNetworkFor.
inline constexpr bridge::EncodingShape kRodEncodingShape{
    RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize, RodGraph::kNodeOutputSize,
    RodGraph::kEdgeOutputSize};

/// Converts the rod encoding to the network's graph type (features as float columns).
void ToNetworkGraph(const RodGraph& rod_graph, gnn::Graph* graph);

class RodGraphEncoding final : public bridge::GraphEncoding {
 public:
  std::string Name() const override { return "rod"; }
  void SetContext(const RodStepContext& context) { context_ = context; }
  const RodStepContext& context() const { return context_; }
  bool Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs, gnn::Graph* graph,
              std::string* error) override;
  void Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator& op,
              const warmstart::Vector& rhs, warmstart::Vector* guess) override;
  /// Edge inputs are the model's (rest Darboux vector, moduli): constant for one model.
  bool EdgeInputsUnchanged() const override { return encoded_model_ == context_.model; }

 private:
  RodStepContext context_;
  const RodModel* encoded_model_ = nullptr;
};

/// A LearnedWarmStart that receives the rod context from RodSimulator.
class RodLearnedWarmStart final : public warmstart::WarmStart, public RodContextConsumer {
 public:
  /// Outer iterations 0 .. learned_outer_iterations - 1 use the network (>= 1); later ones
  /// get the zero guess (counted in num_zero_guesses).
  RodLearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                      int learned_outer_iterations = 1);
  std::string Name() const override { return learned_.Name(); }
  void SetRodContext(const RodStepContext& context) override { encoding_->SetContext(context); }
  const bridge::LearnedWarmStartStatistics& statistics() const { return learned_.statistics(); }
  /// The network outputs of the last inference (dp per node, dlambda per edge).
  const gnn::GraphOutputs& last_outputs() const { return learned_.last_outputs(); }
  int num_zero_guesses() const { return num_zero_guesses_; }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override;
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override;
  void DoReset() override { learned_.Reset(); }

 private:
  int learned_outer_iterations_;
  int num_zero_guesses_ = 0;
  std::shared_ptr<RodGraphEncoding> encoding_;
  bridge::LearnedWarmStart learned_;
};

}  // namespace rod
