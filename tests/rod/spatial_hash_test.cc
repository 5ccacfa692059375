// Checks that the hierarchical spatial hash returns exactly the brute-force pairs (sorted, no
// duplicates, exclusions applied) on random scenes of one and of very different capsule sizes,
// and that swept boxes find pairs that the end poses alone miss.
#include "rod/spatial_hash.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

namespace rod {
namespace {

// Random capsules in a cube of edge `extent` (m) with random orientations, `rod_length`
// segments per "rod" (consecutive indices share a group), every `fixed_every`-th one fixed.
BroadPhaseInput RandomScene(int num_items, double extent, double min_length, double max_length,
                            int rod_length, int fixed_every, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> position(0.0, extent);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> log_length(std::log(min_length), std::log(max_length));
  BroadPhaseInput input;
  for (int i = 0; i < num_items; ++i) {
    const Vector3 centre(position(random), position(random), position(random));
    const Vector3 direction = Vector3(unit(random), unit(random), unit(random)).normalized();
    const double length = std::exp(log_length(random));
    const Vector3 motion = 0.1 * length * Vector3(unit(random), unit(random), unit(random));
    const Vector3 a = centre - 0.5 * length * direction;
    const Vector3 b = centre + 0.5 * length * direction;
    input.boxes.push_back(SweptCapsuleAabb(a, b, a + motion, b + motion, 0.1 * length));
    input.groups.push_back(i / rod_length);
    input.fixed.push_back(fixed_every > 0 && i % fixed_every == 0 ? 1 : 0);
  }
  return input;
}

void ExpectSameAsBruteForce(const BroadPhaseInput& input) {
  std::vector<CandidatePair> expected;
  FindCandidatePairsBruteForce(input, &expected);
  std::vector<CandidatePair> actual;
  SpatialHash hash;
  hash.FindCandidatePairs(input, &actual);
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    ASSERT_EQ(actual[k], expected[k]) << "pair " << k;
  }
  EXPECT_TRUE(std::is_sorted(actual.begin(), actual.end()));
  for (const CandidatePair& pair : actual) {
    EXPECT_LT(pair.first, pair.second);
    EXPECT_FALSE(IsExcludedPair(input, pair.first, pair.second));
  }
}

TEST(SpatialHashTest, EqualsBruteForceOnRandomScenesOfOneSize) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    ExpectSameAsBruteForce(RandomScene(2000, 3.0, 0.1, 0.1, 10, 7, seed));
  }
}

TEST(SpatialHashTest, EqualsBruteForceWithVeryDifferentSizes) {
  // Lengths from 1 mm to 2 m: many levels of the hierarchy are occupied.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const BroadPhaseInput input = RandomScene(1500, 2.0, 1e-3, 2.0, 5, 0, 100 + seed);
    SCOPED_TRACE(seed);
    ExpectSameAsBruteForce(input);
    SpatialHash hash;
    std::vector<CandidatePair> pairs;
    hash.FindCandidatePairs(input, &pairs);
    EXPECT_GT(hash.num_occupied_levels(), 5);
  }
}

TEST(SpatialHashTest, EqualsBruteForceOnDenseAndDegenerateScenes) {
  // Everything overlaps everything; and all boxes identical.
  ExpectSameAsBruteForce(RandomScene(300, 0.01, 0.5, 0.5, 3, 4, 9));
  BroadPhaseInput same;
  for (int i = 0; i < 50; ++i) {
    same.boxes.push_back(CapsuleAabb(Vector3::Zero(), Vector3::UnitX(), 0.1));
    same.groups.push_back(0);
    same.fixed.push_back(0);
  }
  ExpectSameAsBruteForce(same);
  // Point boxes (zero extent) at shared positions.
  BroadPhaseInput points;
  for (int i = 0; i < 20; ++i) {
    points.boxes.push_back(CapsuleAabb(Vector3(i % 3, 0, 0), Vector3(i % 3, 0, 0), 0.0));
    points.groups.push_back(i);
    points.fixed.push_back(0);
  }
  ExpectSameAsBruteForce(points);
}

