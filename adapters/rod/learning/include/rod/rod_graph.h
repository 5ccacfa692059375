// The paper's graph encoding of a rod scene (Section 3.1): nodes are segments, edges are joints.
// Node inputs (14): x (3), q (4, w x y z), r, rho, l, alpha (arc-length position in [0, 1]) and
// the flags f0 (segment free), f1 (rod's first segment free), f2 (rod's last segment free), each
// 1 if free and 0 if fixed. Edge inputs (5): rest Darboux vector (3), E, G (raw Pa; a network
// normalises them). Outputs: dp (6) per node, dlambda (6) per edge, so the edges' outputs are
// exactly the unknowns of the projection system in joint order.
//
// Design note. Two choices are options (RodEncoding) because the paper's recipe does not pay on
// its own (docs/learned_warm_start.md):
// - the frame of x: the world frame (the paper) or relative to the rod's first segment, which
//   makes the prediction invariant to translating the whole scene (orientations stay in the
//   world frame: gravity fixes a direction, so rotating a scene is not a symmetry of the step);
// - the target: dlambda itself (the paper) or the correction to the previous step's converged
//   first-iteration multipliers, which are then appended to the edge inputs (6 more, 11 in all).
//   The guess is previous + predicted correction: the network learns a small change on top of
//   the best cheap classical guess instead of the whole, badly scaled answer.
// - or the correction to the projection guess (warmstart::ProjectionWarmStart over the last four
//   first-iteration solutions, formed for the system at hand), the best classical guess here:
//   the projection guess is appended to the edge inputs and the network learns what it misses;
// - or the target scaled by the system's right-hand side: b = -(C + alpha_tilde lambda) of the
//   projection system, divided by beta = max |b_i|, is appended to the edge inputs (6 more) and
//   the network predicts dlambda / beta. The solution is linear in b, so this target does not
//   change with the load's size, and the constraint violation that b carries, invisible in
//   positions of metres stored as floats, becomes an input.
// - and, with any target, the residual input (residual_input): per joint j the base guess's
//   residual r = b - S x_base (x_base the target's base guess, zero if it has none) scaled by
//   the joint's own 6x6 diagonal block of S, D_j^{-1} r_j, appended as the last six edge inputs.
//   It is what one block-Jacobi step would add to x_base (a preconditioner applied once): in the
//   units of dlambda, the same for every joint whatever its stiffness, and it carries what the
//   base misses, which neither positions nor x_base show. Block-Jacobi rather than Jacobi
//   (diag(S)^{-1} r) because a joint's six rows couple strongly (stretch and bend share its
//   segments) and the data sets keep exactly these blocks. Costs one S x product per prediction.
// - and, with the residual input, optionally a per-sample scale (scale_by_residual): the target
//   and the residual input are divided by s = max_j |D_j^{-1} r_j|, the largest entry of the
//   residual input, and the guess is the base plus s times the output. A network that serves
//   every outer iteration (rod_learned_warm_start.h) sees right-hand sides from 1 down to 1e-4 of
//   the first iteration's, and a max-abs normaliser over such a data set leaves the later
//   iterations' targets 1e-2..1e-4 of its scale, where the float network's output carries no
//   digits. The correction x* - x_base = S^{-1} r is linear in r, so dividing r and the target
//   by the same s makes every sample's target O(1) and leaves their relation unchanged; s is
//   known at run time (it comes from r, not from x*). The base guess's own inputs (5..10) stay
//   in the units of dlambda: how large the base is tells an outer iteration from another.
// - or the step's whole correction (step_correction_to_previous): the network predicts the
//   step's final accumulated joint multipliers, as a correction to the previous step's final
//   ones (appended to the edge inputs like the correction target's), from the prediction p*
//   (lambda = 0) and the first outer iteration's system there; the step starts from base +
//   correction (LinearizedProjection::set_step_start_predictor, multiplier_warm_start "all")
//   instead of the previous step's lambda, and the outer iterations correct from there. Such a
//   model predicts a start, not a solve: rod_learned_warm_start.h refuses it as the guess of an
//   outer iteration, and a per-iteration model as the step's start, naming
//   rod_encoding.target.
// The encoding is stored in the model file's metadata ("rod_encoding"), so a model always runs
// with the encoding it was trained on; a file without the key is the paper's encoding, one
// without "residual_input" has none.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

