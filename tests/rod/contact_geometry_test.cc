// Checks the closest points between segments against dense sampling of both parameters for
// random, parallel, crossing, near-parallel and degenerate segments, and the capsule boxes.
#include "rod/contact_geometry.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace rod {
namespace {

// Samples per parameter of the dense reference (the grid has (kSamples + 1)^2 points).
constexpr int kSamples = 400;
// Round-off of a distance of order-1 segments: a handful of ulps of the coordinates, m.
constexpr double kRoundOff = 1e-12;

// The minimum distance over the sampling grid; the true minimum is within the grid error
// 0.5 (|d1| + |d2|) / kSamples below it.
double SampledMinimumDistance(const Vector3& p0, const Vector3& p1, const Vector3& q0,
                              const Vector3& q1) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= kSamples; ++i) {
    const Vector3 p = p0 + (p1 - p0) * (static_cast<double>(i) / kSamples);
    for (int j = 0; j <= kSamples; ++j) {
      const Vector3 q = q0 + (q1 - q0) * (static_cast<double>(j) / kSamples);
      best = std::min(best, (p - q).norm());
    }
  }
  return best;
}

// The result is consistent (parameters in [0, 1], points on the segments, distance of the
// points), no sample is closer, and it is within the grid error of the best sample.
// `allowed_excess` (m) is how much farther than the best sample the result may be.
void ExpectMatchesSampling(const Vector3& p0, const Vector3& p1, const Vector3& q0,
                           const Vector3& q1, double allowed_excess = 0.0) {
  const SegmentClosestPoints closest = ClosestPointsBetweenSegments(p0, p1, q0, q1);
  ASSERT_GE(closest.s, 0.0);
  ASSERT_LE(closest.s, 1.0);
  ASSERT_GE(closest.t, 0.0);
  ASSERT_LE(closest.t, 1.0);
  EXPECT_LT((closest.point_a - (p0 + closest.s * (p1 - p0))).norm(), kRoundOff);
  EXPECT_LT((closest.point_b - (q0 + closest.t * (q1 - q0))).norm(), kRoundOff);
  EXPECT_NEAR(closest.distance_squared, (closest.point_a - closest.point_b).squaredNorm(),
              kRoundOff);
  const double distance = std::sqrt(closest.distance_squared);
  const double sampled = SampledMinimumDistance(p0, p1, q0, q1);
  const double grid_error = 0.5 * ((p1 - p0).norm() + (q1 - q0).norm()) / kSamples;
  EXPECT_LE(distance, sampled + allowed_excess + kRoundOff) << "a sample is closer";
  EXPECT_GE(distance, sampled - grid_error - kRoundOff);
}

Vector3 RandomPoint(std::mt19937* random, double scale) {
  std::uniform_real_distribution<double> uniform(-scale, scale);
  return Vector3(uniform(*random), uniform(*random), uniform(*random));
}

TEST(ClosestPointsBetweenSegmentsTest, RandomSegmentsMatchDenseSampling) {
  std::mt19937 random(20261212);
  for (int trial = 0; trial < 200; ++trial) {
    const Vector3 p0 = RandomPoint(&random, 1.0);
    const Vector3 p1 = RandomPoint(&random, 1.0);
    const Vector3 q0 = RandomPoint(&random, 1.0);
    const Vector3 q1 = RandomPoint(&random, 1.0);
    SCOPED_TRACE(trial);
    ExpectMatchesSampling(p0, p1, q0, q1);
  }
}

TEST(ClosestPointsBetweenSegmentsTest, ParallelSegmentsMatchDenseSampling) {
  std::mt19937 random(7);
  for (int trial = 0; trial < 100; ++trial) {
    const Vector3 p0 = RandomPoint(&random, 1.0);
    const Vector3 direction = RandomPoint(&random, 1.0);
    const Vector3 offset = RandomPoint(&random, 0.5);
    std::uniform_real_distribution<double> parameter(-1.5, 1.5);
    // Same or opposite direction, overlapping or not, collinear (every fourth trial) or offset.
    const Vector3 shift = trial % 4 == 0 ? Vector3::Zero() : offset;
    const Vector3 q0 = p0 + shift + parameter(random) * direction;
    const Vector3 q1 = p0 + shift + parameter(random) * direction;
    SCOPED_TRACE(trial);
    ExpectMatchesSampling(p0, p0 + direction, q0, q1);
  }
}

