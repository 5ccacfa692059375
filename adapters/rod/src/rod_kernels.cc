// Stateless joint kernels: constraint values and Jacobians (derivations in docs/rod_simulator.md,
// checked against finite differences in tests/rod/rod_kernels_test.cc).
#include "rod/rod_kernels.h"

#include <algorithm>

namespace rod {

Matrix3 Skew(const Vector3& v) {
  Matrix3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Quaternion PureTimes(const Vector3& u, const Quaternion& q) {
  // (0, u) (x) (w, v) = (-u.v, w u + u x v).
  Quaternion result;
  result.w() = -u.dot(q.vec());
  result.vec() = q.w() * u + u.cross(q.vec());
  return result;
}

void ApplyRotation(const Vector3& rotation_vector, Quaternion* q) {
  const Quaternion dq = PureTimes(0.5 * rotation_vector, *q);
  q->coeffs() += dq.coeffs();
  q->normalize();
}

Quaternion AlignHemisphere(const Quaternion& q, const Quaternion& reference) {
  if (q.coeffs().dot(reference.coeffs()) < 0) return Quaternion(-q.coeffs());
  return q;
}

Vector3 DarbouxVector(const Quaternion& q_a, const Quaternion& q_b,
                      const Quaternion& rest_relative_rotation, double average_length) {
  const Quaternion relative = AlignHemisphere(q_a.conjugate() * q_b, rest_relative_rotation);
  return (2.0 / average_length) * relative.vec();
}

void EvaluateJoint(const Joint& joint, const Vector3& x_a, const Quaternion& q_a,
                   const Vector3& x_b, const Quaternion& q_b, Vector6* value, Matrix6* jacobian_a,
                   Matrix6* jacobian_b) {
  const Matrix3 rotation_a = q_a.toRotationMatrix();
  const Vector3 arm_a = rotation_a * joint.joint_point_a;
  const Vector3 arm_b = q_b * joint.joint_point_b;
  const Quaternion relative = AlignHemisphere(q_a.conjugate() * q_b, joint.rest_relative_rotation);
  const double inverse_length = 1.0 / joint.average_length;
  if (value != nullptr) {
    value->head<3>() = (x_a + arm_a) - (x_b + arm_b);
    value->tail<3>() = (2.0 * inverse_length) * relative.vec() - joint.rest_darboux;
  }
  if (jacobian_a == nullptr && jacobian_b == nullptr) return;
  // dOmega/dphi_b = (1 / lbar) (w I - [v]x) R_a^T = -dOmega/dphi_a, with (w, v) = rq.
  const Matrix3 bend = inverse_length *
                       (relative.w() * Matrix3::Identity() - Skew(relative.vec())) *
                       rotation_a.transpose();
  if (jacobian_a != nullptr) {
    jacobian_a->topLeftCorner<3, 3>().setIdentity();
    jacobian_a->topRightCorner<3, 3>() = -Skew(arm_a);
    jacobian_a->bottomLeftCorner<3, 3>().setZero();
    jacobian_a->bottomRightCorner<3, 3>() = -bend;
  }
  if (jacobian_b != nullptr) {
    jacobian_b->topLeftCorner<3, 3>() = -Matrix3::Identity();
    jacobian_b->topRightCorner<3, 3>() = Skew(arm_b);
    jacobian_b->bottomLeftCorner<3, 3>().setZero();
    jacobian_b->bottomRightCorner<3, 3>() = bend;
  }
}

Matrix6 InverseMassMatrix(const Segment& segment, const Quaternion& q) {
  Matrix6 w = Matrix6::Zero();
  if (segment.fixed) return w;
  const Matrix3 rotation = q.toRotationMatrix();
  w.topLeftCorner<3, 3>().diagonal().setConstant(segment.inverse_mass);
  w.bottomRightCorner<3, 3>() =
      rotation * segment.inverse_inertia.asDiagonal() * rotation.transpose();
  return w;
}

Matrix3 WorldInertia(const Segment& segment, const Quaternion& q) {
  const Matrix3 rotation = q.toRotationMatrix();
  return rotation * segment.inertia.asDiagonal() * rotation.transpose();
}

void GatherExternalForces(const RodModel& model, std::vector<Vector3>* forces,
                          std::vector<Vector3>* torques) {
  forces->assign(model.num_segments(), Vector3::Zero());
  torques->assign(model.num_segments(), Vector3::Zero());
  for (const ExternalForce& force : model.effects().external_forces) {
    const RodRange& range = model.rods()[force.rod];
    const int local = force.segment >= 0 ? force.segment : range.num_segments + force.segment;
    (*forces)[range.first_segment + local] += force.force;
    (*torques)[range.first_segment + local] += force.torque;
  }
}

void PredictSegments(const RodModel& model, double time_step_in_seconds,
                     const std::vector<Vector3>& forces, const std::vector<Vector3>& torques,
                     RodState* state) {
  const double h = time_step_in_seconds;
  const Vector3& gravity = model.effects().gravity;
  for (int s = 0; s < model.num_segments(); ++s) {
    const Segment& segment = model.segments()[s];
    if (segment.fixed) continue;
    Vector3& v = state->velocities[s];
    v += h * (gravity + segment.inverse_mass * forces[s]);
    state->positions[s] += h * v;
    // w += h I^-1 (tau - w x I w) in the world frame, then q <- normalize(q + h/2 (0, w) q).
    Vector3& w = state->angular_velocities[s];
    Quaternion& q = state->orientations[s];
    const Matrix3 rotation = q.toRotationMatrix();
    const Vector3 body_w = rotation.transpose() * w;
    const Vector3 body_torque = rotation.transpose() * torques[s] -
                                body_w.cross(segment.inertia.cwiseProduct(body_w));
    w += h * (rotation * segment.inverse_inertia.cwiseProduct(body_torque));
    ApplyRotation(h * w, &q);
  }
}

void UpdateSegmentVelocities(const RodModel& model, const RodState& old_state,
                             double time_step_in_seconds, RodState* state) {
  const double h = time_step_in_seconds;
  const double linear_factor = std::max(0.0, 1.0 - h * model.effects().linear_damping);
  const double angular_factor = std::max(0.0, 1.0 - h * model.effects().angular_damping);
  for (int s = 0; s < model.num_segments(); ++s) {
    if (model.segments()[s].fixed) {
      state->velocities[s].setZero();
      state->angular_velocities[s].setZero();
      continue;
    }
    state->velocities[s] = linear_factor * (state->positions[s] - old_state.positions[s]) / h;
    Quaternion delta = state->orientations[s] * old_state.orientations[s].conjugate();
    if (delta.w() < 0) delta.coeffs() *= -1.0;
    state->angular_velocities[s] = angular_factor * (2.0 / h) * delta.vec();
  }
}

}  // namespace rod