enum class RodPositionFrame { kWorld, kRodRelative };
enum class RodTarget {
  kMultipliers,
  kCorrectionToPrevious,
  kScaledByRhs,
  kCorrectionToProjection,
  kStepCorrectionToPrevious,  ///< the step's final multipliers less the previous step's
};
const char* RodPositionFrameToString(RodPositionFrame frame);
const char* RodTargetToString(RodTarget target);

/// Which outer iterations of a step a learned guess serves (rodsim evaluate
/// --learned-outer-iterations) or a data set records (rodsim generate --record-outer-iterations):
/// the first only (the default, the shipped models') or every one, each with its own system,
/// base guess and residual.
enum class OuterIterationSet { kFirst, kAll };
const char* OuterIterationSetToString(OuterIterationSet set);
/// Parses "first" or "all". False with "<key>: '<value>' is not one of first, all" in *error
/// otherwise (*set untouched then).
bool ParseOuterIterationSet(const std::string& key, const std::string& value,
                            OuterIterationSet* set, std::string* error);

struct RodEncoding {
  RodPositionFrame positions = RodPositionFrame::kWorld;
  RodTarget target = RodTarget::kMultipliers;
  /// Append D_j^{-1} (b - S x_base)_j per joint (ScaledBaseResidual) as the last six edge inputs.
  bool residual_input = false;
  /// With residual_input: divide the target and the residual input by the residual input's
  /// largest entry per sample (RodGraph::output_scale), for data of every outer iteration.
  bool scale_by_residual = false;

  /// The paper's encoding (world frame, dlambda from scratch).
  static RodEncoding Paper() { return {}; }
  /// Rod-relative positions, correction to the previous step's multipliers.
  static RodEncoding Correction() {
    return {RodPositionFrame::kRodRelative, RodTarget::kCorrectionToPrevious};
  }
  /// Rod-relative positions, correction to the projection(4) guess.
  static RodEncoding ProjectionCorrection() {
    return {RodPositionFrame::kRodRelative, RodTarget::kCorrectionToProjection};
  }
  /// ProjectionCorrection with the residual input.
  static RodEncoding ProjectionCorrectionWithResidual() {
    return {RodPositionFrame::kRodRelative, RodTarget::kCorrectionToProjection, true};
  }
  /// ProjectionCorrectionWithResidual with the per-sample scale of the residual.
  static RodEncoding ProjectionCorrectionWithScaledResidual() {
    return {RodPositionFrame::kRodRelative, RodTarget::kCorrectionToProjection, true, true};
  }
  /// Rod-relative positions, the step's final multipliers as a correction to the previous
  /// step's (rodsim generate --encoding step_correction; scripts/whole_step.sh adds the residual
  /// input scaled per sample, --residual-input --scale-by-residual).
  static RodEncoding StepCorrection() {
    return {RodPositionFrame::kRodRelative, RodTarget::kStepCorrectionToPrevious};
  }
  /// True if the target is a correction to a base guess given in edge inputs 5 to 10.
  bool has_base_guess() const {
    return target == RodTarget::kCorrectionToPrevious ||
           target == RodTarget::kCorrectionToProjection ||
           target == RodTarget::kStepCorrectionToPrevious;
  }
  /// True if the model predicts the step's final multipliers (the step's start), not the
  /// solution of one outer iteration's system.
  bool predicts_step() const { return target == RodTarget::kStepCorrectionToPrevious; }
  /// Rod-relative positions, dlambda / beta with b / beta as edge inputs.
  static RodEncoding RhsScaled() { return {RodPositionFrame::kRodRelative, RodTarget::kScaledByRhs}; }
  /// 5 model inputs, 6 more for a base guess or b, 6 more for the residual input.
  int edge_input_size() const {
    return (target == RodTarget::kMultipliers ? 5 : 11) + (residual_input ? 6 : 0);
  }
  /// First column of the residual input (valid with residual_input).
  int residual_input_offset() const { return edge_input_size() - 6; }
  bool operator==(const RodEncoding&) const = default;

