// The spring kernels and the state helpers (see spring_kernels.h and spring_state.h).
#include "springs/spring_kernels.h"

#include <algorithm>
#include <cmath>

#include "springs/spring_state.h"

namespace springs {
namespace {

// H = k [ (1 - t) u u' + t I ] with t the transverse factor; every entry is computed as the same
// expression of (u_r, u_c), so H(r, c) == H(c, r) bit for bit (CHOLMOD reads one triangle).
Matrix3 AxialTransverse(const Vector3& u, double stiffness, double transverse) {
  Matrix3 hessian;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      hessian(r, c) = stiffness * ((1.0 - transverse) * (u[r] * u[c]) + (r == c ? transverse : 0.0));
    }
  }
  return hessian;
}

}  // namespace

double SpringEnergy(const Vector3& position_a, const Vector3& position_b, double stiffness,
                    double rest_length) {
  const double stretch = (position_b - position_a).norm() - rest_length;
  return 0.5 * stiffness * stretch * stretch;
}

Vector3 SpringForceOnB(const Vector3& position_a, const Vector3& position_b, double stiffness,
                       double rest_length) {
  const Vector3 d = position_b - position_a;
  const double length = d.norm();
  if (length <= kDegenerateLengthFraction * rest_length) return Vector3::Zero();
  return (-stiffness * (length - rest_length) / length) * d;
}

Matrix3 ProjectedSpringHessian(const Vector3& position_a, const Vector3& position_b,
                               double stiffness, double rest_length) {
  const Vector3 d = position_b - position_a;
  const double length = d.norm();
  if (length <= kDegenerateLengthFraction * rest_length) return stiffness * Matrix3::Identity();
  return AxialTransverse(d / length, stiffness, std::max(0.0, 1.0 - rest_length / length));
}

Matrix3 SpringHessian(const Vector3& position_a, const Vector3& position_b, double stiffness,
                      double rest_length) {
  const Vector3 d = position_b - position_a;
  const double length = d.norm();
  return AxialTransverse(d / length, stiffness, 1.0 - rest_length / length);
}

SpringState MakeInitialState(const SpringModel& model) {
  SpringState state;
  const int n = model.num_particles();
  state.positions.resize(3 * n);
  for (int i = 0; i < n; ++i) state.positions.segment<3>(3 * i) = model.particles()[i].position;
  state.velocities.setZero(3 * n);
  return state;
}

bool IsFinite(const SpringState& state) {
  return state.positions.allFinite() && state.velocities.allFinite() && std::isfinite(state.time);
}

double MechanicalEnergy(const SpringModel& model, const SpringState& state) {
  double energy = 0;
  for (int i = 0; i < model.num_particles(); ++i) {
    const double mass = model.particles()[i].mass;
    const auto v = state.velocities.segment<3>(3 * i);
    energy += 0.5 * mass * v.squaredNorm() - mass * model.gravity().dot(state.positions.segment<3>(3 * i));
  }
  for (const Spring& spring : model.springs()) {
    energy += SpringEnergy(state.positions.segment<3>(3 * spring.a),
                           state.positions.segment<3>(3 * spring.b), spring.stiffness,
                           spring.rest_length);
  }
  return energy;
}

}  // namespace springs
