// The mutable state of a rod simulation: per segment centre, orientation, velocity and angular
// velocity; per joint the six XPBD multipliers of the current step. Plain data, no behaviour.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "rod/rod_model.h"

namespace rod {

struct RodState {
  std::vector<Vector3> positions;         ///< x_i, segment centres, m (world).
  std::vector<Quaternion> orientations;   ///< q_i, unit, body to world.
  std::vector<Vector3> velocities;        ///< v_i, m/s.
  std::vector<Vector3> angular_velocities;  ///< w_i, rad/s, world frame.
  /// lambda, 6 per joint (rows 0-2 stretch, 3-5 bend-twist), accumulated over the outer
  /// iterations of the last step (units N s^2 and N m^2 s^2).
  Eigen::VectorXd multipliers;
  double time = 0;  ///< s, simulated time.
};

/// The model's rest pose with zero multipliers: the state a simulation starts from.
RodState MakeInitialState(const RodModel& model);

/// True if every number of the state is finite.
bool IsFinite(const RodState& state);

/// The joint points of one rod as a polyline: the first segment's start, the joint points (as
/// seen from segment a), the last segment's end. Its length is the rod length measure of the
/// paper's Figure 7 (the sum of centre distances shrinks with bending).
std::vector<Vector3> RodPolyline(const RodModel& model, const RodState& state, int rod);
double PolylineLength(const std::vector<Vector3>& points);

}  // namespace rod