TEST(SpatialHashTest, ExcludesNeighboursOfOneRodAndPairsOfFixedSegments) {
  BroadPhaseInput input;
  // A straight rod of 4 overlapping segments (group 0), then a fixed segment of another rod
  // overlapping all of them, then a fixed one of a third rod on top of it.
  for (int i = 0; i < 4; ++i) {
    input.boxes.push_back(CapsuleAabb(Vector3(0.1 * i, 0, 0), Vector3(0.1 * i + 0.25, 0, 0), 0.05));
    input.groups.push_back(0);
    input.fixed.push_back(0);
  }
  for (int g = 1; g <= 2; ++g) {
    input.boxes.push_back(CapsuleAabb(Vector3(0.2, -1, 0), Vector3(0.2, 1, 0), 0.5));
    input.groups.push_back(g);
    input.fixed.push_back(1);
  }
  std::vector<CandidatePair> pairs;
  SpatialHash hash;
  hash.FindCandidatePairs(input, &pairs);
  const std::vector<CandidatePair> expected = {{0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 3}, {1, 4},
                                               {1, 5}, {2, 4}, {2, 5}, {3, 4}, {3, 5}};
  EXPECT_EQ(pairs, expected);
  ExpectSameAsBruteForce(input);
}

TEST(SpatialHashTest, NonFiniteBoxesNeverPair) {
  BroadPhaseInput input = RandomScene(200, 1.0, 0.2, 0.2, 1, 0, 21);
  input.boxes[5].min.x() = std::numeric_limits<double>::quiet_NaN();
  input.boxes[6].max.y() = std::numeric_limits<double>::infinity();
  std::vector<CandidatePair> pairs;
  SpatialHash hash;
  hash.FindCandidatePairs(input, &pairs);
  for (const CandidatePair& pair : pairs) {
    EXPECT_NE(pair.first, 5);
    EXPECT_NE(pair.second, 5);
    EXPECT_NE(pair.first, 6);
    EXPECT_NE(pair.second, 6);
  }
  ExpectSameAsBruteForce(input);
}

TEST(SpatialHashTest, InconsistentInputGivesNoPairs) {
  BroadPhaseInput input = RandomScene(20, 0.1, 0.2, 0.2, 1, 0, 4);
  input.groups.pop_back();
  std::vector<CandidatePair> pairs = {{0, 1}};
  SpatialHash hash;
  hash.FindCandidatePairs(input, &pairs);
  EXPECT_TRUE(pairs.empty());
  FindCandidatePairsBruteForce(input, &pairs);
  EXPECT_TRUE(pairs.empty());
}

TEST(SpatialHashTest, SweptBoxesFindPairsThatTheEndPosesMiss) {
  // A segment falls 2 m through a fixed one in one step: neither end pose touches it.
  constexpr double kRadius = 0.05;
  const Vector3 fixed_a(-1, 0, 0), fixed_b(1, 0, 0);
  const Vector3 start_a(0, 1, -1), start_b(0, 1, 1);
  const Vector3 fall(0, -2, 0);
  BroadPhaseInput end_poses;
  end_poses.boxes = {CapsuleAabb(fixed_a, fixed_b, kRadius), CapsuleAabb(start_a, start_b, kRadius),
                     CapsuleAabb(start_a + fall, start_b + fall, kRadius)};
  end_poses.groups = {0, 1, 2};
  end_poses.fixed = {1, 0, 0};
  std::vector<CandidatePair> pairs;
  SpatialHash hash;
  hash.FindCandidatePairs(end_poses, &pairs);
  EXPECT_TRUE(pairs.empty());

  BroadPhaseInput swept;
  swept.boxes = {CapsuleAabb(fixed_a, fixed_b, kRadius),
                 SweptCapsuleAabb(start_a, start_b, start_a + fall, start_b + fall, kRadius)};
  swept.groups = {0, 1};
  swept.fixed = {1, 0};
  hash.FindCandidatePairs(swept, &pairs);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], (CandidatePair{0, 1}));
}

TEST(SpatialHashTest, OutputIsDeterministicAcrossCalls) {
  const BroadPhaseInput input = RandomScene(3000, 4.0, 0.05, 0.3, 20, 0, 77);
  SpatialHash hash;
  std::vector<CandidatePair> first, second;
  hash.FindCandidatePairs(input, &first);
  hash.FindCandidatePairs(input, &second);
  EXPECT_EQ(first, second);
  SpatialHash fresh;
  fresh.FindCandidatePairs(input, &second);
  EXPECT_EQ(first, second);
}

}  // namespace
}  // namespace rod
