// The paper's graph encoding (nodes = segments, edges = joints) and its options.
#include "rod/rod_graph.h"

#include <cmath>

#include "rod/rod_kernels.h"
#include "warmstart/enum_names.h"

namespace rod {

const char* RodPositionFrameToString(RodPositionFrame frame) {
  return frame == RodPositionFrame::kRodRelative ? "rod_relative" : "world";
}

const char* RodTargetToString(RodTarget target) {
  switch (target) {
    case RodTarget::kCorrectionToPrevious: return "correction_to_previous";
    case RodTarget::kScaledByRhs: return "rhs_scaled";
    case RodTarget::kCorrectionToProjection: return "correction_to_projection";
    case RodTarget::kStepCorrectionToPrevious: return "step_correction_to_previous";
    case RodTarget::kMultipliers: break;
  }
  return "multipliers";
}

const char* OuterIterationSetToString(OuterIterationSet set) {
  return set == OuterIterationSet::kAll ? "all" : "first";
}

bool ParseOuterIterationSet(const std::string& key, const std::string& value,
                            OuterIterationSet* set, std::string* error) {
  if (warmstart::ParseEnumName(value, {OuterIterationSet::kFirst, OuterIterationSet::kAll},
                               OuterIterationSetToString, set)) {
    return true;
  }
  if (error != nullptr) *error = key + ": '" + value + "' is not one of first, all";
  return false;
}

nlohmann::json RodEncoding::ToJson() const {
  nlohmann::json json = {{"positions", RodPositionFrameToString(positions)},
                         {"target", RodTargetToString(target)}};
  if (residual_input) json["residual_input"] = true;
  if (scale_by_residual) json["scale_by_residual"] = true;
  return json;
}

bool RodEncoding::FromJson(const nlohmann::json& json, RodEncoding* encoding, std::string* error) {
  RodEncoding parsed;
  if (json.is_null()) {
    *encoding = parsed;
    return true;
  }
  if (!json.is_object()) {
    *error = "rod_encoding: expected an object";
    return false;
  }
  for (const auto& [key, value] : json.items()) {
    if (key != "positions" && key != "target" && key != "residual_input" &&
        key != "scale_by_residual") {
      *error = "rod_encoding: unknown key '" + key +
               "' (allowed: positions, target, residual_input, scale_by_residual)";
      return false;
    }
    if (key == "residual_input" || key == "scale_by_residual") {
      if (!value.is_boolean()) {
        *error = "rod_encoding." + key + ": '" + value.dump() + "' is not one of true, false";
        return false;
      }
      (key == "residual_input" ? parsed.residual_input : parsed.scale_by_residual) =
          value.get<bool>();
    } else if (!value.is_string()) {
      *error = "rod_encoding." + key + ": expected a string";
      return false;
    }
  }
  if (json.contains("positions") &&
      !warmstart::ParseEnumName(json["positions"].get<std::string>(),
                                {RodPositionFrame::kWorld, RodPositionFrame::kRodRelative},
                                RodPositionFrameToString, &parsed.positions)) {
    *error = "rod_encoding.positions: '" + json["positions"].get<std::string>() +
             "' is not one of world, rod_relative";
    return false;
  }
  if (json.contains("target") &&
      !warmstart::ParseEnumName(json["target"].get<std::string>(),
                                {RodTarget::kMultipliers, RodTarget::kCorrectionToPrevious,
                                 RodTarget::kScaledByRhs, RodTarget::kCorrectionToProjection,
                                 RodTarget::kStepCorrectionToPrevious},
                                RodTargetToString, &parsed.target)) {
    *error = "rod_encoding.target: '" + json["target"].get<std::string>() +
             "' is not one of multipliers, correction_to_previous, rhs_scaled, "
             "correction_to_projection, step_correction_to_previous";
    return false;
  }
  if (parsed.scale_by_residual &&
      (!parsed.residual_input || parsed.target == RodTarget::kScaledByRhs)) {
    *error = "rod_encoding.scale_by_residual: true needs residual_input true and a target other "
             "than rhs_scaled (target is '" + std::string(RodTargetToString(parsed.target)) +
             "', residual_input " + (parsed.residual_input ? "true" : "false") + ")";
    return false;
  }
  *encoding = parsed;
  return true;
}

Eigen::Matrix<double, 1, RodGraph::kNodeInputSize> EncodeRodSegment(
    const RodModel& model, int rod, int segment_in_rod, const Vector3& position,
    const Quaternion& orientation, const Vector3& rod_origin, const RodEncoding& encoding) {
  const RodRange& range = model.rods()[rod];
  const bool first_free = !model.segments()[range.first_segment].fixed;
  const bool last_free = !model.segments()[range.first_segment + range.num_segments - 1].fixed;
  const Vector3 origin =
      encoding.positions == RodPositionFrame::kRodRelative ? rod_origin : Vector3::Zero();
  const int s = range.first_segment + segment_in_rod;
  const Segment& segment = model.segments()[s];
  const Quaternion q = AlignHemisphere(orientation, model.rest_pose().orientations[s]);
  Eigen::Matrix<double, 1, RodGraph::kNodeInputSize> inputs;
  for (int k = 0; k < 3; ++k) inputs[k] = position[k] - origin[k];
  inputs.tail<RodGraph::kNodeInputSize - 3>() << q.w(), q.x(), q.y(), q.z(), segment.radius,
      segment.density, segment.length,
      range.num_segments > 1 ? static_cast<double>(segment_in_rod) / (range.num_segments - 1)
                             : 0.0,
      segment.fixed ? 0.0 : 1.0, first_free ? 1.0 : 0.0, last_free ? 1.0 : 0.0;
  return inputs;
}

RodGraph EncodeRodGraph(const RodModel& model, const RodState& state, const RodEncoding& encoding,
                        const Eigen::VectorXd* previous_multipliers, const Eigen::VectorXd* rhs,
                        const Eigen::VectorXd* base_residual) {
  RodGraph graph;
  graph.num_nodes = model.num_segments();
  graph.node_inputs.resize(graph.num_nodes, RodGraph::kNodeInputSize);
  for (int rod = 0; rod < model.num_rods(); ++rod) {
    const RodRange& range = model.rods()[rod];
    for (int i = 0; i < range.num_segments; ++i) {
      const int s = range.first_segment + i;
      graph.node_inputs.row(s) =
          EncodeRodSegment(model, rod, i, state.positions[s], state.orientations[s],
                           state.positions[range.first_segment], encoding);
    }
  }
  const int m = model.num_joints();
  graph.edge_inputs.setZero(m, encoding.edge_input_size());
  const bool with_previous = encoding.has_base_guess() &&
                             previous_multipliers != nullptr &&
                             previous_multipliers->size() == 6 * m;
  for (int j = 0; j < m; ++j) {
    const Joint& joint = model.joints()[j];
    graph.senders.push_back(joint.a);
    graph.receivers.push_back(joint.b);
    graph.edge_inputs.row(j).head<5>() << joint.rest_darboux.transpose(), joint.young_modulus,
        joint.torsion_modulus;
    if (with_previous) {
      graph.edge_inputs.row(j).segment<6>(5) = previous_multipliers->segment<6>(6 * j).transpose();
    }
  }
  if (encoding.target == RodTarget::kScaledByRhs && rhs != nullptr && rhs->size() == 6 * m) {
    const double beta = m > 0 ? rhs->lpNorm<Eigen::Infinity>() : 0.0;
    if (beta > 0 && std::isfinite(beta)) {
      graph.output_scale = beta;
      for (int j = 0; j < m; ++j) {
        graph.edge_inputs.row(j).segment<6>(5) = rhs->segment<6>(6 * j).transpose() / beta;
      }
    }
  }
  if (encoding.residual_input && base_residual != nullptr && base_residual->size() == 6 * m) {
    const int offset = encoding.residual_input_offset();
    if (encoding.scale_by_residual && encoding.target != RodTarget::kScaledByRhs) {
      // s: the largest block-Jacobi step, so the inputs' largest entry is 1 (rod_graph.h).
      const double scale = m > 0 ? base_residual->lpNorm<Eigen::Infinity>() : 0.0;
      if (scale > 0 && std::isfinite(scale)) graph.output_scale = scale;
    }
    for (int j = 0; j < m; ++j) {
      graph.edge_inputs.row(j).segment<6>(offset) =
          base_residual->segment<6>(6 * j).transpose() / graph.output_scale;
    }
  }
  return graph;
}

}  // namespace rod
