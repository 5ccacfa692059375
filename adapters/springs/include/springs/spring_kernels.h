// Stateless kernels of one Hookean spring between particles a and b: energy, force and the
// positive-semidefinite projection of its Hessian, with d = x_b - x_a, l = |d|, u = d / l.
//
// Design note. E = 1/2 k (l - l0)^2 has the Hessian (with respect to x_b; x_a gets the same,
// the mixed block its negative)
//   H = k [ u u' + (1 - l0 / l) (I - u u') ],
// whose transverse term k (1 - l0 / l) is negative under compression (l < l0): K is then
// indefinite and M + h^2 K may not be positive definite for large h^2 k / m, which CG and
// CHOLMOD need. The standard projection (Choi and Ko 2002; Teran et al. 2005 for the general
// case) clamps that term at zero, H+ = k [ u u' + max(0, 1 - l0 / l) (I - u u') ], the nearest
// positive-semidefinite matrix with the same eigenvectors. For stretched springs H+ = H, so
// Newton stays quadratic while every spring is stretched; under compression the iteration is
// quasi-Newton (at best linear convergence), and a converged velocity still solves the exact
// backward Euler equations because only the Jacobian, never the residual, is changed.
#pragma once

#include "springs/spring_model.h"

namespace springs {

/// Lengths below this fraction of l0 count as zero: the direction is undefined there.
inline constexpr double kDegenerateLengthFraction = 1e-12;

/// E = 1/2 k (|x_b - x_a| - l0)^2, J.
double SpringEnergy(const Vector3& position_a, const Vector3& position_b, double stiffness,
                    double rest_length);

/// The force on particle b, N: -k (l - l0) u (a gets its negative). Zero for a degenerate
/// length (by symmetry no direction is preferred).
Vector3 SpringForceOnB(const Vector3& position_a, const Vector3& position_b, double stiffness,
                       double rest_length);

/// The projected Hessian H+ of the design note, N/m, symmetric positive semidefinite
/// (bit-exactly symmetric). For a degenerate length, k I (a bound on the stiffness along any
/// direction the spring may take).
Matrix3 ProjectedSpringHessian(const Vector3& position_a, const Vector3& position_b,
                               double stiffness, double rest_length);

/// The exact Hessian H, N/m (indefinite under compression); for tests and diagnostics.
Matrix3 SpringHessian(const Vector3& position_a, const Vector3& position_b, double stiffness,
                      double rest_length);

}  // namespace springs
