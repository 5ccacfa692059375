// Checks the spring kernels: the force is minus the energy's gradient, the exact Hessian is the
// force's derivative, and the projected Hessian is positive semidefinite, bit-exactly symmetric
// and equal to the exact one for stretched springs.
#include "springs/spring_kernels.h"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

namespace springs {
namespace {

// Central differences with step 1e-6 m on quantities of order 1: truncation O(1e-12) relative,
// rounding eps / 1e-6 = 2e-10 relative.
constexpr double kDifferenceStep = 1e-6;
constexpr double kDifferenceTolerance = 1e-7;

const Vector3 kA(0.1, -0.2, 0.3);
constexpr double kStiffness = 50;     // N/m
constexpr double kRestLength = 0.5;   // m

TEST(SpringKernelsTest, ForceIsMinusTheEnergyGradient) {
  for (const Vector3& b : {Vector3(0.7, 0.1, 0.2), Vector3(0.2, -0.1, 0.4)}) {  // stretched, compressed
    const Vector3 force = SpringForceOnB(kA, b, kStiffness, kRestLength);
    for (int d = 0; d < 3; ++d) {
      const Vector3 step = kDifferenceStep * Vector3::Unit(d);
      const double gradient = (SpringEnergy(kA, b + step, kStiffness, kRestLength) -
                               SpringEnergy(kA, b - step, kStiffness, kRestLength)) /
                              (2 * kDifferenceStep);
      EXPECT_NEAR(force[d], -gradient, kDifferenceTolerance * kStiffness) << "d = " << d;
    }
  }
}

TEST(SpringKernelsTest, ExactHessianIsMinusTheForceDerivative) {
  for (const Vector3& b : {Vector3(0.7, 0.1, 0.2), Vector3(0.2, -0.1, 0.4)}) {
    const Matrix3 hessian = SpringHessian(kA, b, kStiffness, kRestLength);
    for (int d = 0; d < 3; ++d) {
      const Vector3 step = kDifferenceStep * Vector3::Unit(d);
      const Vector3 derivative = (SpringForceOnB(kA, b + step, kStiffness, kRestLength) -
                                  SpringForceOnB(kA, b - step, kStiffness, kRestLength)) /
                                 (2 * kDifferenceStep);
      EXPECT_LT((hessian.col(d) + derivative).norm(), kDifferenceTolerance * kStiffness);
    }
  }
}

TEST(SpringKernelsTest, ProjectionChangesOnlyCompressedSprings) {
  const Vector3 stretched(0.7, 0.1, 0.2), compressed(0.2, -0.1, 0.4);
  ASSERT_GT((stretched - kA).norm(), kRestLength);
  ASSERT_LT((compressed - kA).norm(), kRestLength);
  EXPECT_EQ(ProjectedSpringHessian(kA, stretched, kStiffness, kRestLength),
            SpringHessian(kA, stretched, kStiffness, kRestLength));
  // Compressed: the exact Hessian has a negative (transverse) eigenvalue, the projection none.
  const Eigen::SelfAdjointEigenSolver<Matrix3> exact(
      SpringHessian(kA, compressed, kStiffness, kRestLength));
  const Matrix3 projected = ProjectedSpringHessian(kA, compressed, kStiffness, kRestLength);
  const Eigen::SelfAdjointEigenSolver<Matrix3> clamped(projected);
  EXPECT_LT(exact.eigenvalues().minCoeff(), -0.1 * kStiffness);
  // Eigenvalues 0, 0, k: rounding of the eigen decomposition is a few eps k.
  EXPECT_GT(clamped.eigenvalues().minCoeff(), -1e-12 * kStiffness);
  EXPECT_NEAR(clamped.eigenvalues().maxCoeff(), kStiffness, 1e-12 * kStiffness);
  // The axial stiffness is kept: u' H+ u = k.
  const Vector3 u = (compressed - kA).normalized();
  EXPECT_NEAR(u.dot(projected * u), kStiffness, 1e-12 * kStiffness);
}

TEST(SpringKernelsTest, ProjectedHessianIsBitExactlySymmetric) {
  // CHOLMOD reads one triangle of the matrix: the two must agree to the last bit.
  const Matrix3 hessian =
      ProjectedSpringHessian(kA, Vector3(0.71, -0.33, 0.94), kStiffness, kRestLength);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_EQ(hessian(r, c), hessian(c, r));
  }
}

TEST(SpringKernelsTest, DegenerateLengthGivesNoForceAndAnIsotropicBound) {
  EXPECT_EQ(SpringForceOnB(kA, kA, kStiffness, kRestLength), Vector3::Zero());
  EXPECT_EQ(ProjectedSpringHessian(kA, kA, kStiffness, kRestLength),
            Matrix3(kStiffness * Matrix3::Identity()));
}

}  // namespace
}  // namespace springs
