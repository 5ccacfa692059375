// Closest points between segments and capsule boxes (contact_geometry.h).
#include "rod/contact_geometry.h"

#include <algorithm>
#include <cmath>

namespace rod {
namespace {

// A segment whose squared length is below this is a point (m^2; 1e-10 m of length). Rod
// segments are millimetres or longer, so this only catches true degeneracies.
constexpr double kDegenerateLengthSquared = 1e-20;
// Segments are treated as parallel when sin^2 of their angle is below this: then the 2x2 normal
// equations lose about half of the digits and the closest points are (nearly) not unique.
constexpr double kParallelSineSquared = 1e-12;

double Clamp01(double value) { return std::clamp(value, 0.0, 1.0); }

}  // namespace

SegmentClosestPoints ClosestPointsBetweenSegments(const Vector3& p0, const Vector3& p1,
                                                  const Vector3& q0, const Vector3& q1) {
  const Vector3 d1 = p1 - p0;
  const Vector3 d2 = q1 - q0;
  const Vector3 r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0;
  double t = 0;
  if (a <= kDegenerateLengthSquared && e <= kDegenerateLengthSquared) {
    // Two points.
  } else if (a <= kDegenerateLengthSquared) {
    t = Clamp01(f / e);  // a point against a segment
  } else {
    const double c = d1.dot(r);
    if (e <= kDegenerateLengthSquared) {
      s = Clamp01(-c / a);  // a segment against a point
    } else {
      const double b = d1.dot(d2);
      const double denominator = a * e - b * b;  // = |d1 x d2|^2 >= 0
      if (denominator > kParallelSineSquared * a * e) {
        s = Clamp01((b * f - c * e) / denominator);
      } else {
        // Parallel: the projections of q0 and q1 onto the first line are at -c/a and (b - c)/a.
        // Take the middle of their overlap with [0, 1]; without overlap this clamps to the
        // nearer end of the first segment.
        const double s_q0 = -c / a;
        const double s_q1 = (b - c) / a;
        const double low = std::max(0.0, std::min(s_q0, s_q1));
        const double high = std::min(1.0, std::max(s_q0, s_q1));
        s = Clamp01(0.5 * (low + high));
      }
      // The point of the second line closest to P(s), clamped; if clamped, recompute s for that
      // end of the second segment (Ericson 5.1.9).
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = Clamp01(-c / a);
      } else if (t > 1) {
        t = 1;
        s = Clamp01((b - c) / a);
      }
    }
  }
  SegmentClosestPoints result;
  result.s = s;
  result.t = t;
  result.point_a = p0 + s * d1;
  result.point_b = q0 + t * d2;
  result.distance_squared = (result.point_a - result.point_b).squaredNorm();
  return result;
}

Aabb CapsuleAabb(const Vector3& a, const Vector3& b, double radius) {
  Aabb box;
  box.ExtendBall(a, radius);
  box.ExtendBall(b, radius);
  return box;
}

Aabb SweptCapsuleAabb(const Vector3& a0, const Vector3& b0, const Vector3& a1, const Vector3& b1,
                      double radius) {
  Aabb box = CapsuleAabb(a0, b0, radius);
  box.ExtendBall(a1, radius);
  box.ExtendBall(b1, radius);
  return box;
}

void SegmentEndPoints(const Segment& segment, const Vector3& position,
                      const Quaternion& orientation, Vector3* start, Vector3* end) {
  const Vector3 half_axis = orientation * Vector3(0, 0, 0.5 * segment.length);
  *start = position - half_axis;
  *end = position + half_axis;
}

}  // namespace rod
