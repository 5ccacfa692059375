// Initial state and state queries (finiteness, the polyline through the joint points).
#include "rod/rod_state.h"

#include <cmath>

namespace rod {

RodState MakeInitialState(const RodModel& model) {
  RodState state;
  state.positions = model.rest_pose().positions;
  state.orientations = model.rest_pose().orientations;
  state.velocities = model.rest_pose().velocities;
  state.angular_velocities.assign(model.num_segments(), Vector3::Zero());
  state.multipliers = Eigen::VectorXd::Zero(model.num_constraint_rows());
  return state;
}

bool IsFinite(const RodState& state) {
  for (const Vector3& x : state.positions) if (!x.allFinite()) return false;
  for (const Quaternion& q : state.orientations) if (!q.coeffs().allFinite()) return false;
  for (const Vector3& v : state.velocities) if (!v.allFinite()) return false;
  for (const Vector3& w : state.angular_velocities) if (!w.allFinite()) return false;
  return state.multipliers.allFinite() && std::isfinite(state.time);
}

std::vector<Vector3> RodPolyline(const RodModel& model, const RodState& state, int rod) {
  const RodRange& range = model.rods()[rod];
  std::vector<Vector3> points;
  points.reserve(range.num_segments + 1);
  for (int i = 0; i < range.num_segments; ++i) {
    const int s = range.first_segment + i;
    const Vector3 half = state.orientations[s] *
                         Vector3(0, 0, 0.5 * model.segments()[s].length);
    if (i == 0) points.push_back(state.positions[s] - half);
    points.push_back(state.positions[s] + half);
  }
  return points;
}

double PolylineLength(const std::vector<Vector3>& points) {
  double length = 0;
  for (size_t i = 1; i < points.size(); ++i) length += (points[i] - points[i - 1]).norm();
  return length;
}

}  // namespace rod
