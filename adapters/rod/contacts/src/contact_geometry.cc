// Closest points between segments, capsule boxes and continuous collision times
// (contact_geometry.h).
#include "rod/contact_geometry.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace rod {
namespace {

// A segment whose squared length is below this is a point (m^2; 1e-10 m of length). Rod
// segments are millimetres or longer, so this only catches true degeneracies.
constexpr double kDegenerateLengthSquared = 1e-20;
// Segments are treated as parallel when sin^2 of their angle is below this: then the 2x2 normal
// equations lose about half of the digits and the closest points are (nearly) not unique.
constexpr double kParallelSineSquared = 1e-12;

// Coordinates are known to about this relative precision after the arithmetic of a sweep; the
// axes "meet" when their distance is below this times the size of the problem (segment lengths
// plus motion), and a cubic whose coefficients are all below it (relative) vanishes: the pair
// stays coplanar over the step.
constexpr double kRelativeRoundOff = 1e-10;
// Bisection steps of a root of the coplanarity cubic: 2^-60 of the step is below double
// precision of tau.
constexpr int kNumBisections = 60;

double Clamp01(double value) { return std::clamp(value, 0.0, 1.0); }

int Sign(double value) { return (value > 0) - (value < 0); }

SegmentClosestPoints ClosestAt(const SweptSegment& a, const SweptSegment& b, double tau) {
  return ClosestPointsBetweenSegments(a.At(0, tau), a.At(1, tau), b.At(0, tau), b.At(1, tau));
}

// Fills the hit fields of `result` at `tau` from the closest points there (normal b -> a, or
// zero when the axes touch).
void SetContact(const SweptSegment& a, const SweptSegment& b, double tau, TimeOfImpact* result) {
  result->hit = true;
  result->num_crossings = 1;
  result->time = tau;
  result->closest = ClosestAt(a, b, tau);
  const Vector3 difference = result->closest.point_a - result->closest.point_b;
  const double distance = difference.norm();
  result->normal = distance > 0 ? Vector3(difference / distance) : Vector3::Zero();
}

// c0 + c1 tau + c2 tau^2 + c3 tau^3.
double Cubic(const double c[4], double tau) { return c[0] + tau * (c[1] + tau * (c[2] + tau * c[3])); }

// The roots in (0, 1) of the derivative c1 + 2 c2 tau + 3 c3 tau^2, sorted, appended to
// `points` (which holds 0); then 1 is appended. Between consecutive points the cubic is monotone.
void MonotoneBreakpoints(const double c[4], double points[4], int* count) {
  const double qa = 3 * c[3], qb = 2 * c[2], qc = c[1];
  double roots[2];
  int num_roots = 0;
  if (qa != 0) {
    const double discriminant = qb * qb - 4 * qa * qc;
    if (discriminant >= 0) {
      // The stable form of the quadratic formula (no cancellation in q).
      const double q = -0.5 * (qb + (qb >= 0 ? 1 : -1) * std::sqrt(discriminant));
      roots[num_roots++] = q / qa;
      if (q != 0) roots[num_roots++] = qc / q;
    }
  } else if (qb != 0) {
    roots[num_roots++] = -qc / qb;
  }
  std::sort(roots, roots + num_roots);
  *count = 1;
  for (int i = 0; i < num_roots; ++i) {
    if (roots[i] > 0 && roots[i] < 1) points[(*count)++] = roots[i];
  }
  points[(*count)++] = 1.0;
}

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

TimeOfImpact SegmentTimeOfImpact(const SweptSegment& a, const SweptSegment& b,
                                 double contact_distance, const TimeOfImpactOptions& options) {
  // The Lipschitz bound of d(tau): the relative displacement of any pair of axis points is a
  // convex combination of the relative displacements of the end points.
  double bound = 0;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      bound = std::max(bound, ((a.end[i] - a.begin[i]) - (b.end[j] - b.begin[j])).norm());
    }
  }
  TimeOfImpact result;
  double tau = 0;
  for (int iteration = 0;; ++iteration) {
    result.num_iterations = iteration;
    const SegmentClosestPoints closest = ClosestAt(a, b, tau);
    const double gap = std::sqrt(closest.distance_squared) - contact_distance;
    if (gap <= options.distance_tolerance) {
      SetContact(a, b, tau, &result);
      return result;
    }
    if (iteration >= options.max_num_iterations) {
      // Still apart at tau, and every earlier time was too: a safe early estimate.
      SetContact(a, b, tau, &result);
      result.converged = false;
      return result;
    }
    const double next = bound > 0 ? tau + gap / bound : 2.0;
    if (!(next <= 1.0)) {
      result.closest = ClosestAt(a, b, 1.0);
      result.num_iterations = iteration + 1;
      return result;  // d cannot fall to the contact distance before the step ends
    }
    tau = next;
  }
}

