// The learned warm start for rods (COPINGNet, the paper's Eq. 1-2): the rod graph encoding of
// rod_graph.h fed to a gnn::GraphNetwork through the bridge, with the predicted dlambda (edge
// outputs, one 6-vector per joint) as the initial guess of the projection solve.
//
// Design note. The rod state a prediction needs travels with the system being solved: the step's
// ProjectionSystem carries its RodStepContext (RodContextOf), which RodGraphEncoding turns into
// the network's graph; the edge outputs go back into the unknown by key, edge j into the block of
// joint j (other rows, e.g. contacts, get zero). The paper predicts for every outer iteration, but
// the network does not know which one it is in: by the second outer iteration the correction is
// orders of magnitude smaller than the first (the prototype measured 4e-8 and 6e-14 of the
// step's total for outer iterations 2 and 3 of a 40-segment rod), so the network serves the first
// outer iteration and classical guesses the later ones, composed by
// warmstart::OuterIterationWarmStart (MakeLearnedWarmStart). Every guess passes the safeguard of
// WarmStart::PredictGuess like any other. Optionally (OuterIterationSet::kAll) the network serves
// every outer iteration, one RodLearnedWarmStart per slot: each forms its base guess from its own
// slot's earlier solutions (the classical guess that slot would otherwise get) and, with the
// residual input, sees that iteration's own residual; an encoding with scale_by_residual
// (rod_graph.h) makes the later iterations' small right-hand sides O(1) for the network.
#pragma once

#include <memory>
#include <optional>
#include <vector>
#include <string>

#include "bridge/learned_warm_start.h"
#include "warmstart/classical_warm_starts.h"
#include "rod/rod_graph.h"
#include "rod/rod_simulator.h"
#include "rod/step_context.h"

namespace rod {

/// The feature sizes of the paper's rod encoding, for bridge::LoadNetworkFor.
inline constexpr bridge::EncodingShape kRodEncodingShape{
    RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize, RodGraph::kNodeOutputSize,
    RodGraph::kEdgeOutputSize};
/// The feature sizes of `encoding`.
bridge::EncodingShape RodEncodingShape(const RodEncoding& encoding);

/// A rod model file: the network and the encoding it was trained with (its metadata's
/// "rod_encoding"). Null with the file and the problem named in *error if it does not load, if the
/// encoding is unknown or if the network does not fit it.
struct RodNetwork {
  std::shared_ptr<const gnn::GraphNetwork> network;
  RodEncoding encoding;
};
RodNetwork LoadRodNetwork(const std::string& path, std::string* error);

/// Converts the rod encoding to the network's graph type (features as float columns).
void ToNetworkGraph(const RodGraph& rod_graph, gnn::Graph* graph);

/// The block of `system` that holds joint j's six rows, per joint of `model` (kJoint keys). False
/// with the first joint that has no rows named in *error.
bool FindJointBlocks(const ProjectionSystem& system, const RodModel& model,
                     std::vector<int>* joint_blocks, std::string* error);

/// The residual input of RodEncoding::residual_input, the one function the encoder at run time
/// (RodGraphEncoding) and the data set's recorder both call: per joint j (block
/// joint_blocks[j]), D_j^{-1} (b - S x_base)_j, D_j the block's 6x6 diagonal block of S,
/// into `features` (6 per joint, joint order). A `base` not of S's size (empty: no base yet)
/// means x_base = 0, r = b. Costs one S x product (skipped for an empty base) and one 6x6 Cholesky
/// solve per joint; a block whose Cholesky fails (not positive definite: a bug upstream) gets
/// zeros. `residual` is scratch (S's size after the call), kept by the caller so that repeated
/// calls do not allocate.
void ScaledBaseResidual(const ProjectionSystem& system, const warmstart::Vector& rhs,
                        const warmstart::Vector& base, const std::vector<int>& joint_blocks,
                        warmstart::Vector* residual, Eigen::VectorXd* features);

/// The base guess of the correction targets (RodEncoding::has_base_guess): the previous step's
/// first-iteration solution, or the projection(4) guess over the earlier ones, formed for the
/// system about to be solved. RodGraphEncoding (run time) and the training-data recorder share
/// it, so the data's base is the run time's by construction. Feed it first-iteration solutions
/// only.
class RodBaseGuess {
 public:
  explicit RodBaseGuess(const RodEncoding& encoding) : encoding_(encoding) {}
  /// The base for (op, rhs); empty if the target has none or nothing was observed yet.
  void Form(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
            warmstart::Vector* base);
  void Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::Vector& solution);
  void Reset();

