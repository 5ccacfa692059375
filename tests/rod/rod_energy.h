// Energy of a rod state for the tests that check conservation: the kinetic (translational and
// rotational) and gravitational parts, and the elastic energy of chosen joint rows.
#pragma once

#include "rod/rod_kernels.h"
#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

/// Kinetic + gravitational energy of the movable segments, plus 0.5 C^2 / alpha of every joint row
/// for which `stores_energy(joint, row)` holds (J).
template <typename RowPredicate>
double RodEnergy(const RodModel& model, const RodState& state, RowPredicate stores_energy) {
  double energy = 0;
  const Vector3 gravity = model.effects().gravity;
  for (int s = 0; s < model.num_segments(); ++s) {
    const Segment& segment = model.segments()[s];
    if (segment.fixed) continue;
    const Vector3& w = state.angular_velocities[s];
    energy += 0.5 * segment.mass * state.velocities[s].squaredNorm() +
              0.5 * w.dot(WorldInertia(segment, state.orientations[s]) * w) -
              segment.mass * gravity.dot(state.positions[s]);
  }
  for (const Joint& joint : model.joints()) {
    Vector6 value;
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value, nullptr, nullptr);
    for (int row = 0; row < 6; ++row) {
      if (stores_energy(joint, row)) {
        energy += 0.5 * value[row] * value[row] / joint.compliance[row];
      }
    }
  }
  return energy;
}

}  // namespace rod
