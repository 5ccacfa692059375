// Checks the closest points between segments against dense sampling of both parameters for
// random, parallel, crossing, near-parallel and degenerate segments, the capsule boxes, and the
// continuous collision times against analytic crossing times and against sampling in time.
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


// A segment from p0 to p1 that translates by `motion` over the step.
SweptSegment Translating(const Vector3& p0, const Vector3& p1, const Vector3& motion) {
  SweptSegment swept;
  swept.begin[0] = p0, swept.begin[1] = p1;
  swept.end[0] = p0 + motion, swept.end[1] = p1 + motion;
  return swept;
}

// Times from the closed forms below are exact up to a few ulps.
constexpr double kTimeRoundOff = 1e-12;
// SegmentTimeOfImpact stops within its distance tolerance of the contact distance; at the
// approach speeds of these tests (>= 0.5 m per step) that is at most 2x this in tau.
constexpr double kAdvancementTolerance = 1e-9;

TimeOfImpactOptions TightOptions() {
  TimeOfImpactOptions options;
  options.distance_tolerance = kAdvancementTolerance;
  options.max_num_iterations = 1000;
  return options;
}

TEST(SegmentTimeOfImpactTest, PerpendicularSegmentsApproachingAtConstantSpeedTouchOnTime) {
  // b (along z) 1 m above a (along x), moving 2 m down over the step: the axes are 1 - 2 tau
  // apart, the capsules (0.2 m together) touch at tau = 0.4, in one advancement step.
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(0, 1, -1), Vector3(0, 1, 1), Vector3(0, -2, 0));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.2, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_TRUE(toi.converged);
  EXPECT_NEAR(toi.time, 0.4, kTimeRoundOff);
  EXPECT_LE(toi.num_iterations, 2);
  EXPECT_LT((toi.normal - Vector3(0, -1, 0)).norm(), kTimeRoundOff);
  EXPECT_NEAR(std::sqrt(toi.closest.distance_squared), 0.2, kTimeRoundOff);
}

TEST(SegmentTimeOfImpactTest, BothSegmentsMovingTouchAtTheRelativeTime) {
  // a rises 0.5 m while b falls 1.5 m: the gap 1 - 2 tau reaches 0.1 at tau = 0.45. b also
  // slides along its axis, so the bound on the speed is not attained: several steps.
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3(0.3, 0.5, 0));
  const SweptSegment b =
      Translating(Vector3(0, 1, -1), Vector3(0, 1, 1), Vector3(0.3, -1.5, 0.2));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.1, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_LE(toi.time, 0.45 + kTimeRoundOff);
  EXPECT_NEAR(toi.time, 0.45, kAdvancementTolerance);
}

TEST(SegmentTimeOfImpactTest, ParallelSegmentsApproachingTouchOnTime) {
  const SweptSegment a = Translating(Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(0.5, 1, 0), Vector3(1.5, 1, 0), Vector3(0, -2, 0));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.01, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_NEAR(toi.time, 0.495, kTimeRoundOff);
  // The middle of the overlap [0.5, 1] of the two axes.
  EXPECT_NEAR(toi.closest.point_a.x(), 0.75, kTimeRoundOff);
}

TEST(SegmentTimeOfImpactTest, GrazingPassAtCornerTouchesAtTheAnalyticTime) {
  // b (along z) sweeps along -x from x = 3 to x = -3 at height c = 0.05 over a = [-1, 1] on x:
  // its axis distance is sqrt((x - 1)^2 + c^2) before it is over a, so capsules of 0.1 m touch
  // at x = 1 + sqrt(0.1^2 - c^2), i.e. tau = (3 - x) / 6.
  const double c = 0.05;
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(3, c, -0.5), Vector3(3, c, 0.5), Vector3(-6, 0, 0));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.1, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_TRUE(toi.converged);
  const double expected = (3 - (1 + std::sqrt(0.1 * 0.1 - c * c))) / 6;
  EXPECT_LE(toi.time, expected + kTimeRoundOff) << "never later than the contact";
  EXPECT_NEAR(toi.time, expected, 2 * kAdvancementTolerance);
  // The axes never meet: b passes 5 cm above a.
  EXPECT_FALSE(SegmentAxesCrossingTime(a, b).hit);
}

TEST(SegmentTimeOfImpactTest, GrazingPassFartherThanTheContactDistanceIsNoContact) {
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b =
      Translating(Vector3(3, 0.15, -0.5), Vector3(3, 0.15, 0.5), Vector3(-6, 0, 0));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.1, TightOptions());
  EXPECT_FALSE(toi.hit);
  EXPECT_EQ(toi.time, 1.0);
}

TEST(SegmentTimeOfImpactTest, ApproachThatStopsShortIsNoContactWithinTheStep) {
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(0, 1, -1), Vector3(0, 1, 1), Vector3(0, -0.5, 0));
  EXPECT_FALSE(SegmentTimeOfImpact(a, b, 0.2, TightOptions()).hit);
  EXPECT_FALSE(SegmentAxesCrossingTime(a, b).hit);
}