 private:
  RodEncoding encoding_;
  warmstart::Vector previous_;
  warmstart::ProjectionWarmStart projection_{4};
};

class RodGraphEncoding final : public bridge::GraphEncoding {
 public:
  explicit RodGraphEncoding(const RodEncoding& encoding = RodEncoding::Paper())
      : encoding_(encoding), base_guess_(encoding) {}
  std::string Name() const override { return "rod"; }
  const RodEncoding& encoding() const { return encoding_; }
  bool Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs, gnn::Graph* graph,
              std::string* error) override;
  void Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator& op,
              const warmstart::Vector& rhs, warmstart::Vector* guess) override;
  /// Edge inputs are the model's (rest Darboux vector, moduli) and, with the correction or the
  /// rhs-scaled target or the residual input, the previous multipliers, b or the residual, which
  /// change every solve.
  bool EdgeInputsUnchanged() const override {
    return encoding_.target == RodTarget::kMultipliers && !encoding_.residual_input &&
           encoded_model_ != nullptr && encoded_model_ == last_model_;
  }
  /// Keeps the first outer iteration's solution for the next step's base guess (every outer
  /// iteration's, with set_every_outer_iteration).
  void Observe(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
               const warmstart::Vector& solution) override;
  void Reset() override { base_guess_.Reset(); }
  /// false (default): the base guess is formed and observed in outer iteration 0 only, later
  /// iterations get none. true: in every outer iteration it is asked about, from the solutions of
  /// the iterations it was asked about before (one instance per slot keeps one history per
  /// outer iteration, as the classical slots do).
  void set_every_outer_iteration(bool every) { every_outer_iteration_ = every; }

 private:
  RodEncoding encoding_;
  RodBaseGuess base_guess_;    // over first-iteration solutions (or every_outer_iteration_'s)
  bool every_outer_iteration_ = false;
  warmstart::Vector base_;     // the base guess of the last encoding
  double output_scale_ = 1.0;   // beta of the last encoding (rhs-scaled target)
  warmstart::Vector residual_;        // b - S x_base (residual input)
  Eigen::VectorXd residual_features_;  // D_j^{-1} r_j per joint (residual input)
  std::vector<int> joint_blocks_;      // block of joint j in the last system
  const RodModel* encoded_model_ = nullptr;  // of the encoding before the last
  const RodModel* last_model_ = nullptr;     // of the last encoding
  std::vector<int> joint_offsets_;           // row of joint j's block in the last system
};

/// The network's node outputs as segment corrections dp (dx, world rotation vector) for a state:
/// the guess of solvers over positions (the Ceres step's predicted_correction start) and of the end-to-end mode.
/// Inputs that need a solve (previous multipliers, b, the residual input) are encoded as zeros,
/// as on a first step.
class RodCorrectionNetwork {
 public:
  explicit RodCorrectionNetwork(const RodNetwork& model) : model_(model) {}
  /// False (correction untouched) if the graph does not fit the network or an output is not
  /// finite.
  bool Predict(const RodModel& model, const RodState& state, std::vector<Vector6>* correction);
  double inference_seconds() const { return inference_seconds_; }