TEST(ClosestPointsBetweenSegmentsTest, ParallelOverlapGivesTheMiddleOfTheOverlap) {
  const SegmentClosestPoints closest = ClosestPointsBetweenSegments(
      Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(2, 1, 0), Vector3(0.5, 1, 0));
  EXPECT_NEAR(closest.s, 0.75, kRoundOff);
  EXPECT_NEAR(closest.point_a.x(), 0.75, kRoundOff);
  EXPECT_NEAR(closest.point_b.x(), 0.75, kRoundOff);
  EXPECT_NEAR(closest.distance_squared, 1.0, kRoundOff);
}

TEST(ClosestPointsBetweenSegmentsTest, NearlyParallelSegmentsMatchDenseSampling) {
  // Below the parallel threshold (sin^2 < 1e-12) the middle of the overlap is returned on
  // purpose; its distance exceeds the minimum by at most sin(angle) times the overlap length.
  constexpr double kOverlapLength = 0.7;  // m, of the segments below
  for (double angle : {1e-2, 1e-4, 1e-6, 1e-8, 1e-10}) {
    const Vector3 q0(0.3, 0.2, 0.0);
    const Vector3 q1 = q0 + Vector3(std::cos(angle), std::sin(angle), 0.0) * 1.2;
    SCOPED_TRACE(angle);
    const double excess = angle <= 1e-6 ? std::sin(angle) * kOverlapLength : 0.0;
    ExpectMatchesSampling(Vector3::Zero(), Vector3::UnitX(), q0, q1, excess);
  }
}

TEST(ClosestPointsBetweenSegmentsTest, CrossingSegmentsHaveZeroDistanceAtTheCrossing) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> parameter(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Vector3 crossing = RandomPoint(&random, 1.0);
    const Vector3 d1 = RandomPoint(&random, 1.0);
    const Vector3 d2 = RandomPoint(&random, 1.0);
    const double s = parameter(random);
    const double t = parameter(random);
    const Vector3 p0 = crossing - s * d1;
    const Vector3 q0 = crossing - t * d2;
    const SegmentClosestPoints closest = ClosestPointsBetweenSegments(p0, p0 + d1, q0, q0 + d2);
    EXPECT_LT(std::sqrt(closest.distance_squared), 1e-10);
    EXPECT_LT((closest.point_a - crossing).norm(), 1e-9);
    SCOPED_TRACE(trial);
    ExpectMatchesSampling(p0, p0 + d1, q0, q0 + d2);
  }
}

TEST(ClosestPointsBetweenSegmentsTest, DegenerateSegmentsAreHandledAsPoints) {
  const Vector3 point(0.2, 0.5, -0.1);
  const Vector3 q0(-1, 0, 0);
  const Vector3 q1(1, 0, 0);
  // Point against segment, segment against point, point against point.
  SegmentClosestPoints closest = ClosestPointsBetweenSegments(point, point, q0, q1);
  EXPECT_NEAR(closest.t, 0.6, kRoundOff);
  EXPECT_NEAR(closest.distance_squared, 0.26, kRoundOff);
  closest = ClosestPointsBetweenSegments(q0, q1, point, point);
  EXPECT_NEAR(closest.s, 0.6, kRoundOff);
  EXPECT_NEAR(closest.distance_squared, 0.26, kRoundOff);
  closest = ClosestPointsBetweenSegments(point, point, q1, q1);
  EXPECT_NEAR(closest.distance_squared, (point - q1).squaredNorm(), kRoundOff);
  // Beyond the end of the segment the end point is closest.
  closest = ClosestPointsBetweenSegments(Vector3(3, 1, 0), Vector3(3, 1, 0), q0, q1);
  EXPECT_EQ(closest.t, 1.0);
  std::mt19937 random(3);
  for (int trial = 0; trial < 50; ++trial) {
    const Vector3 p = RandomPoint(&random, 1.0);
    SCOPED_TRACE(trial);
    ExpectMatchesSampling(p, p, RandomPoint(&random, 1.0), RandomPoint(&random, 1.0));
    ExpectMatchesSampling(RandomPoint(&random, 1.0), RandomPoint(&random, 1.0), p, p);
  }
}