TEST(SegmentTimeOfImpactTest, AlreadyTouchingAtTheStartIsAContactAtTimeZero) {
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(0, 0.1, -1), Vector3(0, 0.1, 1), Vector3(0, 1, 0));
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.2, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_EQ(toi.time, 0.0);
  EXPECT_EQ(toi.num_iterations, 0);
}

TEST(SegmentTimeOfImpactTest, ZeroRelativeMotionTouchesOnlyIfTouchingAtTheStart) {
  const Vector3 motion(0.7, -3, 1);
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), motion);
  const SweptSegment apart = Translating(Vector3(0, 1, -1), Vector3(0, 1, 1), motion);
  const SweptSegment near = Translating(Vector3(0, 0.1, -1), Vector3(0, 0.1, 1), motion);
  EXPECT_FALSE(SegmentTimeOfImpact(a, apart, 0.2, TightOptions()).hit);
  EXPECT_FALSE(SegmentAxesCrossingTime(a, apart).hit);
  const TimeOfImpact toi = SegmentTimeOfImpact(a, near, 0.2, TightOptions());
  ASSERT_TRUE(toi.hit);
  EXPECT_EQ(toi.time, 0.0);
}

TEST(SegmentTimeOfImpactTest, IterationCapReturnsAnEarlySafeTimeFlaggedUnconverged) {
  const double c = 0.05;
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(3, c, -0.5), Vector3(3, c, 0.5), Vector3(-6, 0, 0));
  TimeOfImpactOptions options = TightOptions();
  options.max_num_iterations = 1;
  const TimeOfImpact toi = SegmentTimeOfImpact(a, b, 0.1, options);
  ASSERT_TRUE(toi.hit);
  EXPECT_FALSE(toi.converged);
  EXPECT_LT(toi.time, (3 - (1 + std::sqrt(0.1 * 0.1 - c * c))) / 6);
  EXPECT_GT(std::sqrt(toi.closest.distance_squared), 0.1);
}

// Random rotating and translating pairs against sampling in time: the reported time is never
// after the first sampled contact, no sample before it is in contact, and the distance there
// is the contact distance (within the tolerance) when converged.
TEST(SegmentTimeOfImpactTest, RandomSweepsAreNeverLateAgainstSamplingInTime) {
  std::mt19937 random(7);
  constexpr int kTimeSamples = 2000;
  constexpr double kContactDistance = 0.1;
  int num_hits = 0;
  for (int trial = 0; trial < 300; ++trial) {
    SweptSegment a, b;
    for (int k = 0; k < 2; ++k) {
      a.begin[k] = RandomPoint(&random, 0.5);
      a.end[k] = a.begin[k] + RandomPoint(&random, 0.5);
      b.begin[k] = RandomPoint(&random, 0.5) + Vector3(0, 0.6, 0);
      b.end[k] = b.begin[k] + RandomPoint(&random, 0.5) - Vector3(0, 0.6, 0);
    }
    const TimeOfImpact toi = SegmentTimeOfImpact(a, b, kContactDistance, TightOptions());
    double first_sampled = 2.0;
    for (int i = 0; i <= kTimeSamples; ++i) {
      const double tau = static_cast<double>(i) / kTimeSamples;
      const SegmentClosestPoints closest = ClosestPointsBetweenSegments(
          a.At(0, tau), a.At(1, tau), b.At(0, tau), b.At(1, tau));
      if (std::sqrt(closest.distance_squared) <= kContactDistance) {
        first_sampled = tau;
        break;
      }
    }
    if (first_sampled <= 1.0) {
      ASSERT_TRUE(toi.hit) << "trial " << trial << ": sampled contact at " << first_sampled;
    }
    if (!toi.hit) continue;
    ++num_hits;
    EXPECT_LE(toi.time, first_sampled + kTimeRoundOff) << "trial " << trial;
    if (toi.converged) {
      EXPECT_LE(std::sqrt(toi.closest.distance_squared),
                kContactDistance + kAdvancementTolerance + kRoundOff);
    }
  }
  EXPECT_GT(num_hits, 50);  // the sweeps are built to collide often
}

TEST(SegmentAxesCrossingTimeTest, PerpendicularAxesCrossAtTheAnalyticTimeWithTheStartingSide) {
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3(0, 0.5, 0));
  const SweptSegment b = Translating(Vector3(0, 1, -1), Vector3(0, 1, 1), Vector3(0, -1.5, 0));
  const TimeOfImpact crossing = SegmentAxesCrossingTime(a, b);
  ASSERT_TRUE(crossing.hit);
  EXPECT_EQ(crossing.num_crossings, 1);
  EXPECT_NEAR(crossing.time, 0.5, kTimeRoundOff);
  // a started below b: the push from b to a points down.
  EXPECT_LT((crossing.normal - Vector3(0, -1, 0)).norm(), kTimeRoundOff);
}