 private:
  RodNetwork model_;
  gnn::InferenceWorkspace workspace_;
  gnn::Graph graph_;
  gnn::GraphOutputs outputs_;
  double inference_seconds_ = 0;
};

/// The network's guess for the projection system it is asked about (a ProjectionSystem driven by
/// a step; other operators get the zero guess, counted as encoding failures), optionally combined
/// with a classical guess. Meant for the first outer iteration (MakeLearnedWarmStart).
class RodLearnedWarmStart final : public warmstart::WarmStart {
 public:
  explicit RodLearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                               const RodEncoding& encoding = RodEncoding::Paper());
  /// From a loaded model file (network and encoding).
  explicit RodLearnedWarmStart(const RodNetwork& model)
      : RodLearnedWarmStart(model.network, model.encoding) {}
  std::string Name() const override {
    return combined_ != nullptr ? combined_->Name() : learned_.Name();
  }
  /// Combines the network's guess with a classical one into the best guess of their span in the
  /// energy norm (warmstart::GalerkinCombinationWarmStart). False with *error for invalid options
  /// (nothing changes then).
  bool CombineWithClassical(const warmstart::ClassicalWarmStartOptions& options,
                            std::string* error);
  /// See RodGraphEncoding::set_every_outer_iteration.
  void set_every_outer_iteration(bool every) { encoding_->set_every_outer_iteration(every); }
  const bridge::LearnedWarmStartStatistics& statistics() const { return learned_.statistics(); }
  /// The network outputs of the last inference (dp per node, dlambda per edge).
  const gnn::GraphOutputs& last_outputs() const { return learned_.last_outputs(); }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override;
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override;
  void DoReset() override {
    learned_.Reset();
    if (companion_ != nullptr) companion_->Reset();
  }

 private:
  std::shared_ptr<RodGraphEncoding> encoding_;
  bridge::LearnedWarmStart learned_;
  std::unique_ptr<warmstart::WarmStart> companion_;
  std::unique_ptr<warmstart::GalerkinCombinationWarmStart> combined_;
};

/// The warm start of a step with a learned guess: outer iteration 0 the network (with the
/// safeguard `safeguard`, combined with a classical `combine_with` when given), the later ones
/// each a classical warm start of `later`. With `served` = kAll every one of the
/// num_outer_iterations slots is the network, each with the same safeguard and combination and
/// its own history (set_every_outer_iteration); `later` is then unused. nullptr with *error for
/// invalid options, and for a network that predicts the step's start
/// (RodEncoding::predicts_step; the error names rod_encoding.target).
std::unique_ptr<warmstart::OuterIterationWarmStart> MakeLearnedWarmStart(
    const RodNetwork& network, const warmstart::SafeguardOptions& safeguard,
    const warmstart::ClassicalWarmStartOptions& later, int num_outer_iterations,
    const warmstart::ClassicalWarmStartOptions* combine_with, std::string* error,
    OuterIterationSet served = OuterIterationSet::kFirst);

/// Whether a model of `encoding` serves the role asked for: the step's start (`step_start`
/// true; RodEncoding::predicts_step) or the guess of an outer iteration's solve (false). False
/// with rod_encoding.target, its value and the flag of the other role named in *error.
bool CheckNetworkRole(const RodEncoding& encoding, bool step_start, std::string* error);

/// The learned whole-step start (RodSimulator::set_step_start_predictor): the network of a
/// model whose encoding predicts the step's final multipliers (target
/// step_correction_to_previous), asked once per step for the first outer iteration's system at
/// the prediction; its base is the last final multipliers it observed. No safeguard beyond the
/// public entry's size and finiteness checks: the step's merit check is the safeguard. nullptr
/// with *error (naming rod_encoding.target) for a model that predicts an outer iteration's solve.
std::unique_ptr<RodLearnedWarmStart> MakeLearnedStepStart(const RodNetwork& network,
                                                          std::string* error);

}  // namespace rod