TimeOfImpact SegmentAxesCrossingTime(const SweptSegment& a, const SweptSegment& b) {
  // A quick exit for pairs that stay apart: d(tau) >= d(0) - L tau and d(tau) >= d(1) - L (1 - tau)
  // with L the Lipschitz bound of SegmentTimeOfImpact, so the axes can only meet if
  // d(0) + d(1) <= L. Resting and sliding contacts (axes r_a + r_b apart, small motion) stop here.
  {
    double bound = 0;
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        bound = std::max(bound, ((a.end[i] - a.begin[i]) - (b.end[j] - b.begin[j])).norm());
      }
    }
    const SegmentClosestPoints at_end = ClosestAt(a, b, 1.0);
    const double d_end = std::sqrt(at_end.distance_squared);
    if (d_end > bound * (1 + kRelativeRoundOff)) {
      TimeOfImpact apart;
      apart.closest = at_end;
      return apart;
    }
    const double d_begin = std::sqrt(ClosestAt(a, b, 0.0).distance_squared);
    if (d_begin + d_end > bound * (1 + kRelativeRoundOff)) {
      TimeOfImpact apart;
      apart.closest = at_end;
      return apart;
    }
  }
  // det[d_a, d_b, w] with d_a = a1 - a0, d_b = b1 - b0, w = b0 - a0, each X(tau) = X0 + tau X1:
  // (d_a x d_b) . w expanded in powers of tau.
  const Vector3 da0 = a.begin[1] - a.begin[0], da1 = (a.end[1] - a.end[0]) - da0;
  const Vector3 db0 = b.begin[1] - b.begin[0], db1 = (b.end[1] - b.end[0]) - db0;
  const Vector3 w0 = b.begin[0] - a.begin[0], w1 = (b.end[0] - a.end[0]) - w0;
  const Vector3 cross0 = da0.cross(db0);
  const Vector3 cross1 = da0.cross(db1) + da1.cross(db0);
  const Vector3 cross2 = da1.cross(db1);
  const double c[4] = {cross0.dot(w0), cross0.dot(w1) + cross1.dot(w0),
                       cross1.dot(w1) + cross2.dot(w0), cross2.dot(w1)};
  const double length_scale = da0.norm() + da1.norm() + db0.norm() + db1.norm() + w0.norm() +
                              w1.norm();
  const double tolerance = kRelativeRoundOff * length_scale;
  TimeOfImpact result;
  const double cubic_scale = (da0.norm() + da1.norm()) * (db0.norm() + db1.norm()) * length_scale;
  if (std::abs(c[0]) + std::abs(c[1]) + std::abs(c[2]) + std::abs(c[3]) <=
      kRelativeRoundOff * cubic_scale) {
    // Coplanar over the whole step (or a point-like segment): the cubic says nothing.
    TimeOfImpactOptions options;
    options.distance_tolerance = tolerance;
    result = SegmentTimeOfImpact(a, b, 0.0, options);
    result.num_crossings = result.hit ? 1 : 0;
    return result;
  }
  double points[4] = {0, 0, 0, 0};
  int num_points = 0;
  MonotoneBreakpoints(c, points, &num_points);
  // Each monotone piece holds at most one root. The side a root is approached from is the sign
  // of the cubic at the start of its piece (or of an earlier piece if that start is the root).
  int sign_before = 0;
  double value_low = Cubic(c, points[0]);
  double last_root = -1;
  for (int piece = 0; piece + 1 < num_points; ++piece) {
    double low = points[piece], high = points[piece + 1];
    const double value_high = Cubic(c, high);
    double root = -1;
    int side_sign = sign_before;  // the cubic's sign just before `root`
    if (value_low == 0) {
      root = low;
    } else if (Sign(value_low) != Sign(value_high)) {
      side_sign = Sign(value_low);
      double f_low = value_low;
      for (int k = 0; k < kNumBisections && high - low > 0; ++k) {
        ++result.num_iterations;
        const double middle = 0.5 * (low + high);
        const double f_middle = Cubic(c, middle);
        if (f_middle == 0) {
          low = high = middle;
        } else if (Sign(f_middle) == Sign(f_low)) {
          low = middle, f_low = f_middle;
        } else {
          high = middle;
        }
      }
      root = 0.5 * (low + high);
    }
    if (value_low != 0) sign_before = Sign(value_low);
    if (value_high != 0) sign_before = Sign(value_high);
    // A root at the shared end of two pieces is seen by both: count it once.
    if (root >= 0 && root != last_root) {
      last_root = root;
      const SegmentClosestPoints closest = ClosestAt(a, b, root);
      if (closest.distance_squared <= tolerance * tolerance) {
        ++result.num_crossings;
        if (!result.hit) {
          result.hit = true;
          result.time = root;
          result.closest = closest;
          const Vector3 common = (a.At(1, root) - a.At(0, root)).cross(b.At(1, root) - b.At(0, root));
          // D = (d_a x d_b) . (b0 - a0) = -|d_a x d_b| x (the signed distance from b to a along
          // the common normal): a on the +common side of b before the crossing means D < 0.
          int side = -side_sign;
          if (side == 0) side = -Sign(value_high);  // crossing at tau = 0: the side after
          const double norm = common.norm();
          result.normal =
              norm > 0 && side != 0 ? Vector3(side * common / norm) : Vector3::Zero();
        }
      }
    }
    value_low = value_high;
  }
  if (!result.hit) result.closest = ClosestAt(a, b, 1.0);
  return result;
}

