// The mutable state of a mass-spring simulation: every particle's position and velocity, and the
// simulated time. Plain data; pinned particles keep their model position and zero velocity.
#pragma once

#include <Eigen/Core>

#include "springs/spring_model.h"

namespace springs {

struct SpringState {
  /// x, 3 entries per particle (particle i at segment<3>(3 i)), m (world).
  Eigen::VectorXd positions;
  /// v, 3 entries per particle, m/s. A step sets the pinned particles' to zero.
  Eigen::VectorXd velocities;
  double time = 0;  ///< s, simulated time.
};

/// The model's initial positions, every velocity zero, time zero.
SpringState MakeInitialState(const SpringModel& model);

/// True if every number of the state is finite.
bool IsFinite(const SpringState& state);

/// Kinetic + spring + gravitational potential energy, J (gravity's potential -m g.x, zero at the
/// origin). Backward Euler never increases it for convex spring energies (see
/// spring_simulator.h).
double MechanicalEnergy(const SpringModel& model, const SpringState& state);

}  // namespace springs