  /// Writes "residual_input" and "scale_by_residual" only when true, so that files of the
  /// encodings before them are written as they were.
  nlohmann::json ToJson() const;
  /// Reads {"positions": "world"|"rod_relative", "target": "multipliers"|
  /// "correction_to_previous"|"rhs_scaled"|"correction_to_projection"|
  /// "step_correction_to_previous", "residual_input":
  /// true|false, "scale_by_residual": true|false}; a missing object is the paper's encoding, a
  /// missing key its default. scale_by_residual needs residual_input and a target other than
  /// rhs_scaled (which has its own scale). False with the key and the value named in *error
  /// otherwise; *encoding untouched then.
  static bool FromJson(const nlohmann::json& json, RodEncoding* encoding, std::string* error);
};

struct RodGraph {
  static constexpr int kNodeInputSize = 14;
  static constexpr int kEdgeInputSize = 5;  ///< Of the paper's encoding; see RodEncoding.
  static constexpr int kNodeOutputSize = 6;
  static constexpr int kEdgeOutputSize = 6;
  int num_nodes = 0;
  std::vector<int> senders;    ///< joint a per edge
  std::vector<int> receivers;  ///< joint b per edge
  Eigen::MatrixXd node_inputs;  ///< num_nodes x 14
  Eigen::MatrixXd edge_inputs;  ///< num_edges x encoding.edge_input_size()
  /// beta of the kScaledByRhs target, or s of scale_by_residual (outputs times it are dlambda,
  /// or the correction); 1 otherwise.
  double output_scale = 1.0;
  int num_edges() const { return static_cast<int>(senders.size()); }
};

/// The node inputs of segment `segment_in_rod` of rod `rod`, at `position` and `orientation`;
/// `rod_origin` is the position of the rod's first segment (used by the rod-relative frame only).
/// EncodeRodGraph encodes every segment with it; a distributed encoding (adapters/rod/petsc)
/// encodes the segments a rank sees with it, so that both give the same inputs.
Eigen::Matrix<double, 1, RodGraph::kNodeInputSize> EncodeRodSegment(
    const RodModel& model, int rod, int segment_in_rod, const Vector3& position,
    const Quaternion& orientation, const Vector3& rod_origin, const RodEncoding& encoding);

/// Encodes the model and the current state. Orientations are made hemisphere-consistent with the
/// rest pose (w >= 0 relative to it) so that q and -q encode alike. With a correction target,
/// `previous_multipliers` (the base guess, 6 per joint, joint order) are appended to the edge
/// inputs; null or of the wrong size means none (zeros, as on a trajectory's first step). With the rhs-scaled
/// target, `rhs` (6 per joint) gives the inputs and output_scale; null or a zero rhs gives zero
/// inputs and output_scale 1. With residual_input, `base_residual` (6 per joint, joint order:
/// ScaledBaseResidual's features, rod_learned_warm_start.h) fills the last six edge inputs,
/// divided by output_scale so that they scale like the target; null or of the wrong size gives
/// zeros. With scale_by_residual, output_scale is their largest magnitude (1 if that is zero or
/// not finite, or without them).
RodGraph EncodeRodGraph(const RodModel& model, const RodState& state,
                        const RodEncoding& encoding = RodEncoding::Paper(),
                        const Eigen::VectorXd* previous_multipliers = nullptr,
                        const Eigen::VectorXd* rhs = nullptr,
                        const Eigen::VectorXd* base_residual = nullptr);

}  // namespace rod
