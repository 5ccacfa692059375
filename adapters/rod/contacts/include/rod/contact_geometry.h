// Geometry kernels of rod contacts: closest points between two segments (the axes of two capsules)
// and axis-aligned boxes of capsules, static and swept over a time step. Stateless and
// allocation-free; the broad phase (spatial_hash.h) and the contact handler (rod_contacts.h)
// build on them.
//
// Design note. The closest-point query follows the structure of Ericson, "Real-Time Collision
// Detection", 5.1.9 (solve the 2x2 normal equations of the two line parameters, clamp one,
// recompute the other, clamp again), with two changes for contacts: (1) zero-length segments are
// points and are handled exactly; (2) (near-)parallel segments, whose closest points are not
// unique, get the middle of their overlap instead of an arbitrary end, so that a rod lying along
// another rod is pushed at the centre of the overlap and not at one end (no spurious torque).
#pragma once

#include <limits>

#include <Eigen/Core>

#include "rod/rod_model.h"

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

/// The two end points of a segment's axis in the world frame: x -+ R(q) (0, 0, l / 2) (the local z
/// axis is the rod tangent). `start` is at -l/2, `end` at +l/2.
void SegmentEndPoints(const Segment& segment, const Vector3& position,
                      const Quaternion& orientation, Vector3* start, Vector3* end);

}  // namespace rod
