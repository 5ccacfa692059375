// Geometry kernels of rod contacts: closest points between two segments (the axes of two capsules),
// axis-aligned boxes of capsules, static and swept over a time step, and continuous collision
// times of segments whose end points move on straight lines over a step. Stateless and
// allocation-free; the broad phase (spatial_hash.h) and the contact handler (rod_contacts.h)
// build on them.
//
// Design note. The closest-point query follows the structure of Ericson, "Real-Time Collision
// Detection", 5.1.9 (solve the 2x2 normal equations of the two line parameters, clamp one,
// recompute the other, clamp again), with two changes for contacts: (1) zero-length segments are
// points and are handled exactly; (2) (near-)parallel segments, whose closest points are not
// unique, get the middle of their overlap instead of an arbitrary end, so that a rod lying along
// another rod is pushed at the centre of the overlap and not at one end (no spurious torque).
//
// Continuous collision detection (CCD). Over a step every end point moves on a straight line,
// P(tau) = (1 - tau) P_begin + tau P_end for tau in [0, 1] (the sweep the broad phase boxes).
// Three questions, three kernels:
//   - When do two capsules first touch? SegmentTimeOfImpact: conservative advancement (Mirtich
//     1996) on the axis distance d(tau). Every point of a segment moves with a convex
//     combination of its end points' displacements, so |d'(tau)| <= L = max_ij |u_ai - u_bj|
//     (u the end point displacements over the step) and tau += (d - D) / L never steps past the
//     first time d = D. Exact in one iteration when the closest points approach at the bound
//     (translation straight at each other); slower for grazing motion, hence an iteration cap
//     that returns the last safe time, flagged unconverged.
//   - When do the axes themselves pass through each other? SegmentAxesCrossingTime: exact. Two
//     lines meet only when their four end points are coplanar, det[a1 - a0, b0 - a0, b1 - a0] =
//     0, a cubic in tau; its roots in [0, 1] are isolated between the roots of its derivative and
//     bisected, and the first root where the segments (not only their lines) meet is the
//     crossing. This is what tells a pair that went through another from one that passed beside
//     it, whatever the step.
//   - When does a capsule reach a plane? SegmentPlaneTimeOfImpact: exact (the gap of each end
//     point is linear in tau, and a segment's lowest point is one of its ends).
#pragma once

#include <limits>

#include <Eigen/Core>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

/// The closest points of two segments P(s) = p0 + s (p1 - p0) and Q(t) = q0 + t (q1 - q0).
struct SegmentClosestPoints {
  double s = 0;                         ///< in [0, 1], parameter on the first segment.
  double t = 0;                         ///< in [0, 1], parameter on the second segment.
  Vector3 point_a = Vector3::Zero();    ///< P(s), m.
  Vector3 point_b = Vector3::Zero();    ///< Q(t), m.
  double distance_squared = 0;          ///< |P(s) - Q(t)|^2, m^2.
};

/// Closest points between segments [p0, p1] and [q0, q1]. Exact for zero-length segments (points),
/// parallel segments (returns the middle of the overlap of their projections) and intersecting
/// segments (distance 0). Inputs must be finite; the result is then finite.
SegmentClosestPoints ClosestPointsBetweenSegments(const Vector3& p0, const Vector3& p1,
                                                  const Vector3& q0, const Vector3& q1);

/// An axis-aligned box [min, max] in m. Empty (min > max) by default.
struct Aabb {
  Vector3 min = Vector3::Constant(std::numeric_limits<double>::infinity());
  Vector3 max = Vector3::Constant(-std::numeric_limits<double>::infinity());

  /// Grows the box to contain the ball of `radius` (m, >= 0) around `point`.
  void ExtendBall(const Vector3& point, double radius) {
    min = min.cwiseMin(point - Vector3::Constant(radius));
    max = max.cwiseMax(point + Vector3::Constant(radius));
  }
  /// Grows the box by `distance` (m) on every side.
  void Inflate(double distance) {
    min -= Vector3::Constant(distance);
    max += Vector3::Constant(distance);
  }
  /// Closed-interval overlap on all three axes; false if either box is empty or not finite.
  bool Overlaps(const Aabb& other) const {
    return (min.array() <= other.max.array()).all() && (other.min.array() <= max.array()).all();
  }
  bool IsFinite() const { return min.allFinite() && max.allFinite(); }
  /// The largest edge length, m (negative for an empty box).
  double MaxExtent() const { return (max - min).maxCoeff(); }
};

/// The box of the capsule of `radius` (m) around the segment [a, b].
Aabb CapsuleAabb(const Vector3& a, const Vector3& b, double radius);

/// The box of a capsule swept from the segment [a0, b0] to [a1, b1]: the box of both capsules,
/// which contains the convex hull of the four end points inflated by `radius`, hence every capsule
/// whose end points move on straight lines between the two poses.
Aabb SweptCapsuleAabb(const Vector3& a0, const Vector3& b0, const Vector3& a1, const Vector3& b1,
                      double radius);

