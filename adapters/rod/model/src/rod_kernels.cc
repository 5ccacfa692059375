// Stateless joint kernels: constraint values and Jacobians (derivations in docs/rod_simulator.md,
// checked against finite differences in tests/rod/rod_kernels_test.cc).
#include "rod/rod_kernels.h"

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

void ConstraintResidual(const RodModel& model, const RodState& state, double time_step_in_seconds,
                        Eigen::VectorXd* residual) {
  const double inverse_h2 = 1.0 / (time_step_in_seconds * time_step_in_seconds);
  residual->resize(model.num_constraint_rows());
  Vector6 value;
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value, nullptr, nullptr);
    residual->segment<6>(6 * j) =
        value + (joint.compliance * inverse_h2).cwiseProduct(state.multipliers.segment<6>(6 * j));
  }
}

Eigen::VectorXd ConstraintRowScales(const RodModel& model) {
  Eigen::VectorXd scales(model.num_constraint_rows());
  for (int j = 0; j < model.num_joints(); ++j) {
    const double length = model.joints()[j].average_length;
    scales.segment<3>(6 * j).setConstant(1.0 / length);
    scales.segment<3>(6 * j + 3).setConstant(length);
  }
  return scales;
}

}  // namespace rod