TimeOfImpact SegmentPlaneTimeOfImpact(const SweptSegment& a, double radius, const Vector3& normal,
                                      double height) {
  // Each end point's gap is linear in tau; the capsule's lowest point is at an end (or along
  // the whole axis when it is parallel to the plane), so the earliest end decides.
  constexpr double kNever = 2.0;
  double times[2] = {kNever, kNever};
  for (int k = 0; k < 2; ++k) {
    const double gap_begin = normal.dot(a.begin[k]) - height - radius;
    const double gap_end = normal.dot(a.end[k]) - height - radius;
    if (gap_begin <= 0) {
      times[k] = 0;
    } else if (gap_end <= 0) {
      times[k] = gap_begin / (gap_begin - gap_end);
    }
  }
  TimeOfImpact result;
  result.normal = normal;
  const double first = std::min(times[0], times[1]);
  const double tau = first <= 1.0 ? first : 1.0;
  // Both ends at once (the axis parallel to the plane): the contact is the middle.
  double s = times[0] <= times[1] ? 0.0 : 1.0;
  if (first <= 1.0 && std::abs(times[0] - times[1]) <= kRelativeRoundOff) s = 0.5;
  result.hit = first <= 1.0;
  result.time = tau;
  result.closest.s = s;
  result.closest.point_a = (1 - s) * a.At(0, tau) + s * a.At(1, tau);
  const double distance = normal.dot(result.closest.point_a) - height;
  result.closest.point_b = result.closest.point_a - distance * normal;
  result.closest.distance_squared = distance * distance;
  return result;
}

void SegmentEndPoints(const Segment& segment, const Vector3& position,
                      const Quaternion& orientation, Vector3* start, Vector3* end) {
  const Vector3 half_axis = orientation * Vector3(0, 0, 0.5 * segment.length);
  *start = position - half_axis;
  *end = position + half_axis;
}

RodCrossing RodsCrossed(const RodModel& model, const RodState& before, const RodState& after,
                        int rod_a, int rod_b) {
  auto sweep = [](const Vector3& p0, const Vector3& p1, const Vector3& q0, const Vector3& q1) {
    SweptSegment swept;
    swept.begin[0] = p0, swept.begin[1] = p1, swept.end[0] = q0, swept.end[1] = q1;
    return swept;
  };
  // Per rod: its segments' swept axes with their model indices, and its swept polyline edges.
  std::vector<SweptSegment> axes[2], edges[2];
  std::vector<int> segment_indices[2];
  const int rods[2] = {rod_a, rod_b};
  for (int side = 0; side < 2; ++side) {
    for (int s = 0; s < model.num_segments(); ++s) {
      const Segment& segment = model.segments()[s];
      if (segment.rod != rods[side]) continue;
      Vector3 p0, p1, q0, q1;
      SegmentEndPoints(segment, before.positions[s], before.orientations[s], &p0, &p1);
      SegmentEndPoints(segment, after.positions[s], after.orientations[s], &q0, &q1);
      axes[side].push_back(sweep(p0, p1, q0, q1));
      segment_indices[side].push_back(s);
    }
    const std::vector<Vector3> p = RodPolyline(model, before, rods[side]);
    const std::vector<Vector3> q = RodPolyline(model, after, rods[side]);
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
      edges[side].push_back(sweep(p[i], p[i + 1], q[i], q[i + 1]));
    }
  }
  for (const auto* family : {axes, edges}) {
    for (std::size_t i = 0; i < family[0].size(); ++i) {
      const SweptSegment& a = family[0][i];
      const Aabb box_a = SweptCapsuleAabb(a.begin[0], a.begin[1], a.end[0], a.end[1], 0);
      for (std::size_t k = 0; k < family[1].size(); ++k) {
        const SweptSegment& b = family[1][k];
        if (!box_a.Overlaps(SweptCapsuleAabb(b.begin[0], b.begin[1], b.end[0], b.end[1], 0))) {
          continue;
        }
        const TimeOfImpact meeting = SegmentAxesCrossingTime(a, b);
        if (!meeting.hit) continue;
        RodCrossing crossing;
        crossing.crossed = true;
        crossing.edges = family == edges;
        crossing.index_a = crossing.edges ? static_cast<int>(i) : segment_indices[0][i];
        crossing.index_b = crossing.edges ? static_cast<int>(k) : segment_indices[1][k];
        crossing.time = meeting.time;
        return crossing;
      }
    }
  }
  return RodCrossing();
}

}  // namespace rod