/// A segment whose end points move on straight lines over a step: end point k is at
/// (1 - tau) begin[k] + tau end[k] for tau in [0, 1] (m).
struct SweptSegment {
  Vector3 begin[2] = {Vector3::Zero(), Vector3::Zero()};  ///< End points at tau = 0, m.
  Vector3 end[2] = {Vector3::Zero(), Vector3::Zero()};    ///< End points at tau = 1, m.
  /// End point k at time tau.
  Vector3 At(int k, double tau) const { return begin[k] + tau * (end[k] - begin[k]); }
};

/// When a swept pair first comes within a distance (SegmentTimeOfImpact, SegmentAxesCrossingTime)
/// or a swept segment reaches a plane (SegmentPlaneTimeOfImpact).
struct TimeOfImpact {
  /// True if it happens within the step, tau in [0, 1]; false if the pair stays apart.
  bool hit = false;
  double time = 1.0;  ///< tau of the first contact when hit (0: already touching); else 1.
  /// The closest points of the two axes at `time` (the plane kernel: s = end point's 0 or 1,
  /// point_a that end point, point_b its projection on the plane).
  SegmentClosestPoints closest;
  /// From b to a (plane: the plane normal) at `time`: the direction of the push that keeps the
  /// pair apart. Zero when the axes coincide there and no direction is defined.
  Vector3 normal = Vector3::Zero();
  int num_iterations = 0;  ///< Conservative-advancement steps or bisection steps taken.
  /// SegmentAxesCrossingTime only: how often the axes meet within the step (odd: the pair ends
  /// on the other side of where it started; coplanar pairs: at most 1). Otherwise hit ? 1 : 0.
  int num_crossings = 0;
  /// False only if SegmentTimeOfImpact ran out of iterations: then `time` is the last time at
  /// which the pair was certainly still apart (a safe, early estimate) and hit is true.
  bool converged = true;
};

/// Options of SegmentTimeOfImpact.
struct TimeOfImpactOptions {
  /// m, > 0: the advancement stops once d(tau) - contact_distance is below this (the returned
  /// time is then at most tolerance / (approach speed) early, never late).
  double distance_tolerance = 1e-6;
  int max_num_iterations = 64;  ///< >= 1.
};

/// The first tau in [0, 1] at which the axes of `a` and `b` come within `contact_distance` (m,
/// >= 0; r_a + r_b for capsules). Already within it at tau = 0: hit at time 0. Zero relative
/// motion: hit only if within it at tau = 0. Never reports a time after the true first contact;
/// see TimeOfImpactOptions for how early. Inputs must be finite.
TimeOfImpact SegmentTimeOfImpact(const SweptSegment& a, const SweptSegment& b,
                                 double contact_distance,
                                 const TimeOfImpactOptions& options = TimeOfImpactOptions());

/// The first tau in [0, 1] at which the axes of `a` and `b` intersect (distance 0, up to
/// round-off of the coordinates): the time at which one passes through the other. `normal` is
/// the common normal of the two axes there, normalize(d_a x d_b), signed so that it points from b
/// to a just before the crossing (the side the pair came from); zero if the axes are parallel
/// there. `num_crossings` counts every meeting within the step (the cubic has at most three
/// roots). Pairs that stay coplanar over the whole step (the cubic vanishes) are tested by
/// conservative advancement to a distance of round-off. Inputs must be finite.
TimeOfImpact SegmentAxesCrossingTime(const SweptSegment& a, const SweptSegment& b);

/// The first tau in [0, 1] at which the capsule of `radius` (m) around `a` reaches the plane
/// normal . x = height (`normal` unit, pointing out of the solid side): the lowest end point's
/// gap normal . p - height - radius reaching 0. Exact. Already at or below it at tau = 0: hit at
/// time 0.
TimeOfImpact SegmentPlaneTimeOfImpact(const SweptSegment& a, double radius, const Vector3& normal,
                                      double height);

/// The two end points of a segment's axis in the world frame: x -+ R(q) (0, 0, l / 2) (the local z
/// axis is the rod tangent). `start` is at -l/2, `end` at +l/2.
void SegmentEndPoints(const Segment& segment, const Vector3& position,
                      const Quaternion& orientation, Vector3* start, Vector3* end);

/// Where two rods passed through each other on a straight sweep of every point from one state to
/// another (RodsCrossed).
struct RodCrossing {
  bool crossed = false;
  bool edges = false;  ///< false: two segment axes met; true: two polyline edges met
  int index_a = -1;    ///< the segment (model index) or edge (along the rod) of the first rod
  int index_b = -1;    ///< the same for the second rod
  double time = 1.0;   ///< tau of that meeting
};

/// Whether rods `rod_a` and `rod_b` passed through each other from `before` to `after`, every
/// point moving on a straight line: an axis of a segment of one meets an axis of a segment of the
/// other, or an edge of one's polyline through its joint points (RodPolyline, closed even where
/// a joint opens) meets one of the other's (SegmentAxesCrossingTime, exact). A rod cannot get
/// to the other side of the other without that; wrapping around it or sliding past an end does
/// not count. The first meeting found, segments before edges. The states must fit the model.
RodCrossing RodsCrossed(const RodModel& model, const RodState& before, const RodState& after,
                        int rod_a, int rod_b);

}  // namespace rod
