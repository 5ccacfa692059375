// Stateless constraint kernels of the Cosserat rod (docs/rod_simulator.md, "Constraints"): the
// value and Jacobians of the zero-stretch and bend-twist rows of one joint, the quaternion update
// q <- normalize(q + G(q) dphi), and the hemisphere rule for quaternions.
#pragma once

#include <vector>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

/// [v]x, the cross-product matrix: Skew(v) u = v x u.
Matrix3 Skew(const Vector3& v);

/// (0, u) (x) q for a pure quaternion (0, u): the quaternion velocity building block.
Quaternion PureTimes(const Vector3& u, const Quaternion& q);

/// q <- normalize(q + 1/2 (0, dphi) (x) q): applies a world-frame rotation vector dphi (rad).
void ApplyRotation(const Vector3& rotation_vector, Quaternion* q);

/// Returns q or -q, whichever has a non-negative dot product with `reference`. Use it on any
/// externally supplied orientation before comparing it with the current one.
Quaternion AlignHemisphere(const Quaternion& q, const Quaternion& reference);

/// The discrete Darboux vector (2 / lbar) Im(rq) with rq = conj(q_a) q_b moved into the
/// hemisphere of `rest_relative_rotation`. 1/m.
Vector3 DarbouxVector(const Quaternion& q_a, const Quaternion& q_b,
                      const Quaternion& rest_relative_rotation, double average_length);

/// Constraint value C (6) and Jacobians dC/d(dx_a, dphi_a), dC/d(dx_b, dphi_b) (6x6 each) of one
/// joint at the given poses. C rows 0-2: (x_a + R_a c_a) - (x_b + R_b c_b) in m; rows 3-5:
/// Omega - Omega_0 in 1/m, expressed in a's body frame. Any output pointer may be null.
void EvaluateJoint(const Joint& joint, const Vector3& x_a, const Quaternion& q_a,
                   const Vector3& x_b, const Quaternion& q_b, Vector6* value, Matrix6* jacobian_a,
                   Matrix6* jacobian_b);

/// The 6x6 inverse generalised mass of a segment at orientation q: diag(m^-1 I, R I^-1 R^T)
/// (zero for fixed segments).
Matrix6 InverseMassMatrix(const Segment& segment, const Quaternion& q);

/// World inertia tensor R diag(I) R^T in kg m^2.
Matrix3 WorldInertia(const Segment& segment, const Quaternion& q);

/// The residual C(p) + alpha_tilde lambda of every joint of the state (6 per joint, resized)
/// for time step h: the nonlinear XPBD residual.
void ConstraintResidual(const RodModel& model, const RodState& state, double time_step_in_seconds,
                        Eigen::VectorXd* residual);

/// The weights that make the residual of each joint row dimensionless, the units of the outer
/// tolerance (solver.constraint_tolerance): 1 / lbar on the stretch rows (a gap relative to the
/// segment length, a strain) and lbar on the bend-twist rows (a curvature error times the
/// length it acts over, an angle in rad). A rod whose joints all satisfy |w r| <= tol has a length
/// (polyline through the joint points) within tol relative of the length its stretch rows' elastic
/// term alpha_tilde lambda allows, whatever its length and segment count. 6 per joint.
Eigen::VectorXd ConstraintRowScales(const RodModel& model);

// The two stages RodSimulator and RodCeresStepper share. Inline on purpose: compiled into each
// caller, their floating-point contraction is that of the code they replaced, so trajectories
// (and every iteration count in docs/) stay bit for bit what they were.

/// The external-force effect per segment (world frame, N and N m): the sum of the model's
/// ExternalForce entries on each segment.
inline void GatherExternalForces(const RodModel& model, std::vector<Vector3>* forces,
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

/// Algorithm 1, lines 1-4, for every free segment: v += h (g + f / m); x += h v;
/// w += h I^-1 (tau - w x I w) in the world frame, then q <- normalize(q + h/2 (0, w) q).
inline void PredictSegments(const RodModel& model, double h, const std::vector<Vector3>& forces,
                            const std::vector<Vector3>& torques, RodState* state) {
  const Vector3& gravity = model.effects().gravity;
  for (int s = 0; s < model.num_segments(); ++s) {
    const Segment& segment = model.segments()[s];
    if (segment.fixed) continue;
    Vector3& v = state->velocities[s];
    v += h * (gravity + segment.inverse_mass * forces[s]);
    state->positions[s] += h * v;
    Vector3& w = state->angular_velocities[s];
    Quaternion& q = state->orientations[s];
    const Matrix3 rotation = q.toRotationMatrix();
    const Vector3 body_w = rotation.transpose() * w;
    const Vector3 body_torque =
        rotation.transpose() * torques[s] - body_w.cross(segment.inertia.cwiseProduct(body_w));
    w += h * (rotation * segment.inverse_inertia.cwiseProduct(body_torque));
    ApplyRotation(h * w, &q);
  }
}

}  // namespace rod
