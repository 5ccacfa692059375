// Checks the joint kernels: Jacobians against central finite differences, the quaternion update
// and the hemisphere rule.
#include "rod/rod_kernels.h"

#include <random>

#include <gtest/gtest.h>

namespace rod {
namespace {

// Central differences with step 1e-6 have truncation error ~1e-12 relative to the curvature of C
// (|C''| ~ 1/l^2 ~ 100 here) plus roundoff ~1e-16/1e-6; 1e-7 leaves a wide margin.
constexpr double kFiniteDifferenceStep = 1e-6;
constexpr double kJacobianTolerance = 1e-7;
constexpr unsigned kSeed = 20260312;

Quaternion RandomRotation(std::mt19937& random) {
  std::normal_distribution<double> normal;
  Quaternion q(normal(random), normal(random), normal(random), normal(random));
  q.normalize();
  return q;
}

Vector3 RandomVector(std::mt19937& random, double scale) {
  std::uniform_real_distribution<double> uniform(-scale, scale);
  return Vector3(uniform(random), uniform(random), uniform(random));
}

Joint RandomJoint(std::mt19937& random, const Quaternion& q_a, const Quaternion& q_b) {
  Joint joint;
  joint.joint_point_a = RandomVector(random, 0.1);
  joint.joint_point_b = RandomVector(random, 0.1);
  joint.average_length = 0.1;
  // A rest pose near the current one, so the hemisphere rule keeps the same sign.
  joint.rest_relative_rotation = (q_a.conjugate() * q_b).normalized();
  ApplyRotation(RandomVector(random, 0.2), &joint.rest_relative_rotation);
  joint.rest_darboux = (2.0 / joint.average_length) * joint.rest_relative_rotation.vec();
  return joint;
}

// dC/d(generalised coordinate k of body `which`) by central differences.
Vector6 NumericalColumn(const Joint& joint, Vector3 x_a, Quaternion q_a, Vector3 x_b,
                        Quaternion q_b, int which, int k) {
  auto perturbed = [&](double step) {
    Vector3 xa = x_a, xb = x_b;
    Quaternion qa = q_a, qb = q_b;
    Vector3& x = which == 0 ? xa : xb;
    Quaternion& q = which == 0 ? qa : qb;
    if (k < 3) {
      x[k] += step;
    } else {
      ApplyRotation(step * Vector3::Unit(k - 3), &q);
    }
    Vector6 value;
    EvaluateJoint(joint, xa, qa, xb, qb, &value, nullptr, nullptr);
    return value;
  };
  return (perturbed(kFiniteDifferenceStep) - perturbed(-kFiniteDifferenceStep)) /
         (2 * kFiniteDifferenceStep);
}

TEST(RodKernelsTest, JacobiansMatchFiniteDifferencesForRandomPoses) {
  std::mt19937 random(kSeed);
  for (int trial = 0; trial < 50; ++trial) {
    const Quaternion q_a = RandomRotation(random);
    Quaternion q_b = q_a;
    ApplyRotation(RandomVector(random, 0.8), &q_b);
    if (trial % 2 == 1) q_b.coeffs() *= -1.0;  // the same rotation, other sign
    const Vector3 x_a = RandomVector(random, 1.0);
    const Vector3 x_b = RandomVector(random, 1.0);
    const Joint joint = RandomJoint(random, q_a, q_b);
    Matrix6 jacobian_a, jacobian_b;
    EvaluateJoint(joint, x_a, q_a, x_b, q_b, nullptr, &jacobian_a, &jacobian_b);
    for (int k = 0; k < 6; ++k) {
      const Vector6 column_a = NumericalColumn(joint, x_a, q_a, x_b, q_b, 0, k);
      const Vector6 column_b = NumericalColumn(joint, x_a, q_a, x_b, q_b, 1, k);
      EXPECT_LT((jacobian_a.col(k) - column_a).norm(), kJacobianTolerance * (1 + column_a.norm()))
          << "trial " << trial << " column " << k << " of J_a\n" << jacobian_a.col(k).transpose()
          << "\n" << column_a.transpose();
      EXPECT_LT((jacobian_b.col(k) - column_b).norm(), kJacobianTolerance * (1 + column_b.norm()))
          << "trial " << trial << " column " << k << " of J_b";
    }
  }
}

TEST(RodKernelsTest, SignFlippedQuaternionGivesTheSameConstraintValue) {
  std::mt19937 random(kSeed + 1);
  const Quaternion q_a = RandomRotation(random);
  Quaternion q_b = q_a;
  ApplyRotation(Vector3(0.1, -0.2, 0.05), &q_b);
  const Joint joint = RandomJoint(random, q_a, q_b);
  Vector6 value, flipped_value;
  EvaluateJoint(joint, Vector3::Zero(), q_a, Vector3::Zero(), q_b, &value, nullptr, nullptr);
  EvaluateJoint(joint, Vector3::Zero(), q_a, Vector3::Zero(), Quaternion(-q_b.coeffs()),
                &flipped_value, nullptr, nullptr);
  EXPECT_LT((value - flipped_value).norm(), 1e-12);
  EvaluateJoint(joint, Vector3::Zero(), Quaternion(-q_a.coeffs()), Vector3::Zero(), q_b,
                &flipped_value, nullptr, nullptr);
  EXPECT_LT((value - flipped_value).norm(), 1e-12);
}

TEST(RodKernelsTest, RestPoseHasZeroConstraintValue) {
  Joint joint;
  joint.joint_point_a = Vector3(0, 0, 0.05);
  joint.joint_point_b = Vector3(0, 0, -0.05);
  joint.average_length = 0.1;
  Vector6 value;
  EvaluateJoint(joint, Vector3::Zero(), Quaternion::Identity(), Vector3(0, 0, 0.1),
                Quaternion::Identity(), &value, nullptr, nullptr);
  EXPECT_LT(value.norm(), 1e-15);
}

TEST(RodKernelsTest, ApplyRotationMatchesTheExponentialToSecondOrder) {
  // q + 1/2 (0, phi) q is first-order exact: the error of the normalised result against
  // exp(phi) q is O(|phi|^2) (here |phi| = 1e-3: error ~1e-7 at most).
  const Vector3 phi(1e-3, -5e-4, 2e-4);
  Quaternion q(Eigen::AngleAxisd(0.7, Vector3(1, 2, 3).normalized()));
  Quaternion expected = Quaternion(Eigen::AngleAxisd(phi.norm(), phi.normalized())) * q;
  ApplyRotation(phi, &q);
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_LT(q.angularDistance(expected), 1e-6);
}

TEST(RodKernelsTest, AlignHemispherePicksTheSignNearTheReference) {
  const Quaternion reference(Eigen::AngleAxisd(0.3, Vector3::UnitX()));
  const Quaternion flipped(-reference.coeffs());
  EXPECT_GT(AlignHemisphere(flipped, reference).coeffs().dot(reference.coeffs()), 0);
  EXPECT_GT(AlignHemisphere(reference, reference).coeffs().dot(reference.coeffs()), 0);
}

TEST(RodKernelsTest, InverseMassMatrixIsTheInverseOfTheMassMatrix) {
  Segment segment;
  segment.mass = 2.0;
  segment.inertia = Vector3(0.3, 0.3, 0.1);
  segment.inverse_mass = 0.5;
  segment.inverse_inertia = segment.inertia.cwiseInverse();
  const Quaternion q(Eigen::AngleAxisd(1.1, Vector3(0.3, -1, 0.2).normalized()));
  Matrix6 mass = Matrix6::Zero();
  mass.topLeftCorner<3, 3>().diagonal().setConstant(segment.mass);
  mass.bottomRightCorner<3, 3>() = WorldInertia(segment, q);
  EXPECT_LT((InverseMassMatrix(segment, q) * mass - Matrix6::Identity()).norm(), 1e-13);
  segment.fixed = true;
  EXPECT_EQ(InverseMassMatrix(segment, q).norm(), 0.0);
}

}  // namespace
}  // namespace rod