TEST(SegmentAxesCrossingTimeTest, ARotatingSegmentSweepsThroughAFixedOneAtTheAnalyticTime) {
  // a's far end moves from (1, 0, 0) to (0, 1, 0): its line passes through (0.3, 0.3) when
  // (1 - tau) = tau. Before that b's axis (along z at x = y = 0.3) is on a's +y side.
  SweptSegment a;
  a.begin[0] = a.end[0] = Vector3::Zero();
  a.begin[1] = Vector3(1, 0, 0);
  a.end[1] = Vector3(0, 1, 0);
  const SweptSegment b =
      Translating(Vector3(0.3, 0.3, -1), Vector3(0.3, 0.3, 1), Vector3::Zero());
  const TimeOfImpact crossing = SegmentAxesCrossingTime(a, b);
  ASSERT_TRUE(crossing.hit);
  EXPECT_NEAR(crossing.time, 0.5, kTimeRoundOff);
  EXPECT_LT((crossing.normal - Vector3(1, -1, 0).normalized()).norm(), kTimeRoundOff);
  EXPECT_LT(crossing.closest.distance_squared, kRoundOff * kRoundOff);
}

TEST(SegmentAxesCrossingTimeTest, LinesThatMeetBeyondTheSegmentsAreNoCrossing) {
  // b passes through a's line at x = 2, beyond a = [-1, 1].
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(2, 1, -1), Vector3(2, 1, 1), Vector3(0, -2, 0));
  EXPECT_FALSE(SegmentAxesCrossingTime(a, b).hit);
}

TEST(SegmentAxesCrossingTimeTest, CoplanarSegmentsCrossingInTheirPlaneAreFound) {
  // Both in the plane z = 0 for the whole step: the cubic vanishes; b slides through a.
  const SweptSegment a = Translating(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3::Zero());
  const SweptSegment b = Translating(Vector3(0, 1, 0), Vector3(0, 2, 0), Vector3(0, -3, 0));
  const TimeOfImpact crossing = SegmentAxesCrossingTime(a, b);
  ASSERT_TRUE(crossing.hit);
  EXPECT_NEAR(crossing.time, 1.0 / 3.0, 1e-9);
}

TEST(SegmentPlaneTimeOfImpactTest, TheLowerEndReachesThePlaneFirst) {
  // Ends at heights 1 and 2 fall by 2 m; r = 0.1: end 0 touches at tau = 0.9 / 2.
  SweptSegment a = Translating(Vector3(0, 1, 0), Vector3(1, 2, 0), Vector3(0, -2, 0));
  TimeOfImpact toi = SegmentPlaneTimeOfImpact(a, 0.1, Vector3::UnitY(), 0.0);
  ASSERT_TRUE(toi.hit);
  EXPECT_NEAR(toi.time, 0.45, kTimeRoundOff);
  EXPECT_EQ(toi.closest.s, 0.0);
  EXPECT_NEAR(toi.closest.point_a.y(), 0.1, kTimeRoundOff);
  EXPECT_NEAR(toi.closest.point_b.y(), 0.0, kTimeRoundOff);
  // Flat: both ends at once, the contact is the middle.
  a = Translating(Vector3(0, 1, 0), Vector3(1, 1, 0), Vector3(0, -2, 0));
  toi = SegmentPlaneTimeOfImpact(a, 0.1, Vector3::UnitY(), 0.0);
  ASSERT_TRUE(toi.hit);
  EXPECT_NEAR(toi.time, 0.45, kTimeRoundOff);
  EXPECT_EQ(toi.closest.s, 0.5);
}

TEST(SegmentPlaneTimeOfImpactTest, InclinedPlaneStartBelowAndMovingAway) {
  const Vector3 normal = Vector3(1, 1, 0).normalized();
  // Already below: time 0.
  SweptSegment a = Translating(Vector3(0, 0, 0), Vector3(0, 0, 1), Vector3(1, 1, 0));
  TimeOfImpact toi = SegmentPlaneTimeOfImpact(a, 0.1, normal, 0.0);
  ASSERT_TRUE(toi.hit);
  EXPECT_EQ(toi.time, 0.0);
  // Above and moving away: no contact.
  a = Translating(Vector3(1, 1, 0), Vector3(1, 1, 1), Vector3(1, 1, 0));
  EXPECT_FALSE(SegmentPlaneTimeOfImpact(a, 0.1, normal, 0.0).hit);
  // Towards it along its normal: gap sqrt(2) - 0.1 closes at speed 2 sqrt(2).
  a = Translating(Vector3(1, 1, 0), Vector3(1, 1, 1), Vector3(-2, -2, 0));
  toi = SegmentPlaneTimeOfImpact(a, 0.1, normal, 0.0);
  ASSERT_TRUE(toi.hit);
  EXPECT_NEAR(toi.time, (std::sqrt(2.0) - 0.1) / (2 * std::sqrt(2.0)), kTimeRoundOff);
}

}  // namespace
}  // namespace rod