TEST(ClosestPointsBetweenSegmentsTest, ResultIsSymmetricInTheTwoSegments) {
  std::mt19937 random(5);
  for (int trial = 0; trial < 100; ++trial) {
    const Vector3 p0 = RandomPoint(&random, 1.0);
    const Vector3 p1 = RandomPoint(&random, 1.0);
    const Vector3 q0 = RandomPoint(&random, 1.0);
    const Vector3 q1 = RandomPoint(&random, 1.0);
    const SegmentClosestPoints forward = ClosestPointsBetweenSegments(p0, p1, q0, q1);
    const SegmentClosestPoints backward = ClosestPointsBetweenSegments(q0, q1, p0, p1);
    EXPECT_NEAR(forward.distance_squared, backward.distance_squared, kRoundOff);
  }
}

TEST(CapsuleAabbTest, SweptBoxContainsEveryInterpolatedCapsule) {
  std::mt19937 random(13);
  constexpr double kRadius = 0.05;
  for (int trial = 0; trial < 50; ++trial) {
    const Vector3 a0 = RandomPoint(&random, 1.0);
    const Vector3 b0 = RandomPoint(&random, 1.0);
    const Vector3 a1 = RandomPoint(&random, 1.0);
    const Vector3 b1 = RandomPoint(&random, 1.0);
    const Aabb swept = SweptCapsuleAabb(a0, b0, a1, b1, kRadius);
    for (int i = 0; i <= 10; ++i) {
      const double alpha = i / 10.0;
      const Aabb capsule =
          CapsuleAabb((1 - alpha) * a0 + alpha * a1, (1 - alpha) * b0 + alpha * b1, kRadius);
      EXPECT_TRUE((swept.min.array() <= capsule.min.array() + kRoundOff).all());
      EXPECT_TRUE((swept.max.array() >= capsule.max.array() - kRoundOff).all());
    }
  }
  const Aabb box = CapsuleAabb(Vector3(0, 0, 0), Vector3(1, 0, 0), 0.1);
  EXPECT_NEAR(box.min.x(), -0.1, kRoundOff);
  EXPECT_NEAR(box.max.x(), 1.1, kRoundOff);
  EXPECT_NEAR(box.MaxExtent(), 1.2, kRoundOff);
}

TEST(CapsuleAabbTest, EmptyAndNonFiniteBoxesOverlapNothing) {
  const Aabb empty;
  const Aabb unit = CapsuleAabb(Vector3::Zero(), Vector3::Zero(), 1.0);
  EXPECT_FALSE(empty.Overlaps(unit));
  EXPECT_FALSE(unit.Overlaps(empty));
  Aabb not_finite = unit;
  not_finite.min.x() = std::nan("");
  EXPECT_FALSE(not_finite.Overlaps(unit));
  EXPECT_TRUE(unit.Overlaps(unit));
}

TEST(SegmentEndPointsTest, EndsLieAlongTheLocalZAxis) {
  Segment segment;
  segment.length = 2.0;
  const Quaternion quarter_turn_about_y(Eigen::AngleAxisd(M_PI / 2, Vector3::UnitY()));
  Vector3 start, end;
  SegmentEndPoints(segment, Vector3(1, 2, 3), quarter_turn_about_y, &start, &end);
  EXPECT_LT((start - Vector3(0, 2, 3)).norm(), kRoundOff);
  EXPECT_LT((end - Vector3(2, 2, 3)).norm(), kRoundOff);
}

}  // namespace
}  // namespace rod
