// The paper's graph encoding of a rod scene (Section 3.1): nodes are segments, edges are joints.
// Node inputs (14): x (3), q (4, w x y z), r, rho, l, alpha (arc-length position in [0, 1]) and
// the flags f0 (segment free), f1 (rod's first segment free), f2 (rod's last segment free), each
// 1 if free and 0 if fixed. Edge inputs (5): rest Darboux vector (3), E, G (raw Pa; a network
// normalises them). Outputs: dp (6) per node, dlambda (6) per edge, so the edges' outputs are
// exactly the unknowns of the projection system in joint order.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

struct RodGraph {
  static constexpr int kNodeInputSize = 14;
  static constexpr int kEdgeInputSize = 5;
  static constexpr int kNodeOutputSize = 6;
  static constexpr int kEdgeOutputSize = 6;
  int num_nodes = 0;
  std::vector<int> senders;    ///< joint a per edge
  std::vector<int> receivers;  ///< joint b per edge
  Eigen::MatrixXd node_inputs;  ///< num_nodes x 14
  Eigen::MatrixXd edge_inputs;  ///< num_edges x 5
  int num_edges() const { return static_cast<int>(senders.size()); }
};

/// Encodes the model and the current state. Orientations are made hemisphere-consistent with the
/// rest pose (w >= 0 relative to it) so that q and -q encode alike.
RodGraph EncodeRodGraph(const RodModel& model, const RodState& state);

}  // namespace rod
