// Checks the rod contact handler: options, candidates (ground, swept rod pairs, exclusions), the
// projection (ground half-space, rod-rod distance, no tunnelling, fixed segments untouched),
// Coulomb friction at the Project level, restitution, and end-to-end scenes with RodSimulator
// (resting, falling, fast impact, inclined ground, energy, identical trajectories before contact).
#include "rod/rod_contacts.h"
#include "rod/rod_simulator.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <set>
#include <utility>

#include <gtest/gtest.h>

#include "rod/paper_scenarios.h"
#include "rod/rod_kernels.h"
#include "rod_energy.h"

namespace rod {
namespace {

constexpr double kGravity = 9.81;  // m/s^2
constexpr double kRadius = 0.05;   // m, of every test rod
// Round-off of positions of order 1 m after a few corrections.
constexpr double kRoundOff = 1e-12;

// One free straight rod of `num_segments` segments.
RodDescription StraightRod(int num_segments, double length, const Vector3& origin,
                           const Vector3& direction, FixedEnds fixed = FixedEnds::kNone) {
  RodDescription rod;
  rod.num_segments = num_segments;
  rod.length = length;
  rod.radius = kRadius;
  rod.young_modulus = 1e6;
  rod.origin = origin;
  rod.direction = direction;
  rod.fixed = fixed;
  return rod;
}

RodModel BuildModel(const std::vector<RodDescription>& rods, bool gravity = false,
                    const std::vector<JunctionDescription>& junctions = {}) {
  SceneEffects effects;
  if (gravity) effects.gravity = Vector3(0, -kGravity, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, junctions, effects, &model, &error)) << error;
  return model;
}

std::unique_ptr<RodContactHandler> MakeHandler(std::optional<GroundOptions> ground,
                                               std::optional<RodContactOptions> rods) {
  std::string error;
  auto handler = RodContactHandler::Create(ground, rods, &error);
  EXPECT_NE(handler, nullptr) << error;
  return handler;
}

GroundOptions Ground(double friction = 0.0, const Vector3& normal = Vector3::UnitY()) {
  GroundOptions ground;
  ground.normal = normal;
  ground.friction = friction;
  return ground;
}

// Signed gap n . e - height - r of both axis ends of segment s.
double MinGroundGap(const RodModel& model, const RodState& state, int s, const Vector3& normal,
                    double height = 0.0) {
  Vector3 start, end;
  SegmentEndPoints(model.segments()[s], state.positions[s], state.orientations[s], &start, &end);
  return std::min(normal.dot(start), normal.dot(end)) - height - model.segments()[s].radius;
}

double AxisDistance(const RodModel& model, const RodState& state, int a, int b) {
  Vector3 a0, a1, b0, b1;
  SegmentEndPoints(model.segments()[a], state.positions[a], state.orientations[a], &a0, &a1);
  SegmentEndPoints(model.segments()[b], state.positions[b], state.orientations[b], &b0, &b1);
  return std::sqrt(ClosestPointsBetweenSegments(a0, a1, b0, b1).distance_squared);
}

TEST(ContactOptionsTest, InvalidFieldsAreNamedWithTheirRange) {
  std::string error;
  GroundOptions ground;
  EXPECT_TRUE(ground.IsValid(&error));
  ground.normal = Vector3(0, 2, 0);
  EXPECT_FALSE(ground.IsValid(&error));
  EXPECT_NE(error.find("ground.normal"), std::string::npos) << error;
  ground = GroundOptions();
  ground.friction = -0.1;
  EXPECT_FALSE(ground.IsValid(&error));
  EXPECT_NE(error.find("ground.friction"), std::string::npos) << error;
  ground = GroundOptions();
  ground.restitution = 1.5;
  EXPECT_FALSE(ground.IsValid(&error));
  EXPECT_NE(error.find("[0, 1]"), std::string::npos) << error;
  RodContactOptions rods;
  EXPECT_TRUE(rods.IsValid(&error));
  rods.thickness_margin = -1;
  EXPECT_FALSE(rods.IsValid(&error));
  EXPECT_NE(error.find("rod_contacts.thickness_margin"), std::string::npos) << error;
  EXPECT_EQ(RodContactHandler::Create(std::nullopt, rods, &error), nullptr);
  EXPECT_EQ(RodContactHandler::Create(std::nullopt, std::nullopt, &error), nullptr);
  EXPECT_FALSE(error.empty());
}

TEST(RodContactHandlerTest, EffectNamesListOnlyTheGivenContacts) {
  EXPECT_EQ(MakeHandler(Ground(), std::nullopt)->EffectNames(),
            std::vector<std::string>{"ground_contacts"});
  EXPECT_EQ(MakeHandler(std::nullopt, RodContactOptions())->EffectNames(),
            std::vector<std::string>{"rod_contacts"});
}

TEST(RodContactHandlerTest, SegmentPushedBelowTheGroundEndsAboveIt) {
  const RodModel model =
      BuildModel({StraightRod(1, 0.5, Vector3(0, kRadius, 0), Vector3::UnitX())});
  auto handler = MakeHandler(Ground(), std::nullopt);
  const RodState old_state = MakeInitialState(model);
  // Translated 2 cm below the ground: one Project is exact (both ends solved together).
  RodState state = old_state;
  state.positions[0].y() -= 0.02;
  handler->GenerateCandidates(model, old_state, state);
  ASSERT_EQ(handler->GroundCandidates().size(), 1u);
  handler->Project(model, 0.01, &state);
  EXPECT_GT(MinGroundGap(model, state, 0, Vector3::UnitY()), -kRoundOff);
  EXPECT_NEAR(state.positions[0].y(), kRadius, kRoundOff);
  EXPECT_EQ(handler->statistics().num_active_ground_contacts, 2);

  // Tilted by 0.3 rad into the ground: the rotation update is linearised, so a few passes
  // (the outer iterations of a step) are needed.
  constexpr double kLinearisedTolerance = 1e-6;  // m, after 4 passes
  state = old_state;
  ApplyRotation(Vector3(0, 0, -0.3), &state.orientations[0]);
  state.positions[0].y() -= 0.01;
  handler->GenerateCandidates(model, old_state, state);
  for (int pass = 0; pass < 4; ++pass) handler->Project(model, 0.01, &state);
  EXPECT_GT(MinGroundGap(model, state, 0, Vector3::UnitY()), -kLinearisedTolerance);
}

TEST(RodContactHandlerTest, ProjectLeavesTheStateBitIdenticalWithoutContact) {
  const RodModel model = BuildModel({StraightRod(3, 1.0, Vector3(0, 0.5, 0), Vector3::UnitX()),
                                     StraightRod(3, 1.0, Vector3(0, 0.7, -0.5), Vector3::UnitZ())});
  GroundOptions ground = Ground(0.8);
  ground.thickness_margin = 1.0;  // every segment is a candidate, none touches
  RodContactOptions rods;
  rods.friction = 0.8;
  rods.thickness_margin = 0.5;
  auto handler = MakeHandler(ground, rods);
  const RodState old_state = MakeInitialState(model);
  RodState state = old_state;
  for (Vector3& x : state.positions) x.y() -= 0.01;
  handler->GenerateCandidates(model, old_state, state);
  EXPECT_EQ(handler->statistics().num_ground_candidates, 6);
  EXPECT_GT(handler->statistics().num_rod_candidates, 0);
  const RodState before = state;
  handler->Project(model, 0.01, &state);
  for (int s = 0; s < model.num_segments(); ++s) {
    EXPECT_EQ(state.positions[s], before.positions[s]);
    EXPECT_EQ(state.orientations[s].coeffs(), before.orientations[s].coeffs());
  }
  EXPECT_EQ(handler->statistics().num_active_ground_contacts, 0);
  EXPECT_EQ(handler->statistics().num_active_rod_contacts, 0);
}

TEST(RodContactHandlerTest, GroundCandidatesAreTheSegmentsWhoseSweptCapsuleReachesTheGround) {
  // Segments of a vertical rod from y = 0.2 to 2.2 m, falling 0.3 m in the step.
  const RodModel model = BuildModel({StraightRod(10, 2.0, Vector3(0, 0.2, 0), Vector3::UnitY())});
  auto handler = MakeHandler(Ground(), std::nullopt);
  const RodState old_state = MakeInitialState(model);
  RodState predicted = old_state;
  for (Vector3& x : predicted.positions) x.y() -= 0.3;
  handler->GenerateCandidates(model, old_state, predicted);
  // Segment 0 spans y in [-0.1, 0.1] at p*, segment 1 [0.1, 0.3] (reaches r = 0.05? no).
  EXPECT_EQ(handler->GroundCandidates(), std::vector<int>{0});
}

TEST(RodContactHandlerTest, CrossingCapsulesEndSeparated) {
  // Two free single segments crossing at right angles with axes 0.04 m apart (2 r = 0.1 m).
  const RodModel model =
      BuildModel({StraightRod(1, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX()),
                  StraightRod(1, 1.0, Vector3(0, 0.04, -0.5), Vector3::UnitZ())});
  auto handler = MakeHandler(std::nullopt, RodContactOptions());
  const RodState old_state = MakeInitialState(model);
  RodState state = old_state;
  handler->GenerateCandidates(model, old_state, state);
  ASSERT_EQ(handler->RodCandidates().size(), 1u);
  handler->Project(model, 0.01, &state);
  EXPECT_GT(AxisDistance(model, state, 0, 1), 2 * kRadius - kRoundOff);
  // Equal masses at the centres: each moves half of the 0.06 m, along the y axis.
  EXPECT_NEAR(state.positions[0].y(), -0.03, kRoundOff);
  EXPECT_NEAR(state.positions[1].y(), 0.07, kRoundOff);
  EXPECT_EQ(handler->statistics().num_active_rod_contacts, 1);
}

TEST(RodContactHandlerTest, FastSegmentThatPassedThroughIsPushedBackToItsStartingSide) {
  // A segment 0.5 m above a fixed one is predicted 1.5 m lower: 1 m below it (no overlap at p*).
  const RodModel model = BuildModel(
      {StraightRod(1, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX(), FixedEnds::kBoth),
       StraightRod(1, 1.0, Vector3(0, 0.5, -0.5), Vector3::UnitZ())});
  auto handler = MakeHandler(std::nullopt, RodContactOptions());
  const RodState old_state = MakeInitialState(model);
  RodState state = old_state;
  state.positions[1].y() -= 1.5;
  handler->GenerateCandidates(model, old_state, state);
  ASSERT_EQ(handler->RodCandidates().size(), 1u);
  const RodState before = state;
  handler->Project(model, 0.01, &state);
  EXPECT_NEAR(state.positions[1].y(), 2 * kRadius, kRoundOff);
  EXPECT_EQ(state.positions[0], before.positions[0]);  // fixed: never moved
  EXPECT_EQ(state.orientations[0].coeffs(), before.orientations[0].coeffs());
}

TEST(RodContactHandlerTest, FixedSegmentsAreNeverMoved) {
  // A rod fixed at both ends (3 segments: first and last fixed) lying half in the ground, and a
  // free rod pressed into its middle.
  const RodModel model = BuildModel(
      {StraightRod(3, 1.5, Vector3(-0.75, 0.0, 0), Vector3::UnitX(), FixedEnds::kBoth),
       StraightRod(3, 1.5, Vector3(-0.75, 0.05, 0), Vector3::UnitX(), FixedEnds::kFirst)});
  RodContactOptions rods;
  rods.friction = 1.0;
  auto handler = MakeHandler(Ground(1.0), rods);
  const RodState old_state = MakeInitialState(model);
  RodState state = old_state;
  for (Vector3& x : state.positions) x += Vector3(0.01, -0.02, 0.0);  // as if predicted
  state.positions[0] = old_state.positions[0];
  state.positions[2] = old_state.positions[2];
  state.positions[3] = old_state.positions[3];
  handler->GenerateCandidates(model, old_state, state);
  for (int pass = 0; pass < 4; ++pass) handler->Project(model, 0.01, &state);
  for (int s : {0, 2, 3}) {
    EXPECT_EQ(state.positions[s], old_state.positions[s]) << s;
    EXPECT_EQ(state.orientations[s].coeffs(), old_state.orientations[s].coeffs()) << s;
  }
  EXPECT_GT(handler->statistics().num_active_ground_contacts, 0);
  EXPECT_GT(handler->statistics().num_active_rod_contacts, 0);
}

TEST(RodContactHandlerTest, TheNeighboursOfACandidatePairAlongTheOtherRodAreCandidatesToo) {
  // Rod B (5 segments of 0.2 m) falls 0.2 m onto rod A right under its middle segment 7: the
  // swept boxes pair A's segment 2 with B's 7 only (B's 6 and 8 stay 0.15 m to the side). The
  // projection can slide the crossing onto 6 or 8 (impact_trials: thin fast rods passed through
  // there), so (2, 6) and (2, 8) are candidates too, and (1, 7), (3, 7) along A; nothing else.
  RodDescription a = StraightRod(5, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX());
  RodDescription b = StraightRod(5, 1.0, Vector3(0, 0.2, -0.5), Vector3::UnitZ());
  a.radius = b.radius = 0.01;  // thin: the boxes of B's 6 and 8 miss A's 2 by 0.08 m
  const RodModel model = BuildModel({a, b});
  auto handler = MakeHandler(std::nullopt, RodContactOptions());
  const RodState old_state = MakeInitialState(model);
  RodState state = old_state;
  for (int s = 5; s < 10; ++s) state.positions[s].y() -= 0.2;
  handler->GenerateCandidates(model, old_state, state);
  std::set<std::pair<int, int>> candidates;
  for (const CandidatePair& pair : handler->RodCandidates()) {
    candidates.insert({pair.first, pair.second});
  }
  EXPECT_EQ(candidates,
            (std::set<std::pair<int, int>>{{1, 7}, {2, 6}, {2, 7}, {2, 8}, {3, 7}}));
}

TEST(RodContactHandlerTest, OverlapsThatWereNoCandidatesAndPassesThroughAreReportedAsMissed) {
  // The candidates come from the sweep to the prediction; an iterate that ends elsewhere can
  // overlap pairs that never were candidates. Rod B (5 segments of 0.2 m) crosses 0.2 m above rod
  // A's segment 2 and is predicted to stay there: no candidates. An iterate that moves B's
  // segment 7 down onto A's segment 2 (depth 5 mm) reports depth / 0.2 m as missed; an iterate
  // whose overlapping pair is a candidate, and a segment below the ground that is a ground
  // candidate, report nothing missed (Violation covers them); a segment that reaches 4 mm below
  // the ground from a prediction above it is missed by 4 mm / 0.2 m; and so is a candidate pair
  // whose axes passed through each other.
  RodDescription a = StraightRod(5, 1.0, Vector3(-0.5, 0.5, 0), Vector3::UnitX());
  RodDescription b = StraightRod(5, 1.0, Vector3(0, 0.7, -0.5), Vector3::UnitZ());
  a.radius = b.radius = 0.01;
  const RodModel model = BuildModel({a, b});
  auto handler = MakeHandler(Ground(), RodContactOptions());
  const RodState start = MakeInitialState(model);
  handler->GenerateCandidates(model, start, start);
  ASSERT_TRUE(handler->RodCandidates().empty());
  RodState iterate = start;
  EXPECT_EQ(handler->MissedContactViolation(model, iterate), 0.0);
  iterate.positions[7].y() = 0.5 + 0.015;  // axes 15 mm apart, contact distance 20 mm
  EXPECT_NEAR(handler->MissedContactViolation(model, iterate), 0.005 / 0.2, 1e-12);
  // The same overlap as a candidate: not missed.
  handler->GenerateCandidates(model, start, iterate);
  ASSERT_FALSE(handler->RodCandidates().empty());
  EXPECT_EQ(handler->MissedContactViolation(model, iterate), 0.0);
  // The ground: segment 0 ends 4 mm below it (its axis at 6 mm, radius 10 mm).
  handler->GenerateCandidates(model, start, start);
  iterate = start;
  iterate.positions[0].y() = 0.006;
  EXPECT_NEAR(handler->MissedContactViolation(model, iterate), 0.004 / 0.2, 1e-12);
  handler->GenerateCandidates(model, start, iterate);  // now a ground candidate
  EXPECT_EQ(handler->MissedContactViolation(model, iterate), 0.0);
  // A candidate pair left on the far side: B's segment 7 predicted and ending 0.1 m below A's
  // segment 2 (from 0.2 m above it), its axis swept through A's. Depth: the contact distance plus
  // the 0.1 m between the axes; a move that stops above A is not a crossing.
  iterate = start;
  for (int s = 5; s < 10; ++s) iterate.positions[s].y() = 0.4;
  handler->GenerateCandidates(model, start, iterate);
  ASSERT_FALSE(handler->RodCandidates().empty());
  EXPECT_NEAR(handler->MissedContactViolation(model, iterate), (0.02 + 0.1) / 0.2, 1e-12);
  for (int s = 5; s < 10; ++s) iterate.positions[s].y() = 0.53;
  EXPECT_EQ(handler->MissedContactViolation(model, iterate), 0.0);
}

TEST(RodContactHandlerTest, SegmentsOfOneRodThatOverlapAtRestAreNoCandidates) {
  // Segments of 0.02 m with r = 0.05 m: i and i + 2 overlap at rest and must not push apart.
  const RodModel model = BuildModel({StraightRod(10, 0.2, Vector3::Zero(), Vector3::UnitX())});
  auto handler = MakeHandler(std::nullopt, RodContactOptions());
  const RodState state = MakeInitialState(model);
  handler->GenerateCandidates(model, state, state);
  EXPECT_TRUE(handler->RodCandidates().empty());
}

// The largest distance any segment moved between two states (m).
double LargestMove(const RodState& from, const RodState& to) {
  double moved = 0;
  for (std::size_t s = 0; s < from.positions.size(); ++s) {
    moved = std::max(moved, (to.positions[s] - from.positions[s]).norm());
  }
  return moved;
}

TEST(RodContactHandlerTest, RodsThatTouchAtRestPushUnlessJunctionsJoinThem) {
  // Two rods of 10 segments crossing at their middles (the joint points between segments 4 and
  // 5 of both) at the same height: their axes meet, r = 0.05 m each. Free rods there overlap
  // (a contact); joined there by a junction (a net's crossing) the junction holds them, and a
  // contact row would push them 0.1 m apart against it.
  const std::vector<RodDescription> rods = {
      StraightRod(10, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX()),
      StraightRod(10, 1.0, Vector3(0, 0, -0.5), Vector3::UnitZ())};
  JunctionDescription crossing;
  crossing.a = {0, 4, SegmentEnd::kEnd};
  crossing.b = {1, 4, SegmentEnd::kEnd};
  // A Y: two branches leave a stem's tip at +-30 degrees. Each is joined to the stem, not to the
  // other, and the two touch at their common base: one assembly all the same.
  const Vector3 tip(1.0, 0, 0);
  const std::vector<RodDescription> y_rods = {
      StraightRod(10, 1.0, Vector3::Zero(), Vector3::UnitX()),
      StraightRod(10, 1.0, tip, Vector3(std::cos(0.5236), std::sin(0.5236), 0)),
      StraightRod(10, 1.0, tip, Vector3(std::cos(0.5236), -std::sin(0.5236), 0))};
  JunctionDescription branch_1, branch_2;
  branch_1.a = branch_2.a = {0, -1, SegmentEnd::kEnd};
  branch_1.b = {1, 0, SegmentEnd::kStart};
  branch_2.b = {2, 0, SegmentEnd::kStart};
  struct Case {
    const char* name;
    const std::vector<RodDescription>* rods;
    std::vector<JunctionDescription> junctions;
  };
  const Case cases[] = {{"free crossing", &rods, {}},
                        {"joined crossing", &rods, {crossing}},
                        {"free Y", &y_rods, {}},
                        {"joined Y", &y_rods, {branch_1, branch_2}}};
  for (const Case& c : cases) {
    const bool joined = !c.junctions.empty();
    const RodModel model = BuildModel(*c.rods, false, c.junctions);
    for (int r = 1; r < model.num_rods(); ++r) {
      EXPECT_EQ(model.AssemblyOf(r) == model.AssemblyOf(0), joined) << c.name << ", rod " << r;
    }
    auto handler = MakeHandler(std::nullopt, RodContactOptions());
    const RodState start = MakeInitialState(model);
    RodState state = start;
    handler->GenerateCandidates(model, start, state);
    handler->Project(model, 0.01, &state);
    // Free: the touching segments push apart; joined: nothing pushes and nothing moves (near
    // pairs that do not touch at rest stay candidates, as in one rod).
    EXPECT_EQ(handler->ActiveContacts().empty(), joined) << c.name;
    if (joined) {
      EXPECT_EQ(LargestMove(start, state), 0.0) << c.name;
    } else {
      EXPECT_GT(LargestMove(start, state), 0.01) << c.name;  // of an overlap of up to 0.1 m
    }
  }
}

// A horizontal segment resting on the ground (old state) predicted `penetration` into it and
// `slip` along `tangent`; returns the tangential displacement left after one Project.
double SlipAfterProject(const Vector3& normal, const Vector3& axis, const Vector3& tangent,
                        double friction, double penetration, double slip) {
  const RodModel model = BuildModel({StraightRod(1, 0.5, kRadius * normal - 0.25 * axis, axis)});
  auto handler = MakeHandler(Ground(friction, normal), std::nullopt);
  const RodState old_state = MakeInitialState(model);
  EXPECT_NEAR(MinGroundGap(model, old_state, 0, normal), 0.0, kRoundOff);
  RodState state = old_state;
  state.positions[0] += -penetration * normal + slip * tangent;
  handler->GenerateCandidates(model, old_state, state);
  handler->Project(model, 0.01, &state);
  EXPECT_GT(MinGroundGap(model, state, 0, normal), -kRoundOff);
  const Vector3 displacement = state.positions[0] - old_state.positions[0];
  EXPECT_LT(std::abs(displacement.dot(tangent.cross(normal))), kRoundOff);  // stays in its line
  return displacement.dot(tangent);
}

TEST(GroundFrictionTest, SegmentSticksBelowMuTimesPenetrationAndSlidesAbove) {
  constexpr double kMu = 0.5;
  constexpr double kPenetration = 0.01;  // m
  const double theta = 0.35;             // rad, for the inclined ground
  const Vector3 inclined_normal(-std::sin(theta), std::cos(theta), 0);
  const Vector3 down_slope(-std::cos(theta), -std::sin(theta), 0);
  struct Case {
    Vector3 normal, axis, tangent;
  };
  const Case cases[] = {
      {Vector3::UnitY(), Vector3::UnitX(), Vector3::UnitX()},  // slip along the axis
      {Vector3::UnitY(), Vector3::UnitX(), Vector3::UnitZ()},  // slip across the axis
      {inclined_normal, Vector3::UnitZ(), down_slope},         // inclined, across the axis
      {inclined_normal, -down_slope, down_slope},              // inclined, along the axis
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.tangent.transpose());
    // Sticks: the tangential motion 0.8 mu d is removed fully.
    EXPECT_NEAR(SlipAfterProject(c.normal, c.axis, c.tangent, kMu, kPenetration,
                                 0.8 * kMu * kPenetration),
                0.0, kRoundOff);
    // Slides: 1.5 mu d is reduced by mu d (dynamic friction), 0.5 mu d is left.
    EXPECT_NEAR(SlipAfterProject(c.normal, c.axis, c.tangent, kMu, kPenetration,
                                 1.5 * kMu * kPenetration),
                0.5 * kMu * kPenetration, kRoundOff);
    // Without friction nothing of it is removed.
    EXPECT_NEAR(SlipAfterProject(c.normal, c.axis, c.tangent, 0.0, kPenetration,
                                 0.8 * kMu * kPenetration),
                0.8 * kMu * kPenetration, kRoundOff);
  }
}

TEST(RodFrictionTest, CrossingSegmentsStickBelowMuTimesPenetrationAndSlideAbove) {
  // A free segment on a fixed one, pressed 0.01 m in and moved along the fixed one's axis.
  constexpr double kMu = 0.4;
  constexpr double kPenetration = 0.01;  // m
  for (double factor : {0.8, 1.5}) {
    const RodModel model = BuildModel(
        {StraightRod(1, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX(), FixedEnds::kBoth),
         StraightRod(1, 1.0, Vector3(0, 2 * kRadius, -0.5), Vector3::UnitZ())});
    RodContactOptions rods;
    rods.friction = kMu;
    auto handler = MakeHandler(std::nullopt, rods);
    const RodState old_state = MakeInitialState(model);
    RodState state = old_state;
    const double slip = factor * kMu * kPenetration;
    state.positions[1] += Vector3(slip, -kPenetration, 0);
    handler->GenerateCandidates(model, old_state, state);
    handler->Project(model, 0.01, &state);
    const double left = state.positions[1].x() - old_state.positions[1].x();
    EXPECT_NEAR(left, factor < 1 ? 0.0 : slip - kMu * kPenetration, kRoundOff) << factor;
    EXPECT_NEAR(state.positions[1].y(), 2 * kRadius, kRoundOff);
  }
}

TEST(RodContactHandlerTest, RestitutionReflectsTheApproachSpeed) {
  constexpr double kTimeStep = 0.01;      // s
  constexpr double kRestitution = 0.6;
  const RodModel model =
      BuildModel({StraightRod(1, 0.5, Vector3(0, kRadius + 0.02, 0), Vector3::UnitX())}, true);
  GroundOptions ground = Ground();
  ground.restitution = kRestitution;
  auto handler = MakeHandler(ground, std::nullopt);
  RodState old_state = MakeInitialState(model);
  old_state.velocities[0] = Vector3(0, -4.0, 0);
  RodState state = old_state;
  state.positions[0] += kTimeStep * old_state.velocities[0];
  handler->GenerateCandidates(model, old_state, state);
  handler->Project(model, kTimeStep, &state);
  state.velocities[0] = (state.positions[0] - old_state.positions[0]) / kTimeStep;
  state.angular_velocities[0].setZero();
  handler->ApplyRestitution(model, old_state, kTimeStep, &state);
  EXPECT_NEAR(state.velocities[0].y(), kRestitution * 4.0, 1e-9);
  EXPECT_LT(state.angular_velocities[0].norm(), 1e-9);
}

// ---- End to end: RodSimulator with the handler installed. ----

// A simulation with an optional contact handler; the model lives on the heap because the
// simulator keeps a reference to it.
struct ContactSimulation {
  std::unique_ptr<RodModel> model;
  std::unique_ptr<RodSimulator> simulator;
  std::unique_ptr<RodContactHandler> handler;
  RodState state;
  double time_step = 0;

  // One step; the simulator calls the handler's restitution after the velocity update.
  StepSummary Step() { return simulator->Step(&state); }
};

// The rods, the contact handler of `ground` / `rod_contacts` (none if both are absent) and a
// simulator with `options`.
std::unique_ptr<ContactSimulation> MakeSimulationWith(const std::vector<RodDescription>& rods,
                                                      std::optional<GroundOptions> ground,
                                                      std::optional<RodContactOptions> rod_contacts,
                                                      bool gravity,
                                                      const SimulatorOptions& options) {
  auto simulation = std::make_unique<ContactSimulation>();
  simulation->model = std::make_unique<RodModel>(BuildModel(rods, gravity));
  std::string error;
  simulation->simulator = RodSimulator::Create(*simulation->model, options, &error);
  EXPECT_NE(simulation->simulator, nullptr) << error;
  if (ground || rod_contacts) {
    simulation->handler = MakeHandler(ground, rod_contacts);
    simulation->simulator->set_contact_handler(simulation->handler.get());
  }
  simulation->state = MakeInitialState(*simulation->model);
  simulation->time_step = options.time_step_in_seconds;
  return simulation;
}

std::unique_ptr<ContactSimulation> MakeContactSimulation(
    const std::vector<RodDescription>& rods, std::optional<GroundOptions> ground,
    std::optional<RodContactOptions> rod_contacts, double time_step, bool gravity = true,
    std::optional<warmstart::OuterLoopOptions> outer = std::nullopt) {
  SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = ProjectionSolverType::kDirect;
  // The paper's fixed K = 4 with the alternating contact pass. Under a tolerance the alternation
  // of joint solve and contact pass converges slowly on a rod sticking to an incline (scaled
  // residual 2.4e-4, 1.5e-4, 1.3e-4, 1.2e-4 over 4 iterations at step 60, from 1e-15 at step 0),
  // and the step then reports itself unconverged; ContactStepsBelowTheirTolerance... checks that.
  options.solver.outer = outer.value_or(FixedOuterIterations(4));
  return MakeSimulationWith(rods, ground, rod_contacts, gravity, options);
}

// The same with coupled ground rows, the default outer loop and gravity.
std::unique_ptr<ContactSimulation> MakeCoupledSimulation(
    const std::vector<RodDescription>& rods, std::optional<GroundOptions> ground,
    std::optional<RodContactOptions> rod_contacts, double time_step,
    ProjectionSolverType type = ProjectionSolverType::kCholmod,
    double constraint_tolerance = kDefaultConstraintTolerance,
    MultiplierWarmStart multiplier_warm_start = MultiplierWarmStart::kNone) {
  SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = type;
  options.solver.contact_projection = ContactProjection::kCoupled;
  options.solver.multiplier_warm_start = multiplier_warm_start;
  options.solver.outer = RodOuterLoopDefaults();
  options.solver.outer.violation_tolerance = constraint_tolerance;
  auto simulation = MakeSimulationWith(rods, ground, rod_contacts, true, options);
  EXPECT_TRUE(simulation->handler->coupled());
  return simulation;
}

// The free helix the falling-helix tests drop on the ground: the paper's helix (2.5 windings of
// radius 0.5 m over 0.5 m) with N = 50, G = 1e6 Pa, E = 2.6e6 Pa, its axis vertical, its base
// `height` above 0.
RodDescription FallingHelix(double height) {
  RodDescription helix = PaperHelix();
  helix.num_segments = 50;
  helix.torsion_modulus = 1e6;
  helix.young_modulus = 2.6e6;
  helix.direction = Vector3::UnitY();
  helix.origin = Vector3(0, height, 0);
  helix.fixed = FixedEnds::kNone;
  return helix;
}

double MinGroundGapOfAll(const RodModel& model, const RodState& state, const Vector3& normal) {
  double gap = std::numeric_limits<double>::infinity();
  for (int s = 0; s < model.num_segments(); ++s) {
    gap = std::min(gap, MinGroundGap(model, state, s, normal));
  }
  return gap;
}

// Kinetic (translational and rotational) + gravitational + bend-twist elastic energy, J. The
// stretch rows are (almost) rigid and store no measurable energy.
double TotalEnergy(const RodModel& model, const RodState& state) {
  return RodEnergy(model, state, [](const Joint&, int row) { return row >= 3; });
}

TEST(RodContactSimulationTest, RodRestingOnTheGroundStaysAtRestFor1000Steps) {
  // Exactly resolved each step: gravity's h^2 g sink is pushed back by a pure translation.
  constexpr double kCreepTolerance = 1e-9;     // m, total drift over 1000 steps
  constexpr double kVelocityTolerance = 1e-8;  // m/s, no jitter
  auto simulation = MakeContactSimulation(
      {StraightRod(10, 1.0, Vector3(0, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, 0.01);
  const RodState initial = simulation->state;
  double max_speed = 0;
  for (int step = 0; step < 1000; ++step) {
    ASSERT_TRUE(simulation->Step().finite);
    for (const Vector3& v : simulation->state.velocities) max_speed = std::max(max_speed, v.norm());
  }
  double drift = 0;
  for (int s = 0; s < simulation->model->num_segments(); ++s) {
    drift = std::max(drift, (simulation->state.positions[s] - initial.positions[s]).norm());
  }
  EXPECT_LT(drift, kCreepTolerance);
  EXPECT_LT(max_speed, kVelocityTolerance);
}

TEST(RodContactSimulationTest, FallingHelixNeverEndsBelowTheGround) {
  // The contact projection runs last in each outer iteration; what is left is the Gauss-Seidel
  // coupling between neighbouring segments that share a joint (a small fraction of h^2 g).
  constexpr double kPenetrationTolerance = 1e-4;  // m
  const RodDescription helix = FallingHelix(0.3);
  RodContactOptions rods;
  rods.thickness_margin = 0.01;
  auto simulation = MakeContactSimulation({helix}, Ground(0.3), rods, 0.01);
  double min_gap = std::numeric_limits<double>::infinity();
  for (int step = 0; step < 150; ++step) {
    ASSERT_TRUE(simulation->Step().finite);
    min_gap = std::min(min_gap, MinGroundGapOfAll(*simulation->model, simulation->state,
                                                  Vector3::UnitY()));
  }
  EXPECT_GT(min_gap, -kPenetrationTolerance);
  EXPECT_GT(simulation->handler->statistics().total_active_ground_contacts, 0);
}

// Whether the free rod still holds the bar from above: the parity of the crossings of the ray
// going up (+y) from `bar_point` with the free rod's polyline, both projected along the bar's
// axis x onto the y-z plane. It is 1 while the rod lies on (or hangs over) the bar and flips only
// when the rod passes through the bar or an end of the rod slides past it (far away here: the
// free rod's ends are 2 m from the crossing).
int CrossingParity(const std::vector<Vector3>& polyline, const Vector3& bar_point) {
  int crossings = 0;
  for (std::size_t k = 0; k + 1 < polyline.size(); ++k) {
    const Vector3& p = polyline[k];
    const Vector3& q = polyline[k + 1];
    const double dp = p.z() - bar_point.z();
    const double dq = q.z() - bar_point.z();
    if ((dp < 0) == (dq < 0)) continue;
    const double y = p.y() + (q.y() - p.y()) * dp / (dp - dq);
    if (y > bar_point.y()) ++crossings;
  }
  return crossings % 2;
}

struct DropResult {
  bool held = true;                // the crossing parity stayed 1 at every step
  double min_axis_distance = 1e9;  // m, over all pairs and steps
  double max_stretch_violation = 0;  // m
};

// A free rod (N = 20, L = 4 m, along z) dropped at `speed` m/s across a bar along x: the paper's
// rod fixed at both ends (N = 30, L = 4.5 m; only its end segments are fixed, so it sags) or a
// static bar (2 segments, both fixed).
DropResult DropRodOnBar(bool with_contacts, bool static_bar, double speed, double time_step,
                        int num_steps) {
  const int num_bar = static_bar ? 2 : 30;
  RodDescription bar = StraightRod(num_bar, 4.5, Vector3(-2.25, 0, 0), Vector3::UnitX(),
                                   FixedEnds::kBoth);
  RodDescription falling = StraightRod(20, 4.0, Vector3(0, 0.3, -2.0), Vector3::UnitZ());
  falling.velocity = Vector3(0, -speed, 0);
  std::optional<RodContactOptions> rods;
  if (with_contacts) rods = RodContactOptions();
  auto simulation = MakeContactSimulation({bar, falling}, std::nullopt, rods, time_step);
  const RodModel& model = *simulation->model;
  DropResult result;
  for (int step = 0; step < num_steps; ++step) {
    const StepSummary summary = simulation->Step();
    EXPECT_TRUE(summary.finite);
    result.max_stretch_violation = std::max(result.max_stretch_violation,
                                            summary.max_stretch_violation);
    // The bar's point under the crossing: its middle joint (or centre for the static bar).
    const std::vector<Vector3> bar_line = RodPolyline(model, simulation->state, 0);
    const Vector3 bar_point = bar_line[bar_line.size() / 2];
    if (CrossingParity(RodPolyline(model, simulation->state, 1), bar_point) != 1) {
      result.held = false;
    }
    for (int a = 0; a < num_bar; ++a) {
      for (int b = num_bar; b < num_bar + 20; ++b) {
        result.min_axis_distance = std::min(result.min_axis_distance,
                                            AxisDistance(model, simulation->state, a, b));
      }
    }
  }
  return result;
}

TEST(RodContactSimulationTest, RodDroppedOnARodFixedAtBothEndsDoesNotPassThrough) {
  // r = 0.05 m for both rods. What 4 outer iterations of alternating rod and contact projection
  // leave as overlap at the crossing, where the soft rod folds around the bar.
  constexpr double kDistanceTolerance = 1e-2;  // m, 10% of the contact distance
  // 5 m/s: 0.1 m per step, one contact distance: an end-pose test would already miss contacts.
  const DropResult result = DropRodOnBar(true, false, 5.0, 0.02, 25);
  EXPECT_TRUE(result.held);
  EXPECT_GT(result.min_axis_distance, 2 * kRadius - kDistanceTolerance);
  // Without contacts the rod does pass (the test can fail).
  EXPECT_FALSE(DropRodOnBar(false, false, 5.0, 0.02, 25).held);
}

TEST(RodContactSimulationTest, RodDroppedAt30MetresPerSecondOnAStaticBarDoesNotPassThrough) {
  // 30 m/s with h = 0.005 s: 0.15 m per step (1.5 contact distances). At h = 0.02 s (0.6 m per
  // step) the contacts still hold at the end of each step, but 4 outer iterations cannot keep
  // the rod's joints closed while it folds around the bar in one step (they open by ~0.3 m) and
  // the bar slips through the opening: smaller steps (substeps) are the remedy, docs/contacts.md.
  constexpr double kDistanceTolerance = 1e-2;  // m, 10% of the contact distance
  const DropResult result = DropRodOnBar(true, true, 30.0, 0.005, 60);
  EXPECT_TRUE(result.held);
  EXPECT_GT(result.min_axis_distance, 2 * kRadius - kDistanceTolerance);
  EXPECT_FALSE(DropRodOnBar(false, true, 30.0, 0.005, 60).held);
}

// True if, with every end point moving on a straight line from `before` to `after`, an axis of a
// segment of rod 0 meets an axis of a segment of rod 1 (SegmentAxesCrossingTime, exact): one
// rod went through the other during the step.
bool AxesCrossedDuringStep(const RodModel& model, const RodState& before, const RodState& after) {
  const std::vector<Segment>& segments = model.segments();
  auto sweep = [&](int s) {
    SweptSegment swept;
    SegmentEndPoints(segments[s], before.positions[s], before.orientations[s], &swept.begin[0],
                     &swept.begin[1]);
    SegmentEndPoints(segments[s], after.positions[s], after.orientations[s], &swept.end[0],
                     &swept.end[1]);
    return swept;
  };
  for (int a = 0; a < model.num_segments(); ++a) {
    for (int b = 0; b < model.num_segments(); ++b) {
      if (segments[a].rod != 0 || segments[b].rod != 1) continue;
      if (SegmentAxesCrossingTime(sweep(a), sweep(b)).hit) return true;
    }
  }
  return false;
}

// A thin (r = 5 mm), stiff free rod thrown at 30 m/s, with a lateral drift, across a fixed rod
// at a grazing 10 degrees, at h = 0.02 s: 0.6 m per step, 60 contact distances, so an end-pose
// test sees the rods apart before and after the crossing step. Stiff, so that the rod does not
// have to fold around the other in one step (the solver's limit for soft rods, see
// docs/contacts.md "Fast impacts"): what is checked is the detection and the side of the pair.
struct ThinFastImpact {
  bool crossed = false;          // the axes met during some step
  double min_axis_distance = 1;  // m, over all pairs and steps
};

ThinFastImpact ThrowThinRodAcrossAFixedRod(bool with_contacts) {
  constexpr double kThinRadius = 0.005;  // m
  constexpr double kAngle = 10.0 * std::numbers::pi / 180.0;
  RodDescription bar = StraightRod(4, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX(), FixedEnds::kBoth);
  bar.radius = kThinRadius;
  const Vector3 direction(std::cos(kAngle), 0, std::sin(kAngle));
  RodDescription thrown = StraightRod(4, 0.4, Vector3(0, 0.3, 0) - 0.2 * direction, direction);
  thrown.radius = kThinRadius;
  thrown.young_modulus = 1e10;
  thrown.velocity = Vector3(1.0, -30.0, 0.5);
  std::optional<RodContactOptions> rods;
  if (with_contacts) rods = RodContactOptions();
  auto simulation = MakeContactSimulation({bar, thrown}, std::nullopt, rods, 0.02, false,
                                          RodOuterLoopDefaults());
  const RodModel& model = *simulation->model;
  ThinFastImpact result;
  for (int step = 0; step < 20; ++step) {
    const RodState before = simulation->state;
    EXPECT_TRUE(simulation->Step().finite);
    result.crossed = result.crossed || AxesCrossedDuringStep(model, before, simulation->state);
    for (int a = 0; a < 4; ++a) {
      for (int b = 4; b < 8; ++b) {
        result.min_axis_distance =
            std::min(result.min_axis_distance, AxisDistance(model, simulation->state, a, b));
      }
    }
  }
  return result;
}

TEST(RodContactSimulationTest, ThinRodAt30MetresPerSecondAtALargeStepDoesNotPassThroughAFixedRod) {
  constexpr double kThinRadius = 0.005;                      // m, of both rods
  constexpr double kPenetrationBound = 0.1 * kThinRadius;   // m, the issue's bound at the peak
  const ThinFastImpact result = ThrowThinRodAcrossAFixedRod(true);
  EXPECT_FALSE(result.crossed);
  EXPECT_GT(result.min_axis_distance, 2 * kThinRadius - kPenetrationBound);
  // Without contacts it does go through (the test can fail).
  EXPECT_TRUE(ThrowThinRodAcrossAFixedRod(false).crossed);
}

// A free rod (N = 10, L = 1 m) lying along the slope of a ground inclined by theta, released at
// rest; returns how far its centre moved in 1 s.
double SlideOnInclinedGround(double theta, double mu) {
  const Vector3 normal(-std::sin(theta), std::cos(theta), 0);
  RodDescription rod = StraightRod(10, 1.0, kRadius * normal, Vector3::UnitX());
  rod.angle_deg = theta * 180.0 / std::numbers::pi;
  auto simulation = MakeContactSimulation({rod}, Ground(mu, normal), std::nullopt, 0.01);
  const Vector3 start = simulation->state.positions[5];
  for (int step = 0; step < 100; ++step) EXPECT_TRUE(simulation->Step().finite);
  EXPECT_GT(MinGroundGapOfAll(*simulation->model, simulation->state, normal), -1e-9);
  return (simulation->state.positions[5] - start).norm();
}

TEST(RodContactSimulationTest, RodOnInclinedGroundSticksBelowTanThetaEqualsMuAndSlidesAbove) {
  constexpr double kMu = 0.5;
  constexpr double kStickTolerance = 1e-9;  // m over 1 s: no creep while sticking
  // Sliding: x = 1/2 g (sin - mu cos) t^2 in the continuum; symplectic Euler at h = 0.01 s over
  // 100 steps gives 1/2 g (sin - mu cos) h^2 n (n + 1), 1% more.
  constexpr double kSlideRelativeTolerance = 0.02;
  const double critical = std::atan(kMu);
  EXPECT_LT(SlideOnInclinedGround(critical - 0.05, kMu), kStickTolerance);
  const double theta = critical + 0.1;
  const double expected =
      0.5 * kGravity * (std::sin(theta) - kMu * std::cos(theta)) * 0.01 * 0.01 * 100 * 101;
  EXPECT_NEAR(SlideOnInclinedGround(theta, kMu), expected, kSlideRelativeTolerance * expected);
}

// ---- The coupled projection: ground rows inside S (solver.contact_projection "coupled"). ----

// The contact rows' relative regularisation (LinearizedProjection::kContactRegularization): a
// pushing row ends at C = -eps (J M^-1 J^T) lambda, for a segment resting on its two ends
// eps x (1/m + (l/2)^2 / I) x (m g h^2 / 2) = eps x 2 g h^2 below the ground.
constexpr double kContactRegularization = 1e-6;

TEST(CoupledContactTest, RodRestingOnTheGroundStaysAtRestAndEveryStepConverges) {
  // Each step the coupled solve pushes the h^2 g sink of every segment back in one outer
  // iteration (the rows are linear in x); what is left is the regularisation's sink, once, in
  // the first step (2 eps g h^2 = 2e-9 m; measured 1.3e-9), and round-off after it.
  constexpr double kTimeStep = 0.01;
  const double kSinkTolerance = 2 * kContactRegularization * kGravity * kTimeStep * kTimeStep;
  constexpr double kCreepTolerance = 1e-12;    // m, drift after the first step, over 1000 steps
  constexpr double kVelocityTolerance = 1e-8;  // m/s after the first step: no jitter
  auto simulation = MakeCoupledSimulation(
      {StraightRod(10, 1.0, Vector3(0, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, 0.01);
  const RodState initial = simulation->state;
  RodState after_first_step;
  double max_speed = 0;
  int num_unconverged = 0, max_outer = 0;
  for (int step = 0; step < 1000; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    ASSERT_TRUE(summary.has_tolerance);
    num_unconverged += !summary.converged;
    max_outer = std::max(max_outer, summary.num_outer_iterations);
    if (step == 0) {
      after_first_step = simulation->state;
      continue;
    }
    for (const Vector3& v : simulation->state.velocities) max_speed = std::max(max_speed, v.norm());
  }
  double sink = 0, drift = 0;
  for (int s = 0; s < simulation->model->num_segments(); ++s) {
    sink = std::max(sink, (after_first_step.positions[s] - initial.positions[s]).norm());
    drift = std::max(drift, (simulation->state.positions[s] - after_first_step.positions[s]).norm());
  }
  EXPECT_EQ(num_unconverged, 0);
  EXPECT_LE(max_outer, 2);  // one solve, at most one more after an active-set change
  EXPECT_LT(sink, kSinkTolerance);
  EXPECT_LT(drift, kCreepTolerance);
  EXPECT_LT(max_speed, kVelocityTolerance);
  EXPECT_EQ(simulation->handler->statistics().num_active_ground_contacts, 20);
  EXPECT_EQ(simulation->simulator->SolverName().find("block_tridiagonal"), std::string::npos);
}

// SlideOnInclinedGround with the coupled projection; also counts unconverged steps.
double CoupledSlideOnInclinedGround(double theta, double mu, int* num_unconverged,
                                   double constraint_tolerance = kDefaultConstraintTolerance) {
  const Vector3 normal(-std::sin(theta), std::cos(theta), 0);
  RodDescription rod = StraightRod(10, 1.0, kRadius * normal, Vector3::UnitX());
  rod.angle_deg = theta * 180.0 / std::numbers::pi;
  auto simulation = MakeCoupledSimulation({rod}, Ground(mu, normal), std::nullopt, 0.01,
                                          ProjectionSolverType::kCholmod, constraint_tolerance);
  const Vector3 start = simulation->state.positions[5];
  *num_unconverged = 0;
  for (int step = 0; step < 100; ++step) {
    const StepSummary summary = simulation->Step();
    EXPECT_TRUE(summary.finite);
    *num_unconverged += !summary.converged;
  }
  // The regularisation's sink (see RodRestingOnTheGround...), 2 eps g h^2.
  EXPECT_GT(MinGroundGapOfAll(*simulation->model, simulation->state, normal),
            -2 * kContactRegularization * kGravity * 0.01 * 0.01);
  return (simulation->state.positions[5] - start).norm();
}

TEST(CoupledContactTest, RodOnInclinedGroundSticksBelowTanThetaEqualsMuAndSlidesAbove) {
  constexpr double kMu = 0.5;
  // Sticking: the friction rows are part of the step's violation, so a step moves its contact
  // points along the ground by at most tolerance x segment length (0.1 m); over 100 steps the
  // rod creeps at most 100 times that, 1e-4 m, against the 0.55 m it slides above tan = mu
  // (measured: 2e-10 m per step, the residual the contact rows' regularisation leaves after one
  // outer iteration). With a tolerance of 1e-7 (above the normal rows' floor, the 1.3e-8 of
  // the regularisation's sink, scaled) the bound shrinks with the tolerance.
  constexpr double kSegmentLength = 0.1;
  constexpr double kStickTolerance = 100 * kDefaultConstraintTolerance * kSegmentLength;
  constexpr double kTightTolerance = 1e-7;
  constexpr double kTightStickTolerance = 100 * kTightTolerance * kSegmentLength;
  // As in the alternating test: symplectic Euler's 1/2 g (sin - mu cos) h^2 n (n + 1).
  constexpr double kSlideRelativeTolerance = 0.02;
  const double critical = std::atan(kMu);
  int unconverged_sticking = -1, unconverged_sliding = -1, unconverged_tight = -1;
  EXPECT_LT(CoupledSlideOnInclinedGround(critical - 0.05, kMu, &unconverged_sticking),
            kStickTolerance);
  EXPECT_LT(CoupledSlideOnInclinedGround(critical - 0.05, kMu, &unconverged_tight,
                                         kTightTolerance),
            kTightStickTolerance);
  EXPECT_EQ(unconverged_tight, 0);
  const double theta = critical + 0.1;
  const double expected =
      0.5 * kGravity * (std::sin(theta) - kMu * std::cos(theta)) * 0.01 * 0.01 * 100 * 101;
  EXPECT_NEAR(CoupledSlideOnInclinedGround(theta, kMu, &unconverged_sliding), expected,
              kSlideRelativeTolerance * expected);
  EXPECT_EQ(unconverged_sticking, 0);
  EXPECT_EQ(unconverged_sliding, 0);
}

TEST(CoupledContactTest, StepViolationIsTheJointAndContactComplementarityResidual) {
  // The step's violation must agree with an independent measurement of the end state: the scaled
  // joint residual and, per candidate end, the regularised row's residual
  // |C + kContactRegularization (J M^-1 J^T) lambda| / l while it pushes, max(0, -C) / l
  // otherwise. The converged flag must agree with the tolerance.
  constexpr double kMu = 0.5;
  constexpr double kAgreement = 1e-12;  // the same quantity computed twice: round-off only
  const double theta = std::atan(kMu) - 0.05;
  const Vector3 normal(-std::sin(theta), std::cos(theta), 0);
  RodDescription rod = StraightRod(10, 1.0, kRadius * normal, Vector3::UnitX());
  rod.angle_deg = theta * 180.0 / std::numbers::pi;
  auto simulation = MakeCoupledSimulation({rod}, Ground(kMu, normal), std::nullopt, 0.01);
  const RodModel& model = *simulation->model;
  const Eigen::VectorXd scales = ConstraintRowScales(model);
  for (int step = 0; step < 50; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    Eigen::VectorXd residual;
    ConstraintResidual(model, simulation->state, 0.01, &residual);
    double measured = residual.cwiseProduct(scales).lpNorm<Eigen::Infinity>();
    std::vector<CoupledContactRow> rows;
    simulation->handler->EvaluateCoupledRows(model, simulation->state, &rows);
    ASSERT_EQ(rows.size(), 60u);  // 10 segments x 2 ends x (normal + 2 friction rows)
    for (const CoupledContactRow& row : rows) {
      if (row.tangent) {
        // Below tan(theta) = mu every contact sticks: a pushing contact's friction rows are part
        // of the violation, |C_t| / l (the displacement along the ground in this step).
        if (rows[row.normal_row].multiplier > 0) {
          measured = std::max(measured, std::abs(row.value) * row.scale);
        }
        continue;
      }
      EXPECT_GE(row.multiplier, 0.0);
      const Segment& segment = model.segments()[row.segment];
      const double w = row.jacobian.dot(
          InverseMassMatrix(segment, simulation->state.orientations[row.segment]) * row.jacobian);
      const double contact =
          row.multiplier > 0
              ? std::max(std::abs(row.value + kContactRegularization * w * row.multiplier),
                         -row.value - row.depth_limit)
              : -row.value;
      measured = std::max(measured, contact * row.scale);
    }
    EXPECT_NEAR(summary.violation, measured, kAgreement) << step;
    EXPECT_EQ(summary.converged, measured < kDefaultConstraintTolerance) << step;
  }
}

TEST(CoupledContactTest, AnImpactWhoseRegularisedDepthExceedsTheToleranceStillConverges) {
  // A pushing row solves C + eps (J M^-1 J^T) lambda = 0, so it rests eps w lambda deep: in an
  // impact lambda ~ m v per end pair and w ~ 1/m, so the depth over a segment is a few
  // eps v h / l. A rod of 4 mm segments hitting the ground at 20 m/s (h = 0.02 s) rests more
  // than the tolerance 1e-5 of a segment deep by design. The step must still converge (its
  // violation measures the regularised residual, not |C|); the check that |C| / l does exceed
  // the tolerance keeps the case a real test of it.
  constexpr double kTimeStep = 0.02;
  constexpr double kSpeed = 20.0;  // m/s, downwards
  constexpr int kSegments = 50;
  constexpr double kLength = 0.2;
  constexpr double kSegmentLength = kLength / kSegments;
  RodDescription rod =
      StraightRod(kSegments, kLength, Vector3(0, kRadius + 0.2, 0), Vector3::UnitX());
  auto simulation = MakeCoupledSimulation({rod}, Ground(0.0), std::nullopt, kTimeStep);
  for (Vector3& v : simulation->state.velocities) v = Vector3(0, -kSpeed, 0);
  const RodModel& model = *simulation->model;
  double deepest_pushing = 0;  // max |C| / l over the pushing rows after a step
  for (int step = 0; step < 10; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    EXPECT_TRUE(summary.converged) << step << " violation " << summary.violation;
    std::vector<CoupledContactRow> rows;
    simulation->handler->EvaluateCoupledRows(model, simulation->state, &rows);
    for (const CoupledContactRow& row : rows) {
      if (!row.tangent && row.multiplier > 0) {
        deepest_pushing = std::max(deepest_pushing, std::abs(row.value) * row.scale);
      }
    }
  }
  EXPECT_GT(deepest_pushing, kDefaultConstraintTolerance);
  // And the depth is the regularisation's, a few eps v h / l (bounded here by ten of them).
  EXPECT_LT(deepest_pushing, 10 * kContactRegularization * kSpeed * kTimeStep / kSegmentLength);
}

TEST(CoupledContactTest, AContactRestingDeeperThanATenthOfItsRadiusIsNoSolution) {
  // The regularised depth eps w lambda of an impact is about eps v h, whatever the radius (w
  // lambda is a displacement: 1/m times about m v h). The case above, on a rod whose radius is
  // 2.5 times that depth, so that it is 4 times the depth limit of a tenth of the radius: the
  // impact steps cannot converge (their rows sit where the regularised equation holds, below
  // the limit), and split into substeps (depth h / k) they converge and rest within the limit.
  constexpr double kTimeStep = 0.02;
  constexpr double kSpeed = 20.0;
  constexpr int kSegments = 50;
  constexpr double kLength = 0.2;
  constexpr int kSteps = 4;
  auto deepest_pushing = [](ContactSimulation& simulation, double* limit) {
    std::vector<CoupledContactRow> rows;
    simulation.handler->EvaluateCoupledRows(*simulation.model, simulation.state, &rows);
    double depth = 0;
    for (const CoupledContactRow& row : rows) {
      if (row.tangent || row.multiplier <= 0) continue;
      depth = std::max(depth, -row.value);
      *limit = row.depth_limit;
    }
    return depth;
  };
  auto falling_rod = [&](double radius, int max_substeps) {
    RodDescription rod = StraightRod(kSegments, kLength, Vector3(0, radius + 0.2, 0),
                                     Vector3::UnitX());
    rod.radius = radius;
    SimulatorOptions options;
    options.time_step_in_seconds = kTimeStep;
    options.max_substeps = max_substeps;
    options.solver.type = ProjectionSolverType::kCholmod;
    options.solver.contact_projection = ContactProjection::kCoupled;
    options.solver.outer = RodOuterLoopDefaults();
    options.solver.outer.violation_tolerance = kDefaultConstraintTolerance;
    auto simulation = MakeSimulationWith({rod}, Ground(0.0), std::nullopt, true, options);
    for (Vector3& v : simulation->state.velocities) v = Vector3(0, -kSpeed, 0);
    return simulation;
  };
  double depth = 0, limit = 0;
  auto reference = falling_rod(kRadius, 0);
  for (int step = 0; step < kSteps; ++step) {
    ASSERT_TRUE(reference->Step().converged) << step;
    depth = std::max(depth, deepest_pushing(*reference, &limit));
  }
  ASSERT_GT(depth, 0) << "the rod must rest on the ground, pushing";
  ASSERT_LT(depth, 0.1 * kRadius);
  const double thin = 2.5 * depth;
  auto plain = falling_rod(thin, 0);
  int unconverged = 0;
  for (int step = 0; step < kSteps; ++step) unconverged += plain->Step().converged ? 0 : 1;
  EXPECT_GT(unconverged, 0) << "a depth of 4 limits is no solution";
  auto split = falling_rod(thin, 64);
  int num_split = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = split->Step();
    ASSERT_TRUE(summary.finite) << step;
    EXPECT_TRUE(summary.converged) << step << " violation " << summary.violation;
    num_split += summary.num_substeps > 1;
    // Converged: the excess over the limit is within the tolerance (a fraction of a segment).
    EXPECT_LE(deepest_pushing(*split, &limit),
              limit + kDefaultConstraintTolerance * kLength / kSegments) << step;
    EXPECT_DOUBLE_EQ(limit, 0.1 * thin);
  }
  EXPECT_GT(num_split, 0);
}

TEST(CoupledContactTest, GroundRowJacobiansMatchFiniteDifferences) {
  // C(x + dx, q + G(q) dphi) - C = J (dx, dphi) + O(|dp|^2): checks the angular convention.
  constexpr double kStep = 1e-6;
  // One-sided differences: error about kStep times the second derivative (of order the arm,
  // 0.2 m, per rad^2), far below the entries (of order 0.1 to 1).
  constexpr double kTolerance = 1e-5;
  const Vector3 normal = Vector3(0.3, 1.0, -0.2).normalized();
  RodModel model = BuildModel({StraightRod(1, 0.4, Vector3(0, 0.1, 0), Vector3(1, 0.3, 0.5).normalized())});
  GroundOptions ground = Ground(0.0, normal);
  ground.thickness_margin = 10.0;  // make the segment a candidate
  auto handler = MakeHandler(ground, std::nullopt);
  ASSERT_TRUE(handler->SetCoupledContacts(true));
  RodState state = MakeInitialState(model);
  state.orientations[0] = Quaternion(Eigen::AngleAxisd(0.7, Vector3(0.2, 0.5, 1).normalized())) *
                          state.orientations[0];
  handler->GenerateCandidates(model, state, state);
  std::vector<CoupledContactRow> rows;
  handler->EvaluateCoupledRows(model, state, &rows);
  ASSERT_EQ(rows.size(), 6u);  // per end: the normal row and two friction rows
  Vector3 ends[2];
  SegmentEndPoints(model.segments()[0], state.positions[0], state.orientations[0], &ends[0],
                   &ends[1]);
  for (int coordinate = 0; coordinate < 6; ++coordinate) {
    RodState moved = state;
    Vector6 dp = Vector6::Zero();
    dp[coordinate] = kStep;
    moved.positions[0] += dp.head<3>();
    ApplyRotation(dp.tail<3>(), &moved.orientations[0]);
    std::vector<CoupledContactRow> moved_rows;
    handler->EvaluateCoupledRows(model, moved, &moved_rows);
    Vector3 moved_ends[2];
    SegmentEndPoints(model.segments()[0], moved.positions[0], moved.orientations[0],
                     &moved_ends[0], &moved_ends[1]);
    for (int r = 0; r < 6; ++r) {
      // Normal rows: the change of the gap. Friction rows: the end point's displacement since
      // the start of the step (here `state`) along the row's tangent at `state` (the tangents
      // of a row follow the slip, so the moved row's own value is along another direction).
      const int end = r / 3;
      const double change =
          rows[r].tangent ? rows[r].direction.dot(moved_ends[end] - ends[end])
                          : moved_rows[r].value - rows[r].value;
      EXPECT_NEAR(change / kStep, rows[r].jacobian[coordinate], kTolerance)
          << "row " << r << " coordinate " << coordinate;
    }
  }
}

// The paper's helix (N = 50) dropped on the ground (by default h = 0.01 s from 0.3 m), under the
// default tolerance with the coupled projection; returns the number of unconverged steps of 150
// and the lowest gap.
int CoupledFallingHelix(double ground_friction, bool rod_contacts, double* min_gap,
                        int* num_active_ground, double time_step = 0.01, double height = 0.3) {
  const RodDescription helix = FallingHelix(height);
  std::optional<RodContactOptions> rods;
  if (rod_contacts) {
    rods.emplace();
    rods->thickness_margin = 0.01;
  }
  auto simulation = MakeCoupledSimulation({helix}, Ground(ground_friction), rods, time_step);
  *min_gap = std::numeric_limits<double>::infinity();
  int num_unconverged = 0;
  for (int step = 0; step < 150; ++step) {
    const StepSummary summary = simulation->Step();
    EXPECT_TRUE(summary.finite);
    num_unconverged += !summary.converged;
    *min_gap = std::min(*min_gap, MinGroundGapOfAll(*simulation->model, simulation->state,
                                                    Vector3::UnitY()));
  }
  *num_active_ground = static_cast<int>(simulation->handler->statistics().total_active_ground_contacts);
  return num_unconverged;
}

TEST(CoupledContactTest, FallingHelixNeverEndsBelowTheGround) {
  // With friction and rod-rod contacts, which stay passes: the ground normal pass after them
  // keeps the depth at round-off even in the steps that do not converge (measured: 128 of 150
  // with mu = 0.3, 89 with mu = 0; docs/contacts.md, "Coupled ground contacts").
  constexpr double kPenetrationTolerance = 2e-6;  // m, 1e-5 of the 0.157 m segments, with margin
  double min_gap = 0;
  int num_active = 0;
  const int num_unconverged = CoupledFallingHelix(0.3, true, &min_gap, &num_active);
  RecordProperty("unconverged_steps", num_unconverged);
  EXPECT_GT(min_gap, -kPenetrationTolerance);
  EXPECT_GT(num_active, 0);
}

TEST(CoupledContactTest, RowsLeavingTheActiveSetKeepTheSymbolicAnalysis) {
  // The structure of S keeps a contact row that leaves the active set (decoupled: zero
  // Jacobian, its own diagonal), so CHOLMOD analyses again only when a row joins from outside
  // it. Most set changes of the active-set loop are releases (a row that pulls, a contact that
  // starts to slip), so on the falling helix with friction the analyses must be a small part of
  // the factorisations; when every set change made a new pattern they were nearly all of them
  // (the pile: 2,352 analyses for 2,393 factorisations over 80 steps). The bound: at most half.
  RodContactOptions rods;
  rods.thickness_margin = 0.01;
  auto simulation =
      MakeCoupledSimulation({FallingHelix(0.3)}, Ground(0.3), rods, 0.01,
                            ProjectionSolverType::kDirect);
  for (int step = 0; step < 150; ++step) {
    ASSERT_TRUE(simulation->Step().finite);
  }
  FactorizationStatistics statistics;
  ASSERT_TRUE(simulation->simulator->Factorization(&statistics));
  RecordProperty("symbolic_analyses", statistics.num_symbolic_analyses);
  RecordProperty("factorizations", statistics.num_numeric_factorizations);
  EXPECT_GT(statistics.num_numeric_factorizations, 0);
  EXPECT_LE(2 * statistics.num_symbolic_analyses, statistics.num_numeric_factorizations);
}

// ---- Warm-started multipliers (solver.multiplier_warm_start). ----

// A rod on the ground (along x, N = 10, L = 1 m) and a second one dropped across it (along z,
// 2 cm above touching), with friction and rod contacts, coupled, stepped `num_steps` times.
std::unique_ptr<ContactSimulation> CrossingRods(MultiplierWarmStart start,
                                                int max_outer_iterations = 0,
                                                int max_substeps = 0) {
  RodContactOptions rods;
  rods.friction = 0.3;
  rods.thickness_margin = 0.01;
  SimulatorOptions options;
  options.time_step_in_seconds = 0.01;
  options.solver.type = ProjectionSolverType::kCholmod;
  options.solver.contact_projection = ContactProjection::kCoupled;
  options.solver.multiplier_warm_start = start;
  options.solver.outer = RodOuterLoopDefaults();
  if (max_outer_iterations > 0) options.solver.outer.max_num_outer_iterations = max_outer_iterations;
  options.max_substeps = max_substeps;
  return MakeSimulationWith(
      {StraightRod(10, 1.0, Vector3(-0.5, kRadius, 0), Vector3::UnitX()),
       StraightRod(10, 1.0, Vector3(0, 3 * kRadius + 0.02, -0.5), Vector3::UnitZ())},
      Ground(0.3), rods, true, options);
}

TEST(CoupledContactTest, WarmStartedMultipliersStartASettledCrossingWhereItEnded) {
  // Once the crossing has settled, each step's prediction sinks by g h^2 (1e-3 m, 1e-2 of a
  // segment) and XPBD's cold start begins there; the previous step's impulses, applied again,
  // put every segment back where it ended, so the start's residual must fall by orders of
  // magnitude (measured: 4.6e-5 against 0.16, the upper rod's bending rebuilt from lambda = 0;
  // the bound asks for 100x). The warm run must
  // stay physical: every step converged, at rest at the end, above the ground and the lower rod
  // to the tolerance, lengths held. (Its resting state is not the cold run's: static friction
  // holds any pose inside the cone, so the rest pose depends on the path, and the two paths
  // differ by what the tolerance allows in each step; measured 0.7 mm apart.)
  constexpr int kSteps = 150, kSettled = 100;
  constexpr double kStartGain = 100;
  constexpr double kRestSpeed = 1e-4;  // m/s over the settled steps: 1e-6 m per step
  // Tolerance x segment length (0.1 m), with the regularisation's sink well inside it.
  constexpr double kDepth = kDefaultConstraintTolerance * 0.1;
  auto cold = CrossingRods(MultiplierWarmStart::kNone);
  auto warm = CrossingRods(MultiplierWarmStart::kAll);
  double cold_start = 0, warm_start = 0, max_speed = 0;
  int num_unconverged = 0, num_warm_starts = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary c = cold->Step(), w = warm->Step();
    ASSERT_TRUE(c.finite && w.finite) << step;
    num_unconverged += !c.converged + !w.converged;
    num_warm_starts += w.num_multiplier_warm_starts;
    if (step < kSettled) continue;
    cold_start = std::max(cold_start, c.violations.front());
    warm_start = std::max(warm_start, w.violations.front());
    for (const Vector3& v : warm->state.velocities) max_speed = std::max(max_speed, v.norm());
  }
  RecordProperty("cold_start_residual", std::to_string(cold_start));
  RecordProperty("warm_start_residual", std::to_string(warm_start));
  EXPECT_EQ(num_unconverged, 0);
  EXPECT_GT(num_warm_starts, kSteps / 2);
  EXPECT_LT(kStartGain * warm_start, cold_start);
  EXPECT_LT(max_speed, kRestSpeed);
  const RodModel& model = *warm->model;
  EXPECT_GT(MinGroundGapOfAll(model, warm->state, Vector3::UnitY()), -kDepth);
  double axis_distance = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 10; ++a) {
    for (int b = 10; b < 20; ++b) {
      Vector3 a0, a1, b0, b1;
      SegmentEndPoints(model.segments()[a], warm->state.positions[a],
                       warm->state.orientations[a], &a0, &a1);
      SegmentEndPoints(model.segments()[b], warm->state.positions[b],
                       warm->state.orientations[b], &b0, &b1);
      axis_distance = std::min(
          axis_distance, std::sqrt(ClosestPointsBetweenSegments(a0, a1, b0, b1).distance_squared));
    }
  }
  EXPECT_GT(axis_distance, 2 * kRadius - kDepth);
  for (int r = 0; r < 2; ++r) {
    EXPECT_NEAR(PolylineLength(RodPolyline(model, warm->state, r)), 1.0, kDepth) << r;
  }
  // Every contact that pushes at the end of a settled step pushed at the end of the one before,
  // and each started from its own value.
  const ContactStatistics& stats = warm->handler->statistics();
  EXPECT_GT(stats.num_final_contacts, 0);
  EXPECT_EQ(stats.num_persistent_contacts, stats.num_final_contacts);
  EXPECT_EQ(stats.num_recalled_contacts, stats.num_final_contacts);
  EXPECT_GT(stats.total_recalled_contacts, 0);
  EXPECT_EQ(cold->handler->statistics().total_recalled_contacts, 0);
}

TEST(CoupledContactTest, WarmStartedMultipliersStayBoundedOverALongRest) {
  // A long run is where carried multipliers could drift: the ground rows at both ends of a
  // segment and its joints are dependent, so a split of lambda that J^T does not see is never
  // corrected, only carried on. Over 1000 steps at rest every step must converge, the
  // multipliers stay bounded (no joint's lambda above 10x its value after the first second) and
  // the rod stay put. Unlike the cold start (one exact Newton step per step: velocities 1e-8),
  // a warm start that is already within the tolerance is accepted as it is, up to tol x l
  // (1e-5 x 0.1 m) off the exact pose, and the next step corrects it: the velocity then
  // alternates within tol x l / h = 1e-4 m/s (measured 9.9e-5) while the positions come back,
  // so the drift stays at round-off (measured 1.3e-12 m; bounded by 1e-10 m, far below the
  // 1e-6 m a single accepted step may be off).
  constexpr double kCreepTolerance = 1e-10;  // m, drift after the first step, over 1000 steps
  const double kVelocityTolerance = kDefaultConstraintTolerance * 0.1 / 0.01;  // m/s
  constexpr double kGrowth = 10;
  auto simulation = MakeCoupledSimulation(
      {StraightRod(10, 1.0, Vector3(0, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, 0.01, ProjectionSolverType::kCholmod, kDefaultConstraintTolerance,
      MultiplierWarmStart::kAll);
  RodState after_first_step;
  double max_speed = 0, lambda_at_one_second = 0, max_lambda = 0;
  int num_unconverged = 0, num_warm_starts = 0, outer_iterations = 0;
  for (int step = 0; step < 1000; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    num_unconverged += !summary.converged;
    num_warm_starts += summary.num_multiplier_warm_starts;
    outer_iterations += summary.num_outer_iterations;
    const double lambda = simulation->state.multipliers.lpNorm<Eigen::Infinity>();
    if (step == 99) lambda_at_one_second = lambda;
    max_lambda = std::max(max_lambda, lambda);
    if (step == 0) {
      after_first_step = simulation->state;
      continue;
    }
    for (const Vector3& v : simulation->state.velocities) max_speed = std::max(max_speed, v.norm());
  }
  double drift = 0;
  for (int s = 0; s < simulation->model->num_segments(); ++s) {
    drift = std::max(drift, (simulation->state.positions[s] - after_first_step.positions[s]).norm());
  }
  RecordProperty("outer_iterations", outer_iterations);
  EXPECT_EQ(num_unconverged, 0);
  EXPECT_GT(num_warm_starts, 900);
  EXPECT_LT(drift, kCreepTolerance);
  EXPECT_LT(max_speed, kVelocityTolerance);
  EXPECT_LT(max_lambda, kGrowth * lambda_at_one_second);
}

TEST(CoupledContactTest, AStepThatDoesNotConvergeRunsAgainFromTheOtherStart) {
  // With one outer iteration per step, steps of the falling crossing miss the tolerance; each
  // runs again from the other start (cold after a warm start, warm after one the safeguard
  // undid), and its summary holds both runs: two outer iterations, the iterates of both (start
  // and end of each run), and the converged flag and violation of the run it kept.
  auto simulation = CrossingRods(MultiplierWarmStart::kAll, /*max_outer_iterations=*/1);
  int num_retries = 0, num_after_warm = 0;
  for (int step = 0; step < 60; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite) << step;
    if (summary.num_multiplier_warm_start_retries == 0) continue;
    ++num_retries;
    num_after_warm += summary.num_multiplier_warm_starts;
    EXPECT_EQ(summary.num_multiplier_warm_starts + summary.num_rejected_multiplier_warm_starts, 1)
        << step;
    EXPECT_EQ(summary.num_outer_iterations, 2) << step;
    ASSERT_EQ(summary.violations.size(), 4u) << step;
    EXPECT_EQ(summary.converged, summary.violation < kDefaultConstraintTolerance) << step;
    // The kept run ends lower than the other one, or converged.
    const double other = std::min(summary.violations[1], summary.violations[3]);
    EXPECT_TRUE(summary.converged || summary.violation <= other + kRoundOff) << step;
  }
  EXPECT_GT(num_retries, 0);
  EXPECT_GT(num_after_warm, 0);
}

TEST(CoupledContactTest, RecalledMultipliersFollowTheirContactWhenCandidatesAppearVanishAndMove) {
  // The handler carries each contact's multipliers by key (rod pair, or segment and end on the
  // ground), not by position in the candidate list: the second step has other candidates in
  // another order, and each contact it shares with the first must get its own values back; the
  // new ones start at zero.
  // 1 mm into the ground: every end is a candidate (a candidate comes within the margin, 0).
  RodModel model =
      BuildModel({StraightRod(6, 0.6, Vector3(-0.3, kRadius - 1e-3, 0), Vector3::UnitX())});
  auto handler = MakeHandler(Ground(0.5), std::nullopt);
  ASSERT_TRUE(handler->SetCoupledContacts(true));
  RodState state = MakeInitialState(model);
  // Step 1: segments 0, 1 and 2 near the ground, 3..5 lifted 1 m.
  RodState first = state;
  for (int s = 3; s < 6; ++s) first.positions[s].y() += 1.0;
  handler->GenerateCandidates(model, first, first);
  std::vector<CoupledContactRow> rows;
  handler->EvaluateCoupledRows(model, first, &rows);
  ASSERT_EQ(rows.size(), 18u);  // 3 segments x 2 ends x (normal + 2 friction rows)
  // lambda_n = 1 + segment + end / 10 on every end, and a friction impulse on segment 1's rows.
  for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
    if (rows[r].tangent) {
      if (rows[r].segment == 1) handler->AddToCoupledMultiplier(r, rows[r], 0.25);
      continue;
    }
    handler->AddToCoupledMultiplier(r, rows[r], 1 + rows[r].segment + 0.1 * (rows[r].feature / 3));
  }
  // Step 2: segment 0 lifted (vanishes), 1 and 2 stay, 3 comes down (appears).
  RodState second = state;
  second.positions[0].y() += 1.0;
  for (int s = 4; s < 6; ++s) second.positions[s].y() += 1.0;
  handler->GenerateCandidates(model, second, second);
  std::vector<Vector6> impulses(model.num_segments(), Vector6::Zero());
  EXPECT_EQ(handler->RecallCoupledMultipliers(&impulses), 4);  // both ends of 1 and 2
  handler->EvaluateCoupledRows(model, second, &rows);
  ASSERT_EQ(rows.size(), 18u);
  for (const CoupledContactRow& row : rows) {
    if (row.tangent) continue;
    const double expected = row.segment == 3 ? 0.0 : 1 + row.segment + 0.1 * (row.feature / 3);
    EXPECT_DOUBLE_EQ(row.multiplier, expected) << "segment " << row.segment;
  }
  // The impulses are those the rows applied: on segment 1 both ends' normal and friction
  // rows, none on the vanished segment 0 or the new segment 3.
  EXPECT_EQ(impulses[0], Vector6::Zero());
  EXPECT_EQ(impulses[3], Vector6::Zero());
  EXPECT_NEAR(impulses[2].head<3>().dot(Vector3::UnitY()), 3 + 3.1, 1e-12);
  EXPECT_GT(impulses[1].head<3>().norm(), 2 + 2.1);
  // Nothing carries over when the previous step had no coupled contacts.
  auto fresh = MakeHandler(Ground(0.5), std::nullopt);
  ASSERT_TRUE(fresh->SetCoupledContacts(true));
  fresh->GenerateCandidates(model, second, second);
  EXPECT_EQ(fresh->RecallCoupledMultipliers(&impulses), 0);
}

TEST(CoupledContactTest, AWarmStartedSplitStepIsTheStepOfItsSubstepsFromTheSameContacts) {
  // The falling crossing with 1 outer iteration per step and max_substeps 8: steps of the
  // impact do not converge in one and are split. A run told each step's substeps
  // (set_num_substeps) recalls its contacts' and joints' multipliers over the same steps, so the
  // two agree bit for bit at every step: an attempt that runs again starts from the contacts
  // the step started with (RestoreStepStart), not from those the abandoned attempt ended with.
  // Without a warm start as well: the rows of the system's structure carry over steps, and
  // with them the pattern CHOLMOD factorises and its round-off.
  constexpr int kSteps = 60;
  for (MultiplierWarmStart start : {MultiplierWarmStart::kNone, MultiplierWarmStart::kContacts,
                                    MultiplierWarmStart::kAll}) {
    SCOPED_TRACE(MultiplierWarmStartToString(start));
    auto split = CrossingRods(start, /*max_outer_iterations=*/1, /*max_substeps=*/8);
    auto fixed = CrossingRods(start, /*max_outer_iterations=*/1);
    int num_split = 0;
    for (int step = 0; step < kSteps; ++step) {
      const StepSummary summary = split->Step();
      std::string error;
      ASSERT_TRUE(fixed->simulator->set_num_substeps(summary.num_substeps, &error)) << error;
      const StepSummary kept = fixed->Step();
      ASSERT_TRUE(summary.finite) << step;
      EXPECT_EQ(summary.violations, kept.violations) << step;
      EXPECT_EQ(summary.converged, kept.converged) << step;
      for (int s = 0; s < split->model->num_segments(); ++s) {
        ASSERT_EQ(split->state.positions[s], fixed->state.positions[s]) << step << " " << s;
        ASSERT_EQ(split->state.orientations[s].coeffs(), fixed->state.orientations[s].coeffs())
            << step << " " << s;
      }
      if (summary.num_abandoned_attempts > 0) ++num_split;
    }
    EXPECT_GT(num_split, 0) << "the impact must split steps";
    if (start == MultiplierWarmStart::kNone) continue;
    EXPECT_GT(fixed->handler->statistics().total_recalled_contacts, 0)
        << "substeps must start from recalled contacts";
  }
}

TEST(CoupledContactTest, RestoringTheStepStartRecallsTheContactsTheStepStartedWith) {
  // SaveStepStart after a step whose ground ends pushed; an attempt that then recalls, pushes
  // other values and ends; RestoreStepStart: the next candidates recall the first values again,
  // as a handler that never ran the attempt does.
  RodModel model = BuildModel({StraightRod(4, 0.4, Vector3(-0.2, kRadius - 1e-3, 0),
                                           Vector3::UnitX())});
  RodState state = MakeInitialState(model);
  auto push = [&](RodContactHandler* handler, double value) {
    std::vector<CoupledContactRow> rows;
    handler->EvaluateCoupledRows(model, state, &rows);
    for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
      if (!rows[r].tangent) handler->AddToCoupledMultiplier(r, rows[r], value + rows[r].segment);
    }
  };
  auto recalled = [&](RodContactHandler* handler) {
    std::vector<Vector6> impulses(model.num_segments(), Vector6::Zero());
    handler->RecallCoupledMultipliers(&impulses);
    std::vector<CoupledContactRow> rows;
    handler->EvaluateCoupledRows(model, state, &rows);
    std::vector<double> multipliers;
    for (const CoupledContactRow& row : rows) multipliers.push_back(row.multiplier);
    return multipliers;
  };
  auto handler = MakeHandler(Ground(0.5), std::nullopt);
  auto reference = MakeHandler(Ground(0.5), std::nullopt);
  for (RodContactHandler* h : {handler.get(), reference.get()}) {
    ASSERT_TRUE(h->SetCoupledContacts(true));
    h->GenerateCandidates(model, state, state);
    push(h, 1.0);
  }
  handler->SaveStepStart();
  handler->GenerateCandidates(model, state, state);  // the abandoned attempt
  EXPECT_EQ(recalled(handler.get())[0], 1.0);
  push(handler.get(), 2.0);
  handler->RestoreStepStart();
  handler->GenerateCandidates(model, state, state);
  reference->GenerateCandidates(model, state, state);
  const std::vector<double> expected = recalled(reference.get());
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(recalled(handler.get()), expected);
  EXPECT_EQ(handler->statistics().num_persistent_contacts,
            reference->statistics().num_persistent_contacts);
}

TEST(CoupledContactTest, AWarmStartThatTheSceneNoLongerFitsIsUndone) {
  // A rod at rest on the ground is thrown up at 3 m/s: the previous step's ground impulses
  // would push it further up from contacts it has left, a worse start than the prediction,
  // and the safeguard must undo them: the step then flies as a cold one, v = 3 - g h.
  constexpr double kThrow = 3.0;       // m/s
  constexpr double kRoundOffSpeed = 1e-9;  // m/s
  auto simulation = MakeCoupledSimulation(
      {StraightRod(10, 1.0, Vector3(-0.5, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, 0.01, ProjectionSolverType::kCholmod, kDefaultConstraintTolerance,
      MultiplierWarmStart::kAll);
  int num_warm_starts = 0;
  for (int step = 0; step < 20; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.converged) << step;
    num_warm_starts += summary.num_multiplier_warm_starts;
    EXPECT_EQ(summary.num_rejected_multiplier_warm_starts, 0) << step;
  }
  EXPECT_GT(num_warm_starts, 10);
  for (Vector3& v : simulation->state.velocities) v = Vector3(0, kThrow, 0);
  const StepSummary thrown = simulation->Step();
  EXPECT_TRUE(thrown.converged);
  EXPECT_EQ(thrown.num_rejected_multiplier_warm_starts, 1);
  EXPECT_EQ(thrown.num_multiplier_warm_starts, 0);
  for (const Vector3& v : simulation->state.velocities) {
    EXPECT_NEAR(v.y(), kThrow - kGravity * 0.01, kRoundOffSpeed);
  }
}

TEST(CoupledContactTest, ContactWarmStartWithoutCoupledContactsIsRefusedWithTheKeyNamed) {
  RodModel model = BuildModel({StraightRod(4, 1.0, Vector3::Zero(), Vector3::UnitX())});
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.multiplier_warm_start = MultiplierWarmStart::kContacts;
  std::string error;
  EXPECT_EQ(RodSimulator::Create(model, options, &error), nullptr);
  EXPECT_NE(error.find("solver.multiplier_warm_start"), std::string::npos) << error;
  EXPECT_NE(error.find("contact_projection"), std::string::npos) << error;
  options.solver.multiplier_warm_start = MultiplierWarmStart::kAll;  // the joints alone
  EXPECT_NE(RodSimulator::Create(model, options, &error), nullptr) << error;
}

TEST(CoupledContactTest, FallingHelixOnAFrictionlessGroundConvergesEveryStep) {
  // Ground normal rows alone (no friction pass, no rod-rod pass): Newton with the active set
  // converges every step, the impacts included (2 to 3 outer iterations).
  constexpr double kPenetrationTolerance = 2e-6;  // m: tolerance 1e-5 x segment length 0.157 m
  double min_gap = 0;
  int num_active = 0;
  EXPECT_EQ(CoupledFallingHelix(0.0, false, &min_gap, &num_active), 0);
  EXPECT_GT(min_gap, -kPenetrationTolerance);
  EXPECT_GT(num_active, 0);
}

TEST(CoupledContactTest, FallingHelixOnAFrictionlessGroundConvergesAtTheScenesTimeStep) {
  // scenes/helix_on_ground.json without rod contacts and friction (h = 0.02 s, from 0.5 m): the
  // active set used to cycle with period 2 (a row clamped to lambda = 0 penetrated again at the
  // next iteration; 120 of 150 steps unconverged). The active-set loop inside each outer
  // iteration solves the linearised complementarity problem, so the set settles with Newton's
  // iterate. Measured: 0 of 150 unconverged; up to 2 are allowed for an impact step that needs
  // more than the 25 outer iterations on another machine's rounding.
  constexpr int kMaxUnconvergedSteps = 2;
  constexpr double kPenetrationTolerance = 2e-6;  // m: tolerance 1e-5 x segment length 0.157 m
  double min_gap = 0;
  int num_active = 0;
  const int num_unconverged = CoupledFallingHelix(0.0, false, &min_gap, &num_active, 0.02, 0.5);
  RecordProperty("unconverged_steps", num_unconverged);
  EXPECT_LE(num_unconverged, kMaxUnconvergedSteps);
  EXPECT_GT(min_gap, -kPenetrationTolerance);
  EXPECT_GT(num_active, 0);
}

TEST(CoupledContactTest, DeflatedConjugateGradientSurvivesContactRowsJoiningAndLeaving) {
  // The frictionless falling helix of the test above with deflated CG: ground rows join at the
  // impact and leave when segments lift off, so the systems change size between solves (the
  // recycled space of the old size must be dropped, never applied) and back. Every step must
  // still converge as with CHOLMOD, with no failed solve and no penetration.
  constexpr double kPenetrationTolerance = 2e-6;  // m: tolerance 1e-5 x segment length 0.157 m
  const RodDescription helix = FallingHelix(0.3);
  auto deflated = MakeCoupledSimulation({helix}, Ground(0.0), std::nullopt, 0.01,
                                        ProjectionSolverType::kDeflatedConjugateGradient);
  auto cholmod = MakeCoupledSimulation({helix}, Ground(0.0), std::nullopt, 0.01);
  EXPECT_EQ(deflated->simulator->SolverName(), "deflated_conjugate_gradient(jacobi,8)");
  const int joint_rows = 6 * deflated->model->num_joints();
  std::set<int> sizes;
  int num_deflated_steps = 0;
  double min_gap = std::numeric_limits<double>::infinity(), deviation = 0;
  for (int step = 0; step < 150; ++step) {
    const StepSummary summary = deflated->Step();
    cholmod->Step();
    ASSERT_TRUE(summary.finite) << step;
    EXPECT_TRUE(summary.converged) << step;
    EXPECT_EQ(summary.num_failed_solves, 0) << step;
    sizes.insert(deflated->simulator->system()->rows());
    num_deflated_steps += deflated->simulator->last_solve_summary().recycled_dimension > 0;
    min_gap = std::min(min_gap, MinGroundGapOfAll(*deflated->model, deflated->state,
                                                  Vector3::UnitY()));
    for (int s = 0; s < deflated->model->num_segments(); ++s) {
      deviation = std::max(deviation,
                           (deflated->state.positions[s] - cholmod->state.positions[s]).norm());
    }
  }
  RecordProperty("deflated_steps", num_deflated_steps);
  char deviation_text[32];
  std::snprintf(deviation_text, sizeof(deviation_text), "%.3g", deviation);
  RecordProperty("max_deviation_from_cholmod_m", deviation_text);
  EXPECT_GT(min_gap, -kPenetrationTolerance);
  // The coupled systems are solved to rtol 1e-10 by both solvers, so the paths agree far below
  // the outer tolerance: measured 6.9e-9 m after 150 steps with impacts; 1e-6 m (as for the
  // solvers without contacts, RodSimulatorTest.AllLinearSolversGiveTheDirectTrajectory) leaves
  // room for another machine's rounding to grow through the impacts.
  constexpr double kTrajectoryTolerance = 1e-6;  // m
  EXPECT_LT(deviation, kTrajectoryTolerance);
  // Systems without and with contact rows, of more than one size with rows.
  EXPECT_EQ(*sizes.begin(), joint_rows);
  EXPECT_GE(sizes.size(), 3u);
  // The space is still used where the size repeats.
  EXPECT_GT(num_deflated_steps, 0);
}

// Two free soft rods (N = 10, L = 1 m, E = 1e6 Pa, r = 20 mm) crossing at `angle` in the x-z
// plane, B 0.3 m above A, closing along y at `speed` m/s (A takes `share` of it, B the rest plus
// a lateral `drift`): trials of bench/contacts/impact_trials (seed 20261215; its --trace prints
// these numbers) in which the coupled projection let B through A, or blew both rods up.
struct FastCrossing {
  double time_step, angle, speed, share;
  Vector3 offset, drift;
  double max_length_change;  // |length / rest length - 1| at any step's end
};

TEST(CoupledContactTest, SoftRodsCrossingFastNeitherPassThroughNorStretch) {
  const FastCrossing crossings[] = {
      // h = 0.005 s, trial 3: B went through A in its third step.
      {0.005, 0.59894867269063035, 28.355061170055802, 0.60442150893843272,
       Vector3(-0.094634221197224089, 0, -0.13455499276116167),
       Vector3(0.7878911444347132, 0, -0.14156421794269403), 1e-3},
      // h = 0.005 s, trial 18: through, then joints opened by metres.
      {0.005, 0.86196691981046958, 22.902564020635992, 0.56747655756995463,
       Vector3(-0.23971324787538639, 0, -0.043155958118359261),
       Vector3(-0.7640274427631667, 0, 0.1726989812552866), 1e-3},
      // h = 0.02 s, trial 544: a correction moved segments by 27 m and the rods grew 14-fold.
      // The trust region on corrections (LimitCorrection) keeps them within 1.2%, in a step
      // that does not converge and says so; the issue's 1e-3 is not met here (docs/contacts.md).
      {0.02, 1.3566461387978539, 20.671339172150731, 0.11986388166908181,
       Vector3(0.016493669702792091, 0, 0.17046154306564526),
       Vector3(-0.036220492153341333, 0, 0.97568231135988115), 0.02}};
  for (const FastCrossing& crossing : crossings) {
    const Vector3 direction_b(std::cos(crossing.angle), 0.0, std::sin(crossing.angle));
    RodDescription a = StraightRod(10, 1.0, Vector3(-0.5, 0, 0), Vector3::UnitX());
    RodDescription b =
        StraightRod(10, 1.0, crossing.offset + Vector3(0, 0.3, 0) - 0.5 * direction_b, direction_b);
    a.radius = b.radius = 0.02;
    a.velocity = Vector3(0, crossing.share * crossing.speed, 0);
    b.velocity = Vector3(0, -(1.0 - crossing.share) * crossing.speed, 0) + crossing.drift;
    SimulatorOptions options;
    options.time_step_in_seconds = crossing.time_step;
    options.solver.type = ProjectionSolverType::kDirect;
    options.solver.contact_projection = ContactProjection::kCoupled;
    options.solver.outer = RodOuterLoopDefaults();
    auto simulation = MakeSimulationWith({a, b}, std::nullopt, RodContactOptions(),
                                         /*gravity=*/false, options);
    ASSERT_TRUE(simulation->handler->coupled());
    const RodModel& model = *simulation->model;
    const int num_steps = static_cast<int>(std::ceil(0.3 / crossing.time_step));
    for (int step = 0; step < num_steps; ++step) {
      const RodState before = simulation->state;
      const StepSummary summary = simulation->Step();
      ASSERT_TRUE(summary.finite) << crossing.angle << " step " << step;
      EXPECT_FALSE(RodsCrossed(model, before, simulation->state, 0, 1).crossed)
          << crossing.angle << " step " << step;
      // The issue's bound on the length change in fast impacts, 1e-3: held, or the step says it
      // did not converge.
      for (int r = 0; r < 2; ++r) {
        const double change =
            std::abs(PolylineLength(RodPolyline(model, simulation->state, r)) - 1.0);
        EXPECT_LT(change, crossing.max_length_change) << crossing.angle << " step " << step;
        if (change > 1e-3) {
          EXPECT_FALSE(summary.converged) << crossing.angle << " step " << step;
        }
      }
    }
  }
}

TEST(CoupledContactTest, DirectUsesCholmodForSystemsWithContactRowsAndSaysSo) {
  auto simulation = MakeCoupledSimulation(
      {StraightRod(10, 1.0, Vector3(0, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, 0.01, ProjectionSolverType::kDirect);
  EXPECT_NE(simulation->simulator->SolverName().find("cholmod"), std::string::npos)
      << simulation->simulator->SolverName();
  for (int step = 0; step < 20; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    EXPECT_TRUE(summary.converged) << step;
  }
  EXPECT_FALSE(simulation->simulator->system()->IsBlockTridiagonal());
  EXPECT_GT(simulation->simulator->system()->rows(), 6 * simulation->model->num_joints());
}

TEST(CoupledContactTest, TheBlockCholeskyFollowsCholmodThroughContactsWithFriction) {
  // Two crossed rods dropped on the ground with friction: ground rows and rod-rod rows, normal
  // and friction rows merged into blocks by the block Cholesky (solver type block_cholesky on
  // chains with contact rows). CHOLMOD is the reference for the same systems. Both solve to their
  // residual test, so the trajectories may part only by round-off amplified over the steps; 1e-9
  // m over 60 steps leaves a margin of 1e3-1e4 over the observed differences (1e-13..1e-12 m)
  // and is 1e-6 of the 1 cm the rods fall onto each other. A wrong factor is caught: with the
  // small-block update dropping one term of its inner sum the first contact step fails its
  // residual test (checked by breaking it).
  const std::vector<RodDescription> rods = {
      StraightRod(10, 1.0, Vector3(0, kRadius + 0.01, 0), Vector3::UnitX()),
      StraightRod(10, 1.0, Vector3(0.5, 3 * kRadius + 0.03, -0.5), Vector3::UnitZ())};
  RodContactOptions rod_contacts;
  rod_contacts.friction = 0.5;
  auto block = MakeCoupledSimulation(rods, Ground(0.5), rod_contacts, 0.01,
                                     ProjectionSolverType::kBlockCholesky);
  auto cholmod = MakeCoupledSimulation(rods, Ground(0.5), rod_contacts, 0.01,
                                       ProjectionSolverType::kCholmod);
  constexpr double kAgreement = 1e-9;
  double largest = 0;
  for (int step = 0; step < 60; ++step) {
    ASSERT_TRUE(block->Step().converged) << step;
    ASSERT_TRUE(cholmod->Step().converged) << step;
    for (int s = 0; s < block->model->num_segments(); ++s) {
      largest = std::max(largest,
                         (block->state.positions[s] - cholmod->state.positions[s]).norm());
    }
  }
  EXPECT_LT(largest, kAgreement);
  const ContactStatistics& stats = block->handler->statistics();
  EXPECT_GT(stats.total_active_rod_contacts, 0);
  EXPECT_GT(stats.total_active_ground_contacts, 0);
  EXPECT_NE(block->simulator->SolverName().find("block_cholesky"), std::string::npos);
}

TEST(CoupledContactTest, CoupledWithASolverThatFormsNoSystemIsRefusedWithTheKeyNamed) {
  RodModel model = BuildModel({StraightRod(4, 1.0, Vector3::Zero(), Vector3::UnitX())});
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kXpbdGaussSeidel;
  options.solver.contact_projection = ContactProjection::kCoupled;
  std::string error;
  EXPECT_EQ(RodSimulator::Create(model, options, &error), nullptr);
  EXPECT_NE(error.find("solver.contact_projection"), std::string::npos) << error;
  options.solver.contact_projection = ContactProjection::kAlternating;
  EXPECT_NE(RodSimulator::Create(model, options, &error), nullptr) << error;
}

TEST(RodContactSimulationTest, ContactStepsBelowTheirToleranceSayConvergedAndTheOthersDoNot) {
  // Under the default tolerance the step's converged flag and violation must agree with an
  // independent measurement of the end state: the scaled joint residual (ConstraintResidual
  // times ConstraintRowScales) and the deepest ground penetration over a segment length. Run on
  // a rod that sticks to an incline (where the alternating projection converges slowly) and on
  // one that slides.
  constexpr double kMu = 0.5;
  constexpr double kAgreement = 1e-12;  // the same quantity computed twice: round-off only
  for (double theta : {std::atan(kMu) - 0.05, std::atan(kMu) + 0.1}) {
    const Vector3 normal(-std::sin(theta), std::cos(theta), 0);
    RodDescription rod = StraightRod(10, 1.0, kRadius * normal, Vector3::UnitX());
    rod.angle_deg = theta * 180.0 / std::numbers::pi;
    auto simulation = MakeContactSimulation({rod}, Ground(kMu, normal), std::nullopt, 0.01, true,
                                            RodOuterLoopDefaults());
    const RodModel& model = *simulation->model;
    const Eigen::VectorXd scales = ConstraintRowScales(model);
    int num_unconverged = 0;
    for (int step = 0; step < 100; ++step) {
      const StepSummary summary = simulation->Step();
      ASSERT_TRUE(summary.finite);
      ASSERT_TRUE(summary.has_tolerance);
      // The state before the velocity update is gone; the positions are unchanged by it, and so
      // are the residual and the penetrations (restitution is 0 here).
      Eigen::VectorXd residual;
      ConstraintResidual(model, simulation->state, 0.01, &residual);
      double measured = residual.cwiseProduct(scales).lpNorm<Eigen::Infinity>();
      for (int s = 0; s < model.num_segments(); ++s) {
        measured = std::max(measured, -MinGroundGap(model, simulation->state, s, normal) /
                                          model.segments()[s].length);
      }
      EXPECT_NEAR(summary.violation, measured, kAgreement) << "theta " << theta << " step " << step;
      EXPECT_EQ(summary.converged, measured < kDefaultConstraintTolerance)
          << "theta " << theta << " step " << step << " violation " << measured;
      num_unconverged += !summary.converged;
    }
    RecordProperty(theta < std::atan(kMu) ? "unconverged_sticking" : "unconverged_sliding",
                   num_unconverged);
  }
}

TEST(RodContactSimulationTest, SingleSegmentRodsComeToRestOnTheGround) {
  // No joints, so no linear system: the contact passes alone must stop each segment at the
  // ground (dropped from 0.5 m it hits at 3.1 m/s) and the steps must converge once it rests.
  constexpr double kRoundOff = 1e-12;  // m, the depth a pass leaves
  auto simulation = MakeContactSimulation(
      {StraightRod(1, 0.3, Vector3(0, 0.5, 0), Vector3::UnitX()),
       StraightRod(1, 0.3, Vector3(1, 0.8, 0), Vector3::UnitZ())},
      Ground(0.5), std::nullopt, 0.01, true, RodOuterLoopDefaults());
  ASSERT_EQ(simulation->model->num_joints(), 0);
  StepSummary summary;
  for (int step = 0; step < 200; ++step) {
    summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    EXPECT_GT(MinGroundGapOfAll(*simulation->model, simulation->state, Vector3::UnitY()),
              -kRoundOff) << step;
  }
  EXPECT_TRUE(summary.converged);
  for (const Vector3& v : simulation->state.velocities) EXPECT_LT(v.norm(), 1e-6);
  EXPECT_NEAR(simulation->state.positions[0].y(), kRadius, 1e-9);
}

TEST(RodContactSimulationTest, EnergyDoesNotGrowInAContactScene) {
  // A tilted rod dropped onto a rod fixed at both ends and onto the ground, with friction and
  // restitution: gravity is the only force and it is conservative, so the energy may never
  // exceed the initial one. (It is not monotone step by step even without contacts: the soft
  // bar exchanges energy with the stretch rows, which this measure leaves out.)
  constexpr double kEnergyTolerance = 1e-9;  // relative: round-off of the energy sum
  RodDescription fixed_rod = StraightRod(20, 3.0, Vector3(-1.5, 0.3, 0), Vector3::UnitX(),
                                         FixedEnds::kBoth);
  RodDescription falling = StraightRod(20, 2.0, Vector3(0.2, 0.8, -1.0), Vector3::UnitZ());
  falling.angle_deg = 10;
  GroundOptions ground = Ground(0.3);
  ground.restitution = 0.5;
  RodContactOptions rods;
  rods.friction = 0.3;
  auto simulation = MakeContactSimulation({fixed_rod, falling}, ground, rods, 0.01);
  const double initial = TotalEnergy(*simulation->model, simulation->state);
  double max_energy = -std::numeric_limits<double>::infinity();
  double energy = initial;
  for (int step = 0; step < 200; ++step) {
    ASSERT_TRUE(simulation->Step().finite);
    energy = TotalEnergy(*simulation->model, simulation->state);
    max_energy = std::max(max_energy, energy);
  }
  EXPECT_GT(simulation->handler->statistics().total_active_rod_contacts, 0);
  EXPECT_GT(simulation->handler->statistics().total_active_ground_contacts, 0);
  EXPECT_LT(max_energy, initial + kEnergyTolerance * std::abs(initial));
  EXPECT_LT(energy, initial);
}

TEST(RodContactSimulationTest, SameSceneWithAndWithoutContactsIsIdenticalUntilFirstContact) {
  const std::vector<RodDescription> rods = {
      StraightRod(10, 1.0, Vector3(0, 0.5, 0), Vector3::UnitX()),
      StraightRod(10, 1.0, Vector3(0.5, 0.8, -0.5), Vector3::UnitZ())};
  RodContactOptions rod_contacts;
  rod_contacts.friction = 0.5;
  rod_contacts.thickness_margin = 0.05;
  GroundOptions ground = Ground(0.5);
  ground.thickness_margin = 0.05;
  auto plain = MakeContactSimulation(rods, std::nullopt, std::nullopt, 0.01);
  auto with_contacts = MakeContactSimulation(rods, ground, rod_contacts, 0.01);
  int first_contact_step = -1;
  for (int step = 0; step < 100 && first_contact_step < 0; ++step) {
    plain->Step();
    with_contacts->Step();
    const ContactStatistics& stats = with_contacts->handler->statistics();
    if (stats.num_active_ground_contacts + stats.num_active_rod_contacts > 0) {
      first_contact_step = step;
      break;
    }
    for (int s = 0; s < plain->model->num_segments(); ++s) {
      ASSERT_EQ(plain->state.positions[s], with_contacts->state.positions[s]) << step;
      ASSERT_EQ(plain->state.orientations[s].coeffs(),
                with_contacts->state.orientations[s].coeffs());
      ASSERT_EQ(plain->state.velocities[s], with_contacts->state.velocities[s]);
    }
  }
  // The lower rod reaches the ground after about 0.3 s; candidates appear a step earlier.
  EXPECT_GT(first_contact_step, 10);
  EXPECT_GT(with_contacts->handler->statistics().total_ground_candidates, 0);
}

// solver.contact_solver "contact_space" (docs/contacts.md, "A contact-space projected solver"):
// the crossing of CrossingRods (two rods of 10 segments, one across the other on the ground)
// with mu = 1, run by the direct solver with one contact solver or the other.
std::unique_ptr<ContactSimulation> CrossingWithContactSolver(ContactSolver contact_solver,
                                                             double constraint_tolerance,
                                                             double friction = 1.0) {
  RodContactOptions rods;
  rods.friction = friction;
  rods.thickness_margin = 0.01;
  SimulatorOptions options;
  options.time_step_in_seconds = 0.01;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.contact_projection = ContactProjection::kCoupled;
  options.solver.contact_solver = contact_solver;
  options.solver.outer = RodOuterLoopDefaults();
  options.solver.outer.violation_tolerance = constraint_tolerance;
  return MakeSimulationWith(
      {StraightRod(10, 1.0, Vector3(-0.5, kRadius, 0), Vector3::UnitX()),
       StraightRod(10, 1.0, Vector3(0, 3 * kRadius + 0.02, -0.5), Vector3::UnitZ())},
      Ground(friction), rods, true, options);
}

TEST(ContactSpaceSolverTest, ReachesTheActiveSetLoopsSolutionOnACrossingOnTheGround) {
  // Each step starts both solvers from the same state (the active-set run's), so a step's
  // result is compared, not two paths that part by what the tolerance allows. Frictionless, so
  // that the problem of each outer iteration, a regularised LCP on a positive definite W, has
  // one solution: with mu = 1 the two differ by up to 0.39 mm in one step, both converged,
  // because a contact the projected solve leaves on the friction disc slips (its C_t is not
  // part of the step's violation) where the active-set loop keeps it sticking, or slips with
  // its own kinetic target. Both run each step until the scaled residual is below the
  // tolerance, every row within tol x 0.1 m = 1e-6 m, so the positions may differ by a few
  // 1e-6 m through the conditioning of the dependent rows (measured 4.3e-6 m), and no more.
  constexpr double kPositionAgreement = 1e-5;  // m, 10 x tol x segment length
  constexpr int kSteps = 40;
  constexpr double kFriction = 0.0;
  auto active_set = CrossingWithContactSolver(ContactSolver::kActiveSet, kDefaultConstraintTolerance, kFriction);
  auto contact_space = CrossingWithContactSolver(ContactSolver::kContactSpace, kDefaultConstraintTolerance, kFriction);
  EXPECT_NE(contact_space->simulator->SolverName().find("contact_space"), std::string::npos);
  double max_difference = 0;
  int num_contact_space_solves = 0, num_sweeps = 0, max_active_contacts = 0;
  int num_unconverged_solves = 0;
  for (int step = 0; step < kSteps; ++step) {
    contact_space->state = active_set->state;
    const StepSummary a = active_set->Step(), c = contact_space->Step();
    ASSERT_TRUE(a.converged) << step;
    ASSERT_TRUE(c.converged) << step;
    num_contact_space_solves += c.num_contact_space_solves;
    num_sweeps += c.num_contact_space_sweeps;
    num_unconverged_solves += c.num_unconverged_contact_space_solves;
    EXPECT_EQ(a.num_contact_space_solves, 0);
    max_active_contacts =
        std::max(max_active_contacts,
                 contact_space->handler->statistics().num_active_rod_contacts +
                     contact_space->handler->statistics().num_active_ground_contacts);
    for (int s = 0; s < active_set->model->num_segments(); ++s) {
      max_difference = std::max(
          max_difference,
          (active_set->state.positions[s] - contact_space->state.positions[s]).norm());
    }
  }
  // The projected solve may stop at its sweep cap (the dependent rows' split converges slowly;
  // measured: 9 of 59 solves): the step's own test decides, and every step converged above.
  RecordProperty("max_position_difference", std::to_string(max_difference));
  RecordProperty("unconverged_projected_solves", std::to_string(num_unconverged_solves));
  EXPECT_GT(max_active_contacts, 20);  // both rods on the ground and the crossing pushing
  EXPECT_GT(num_contact_space_solves, kSteps);
  EXPECT_GT(num_sweeps, num_contact_space_solves);
  EXPECT_LT(max_difference, kPositionAgreement);
}

TEST(ContactSpaceSolverTest, ARodRestingOnTheGroundStaysThereWithItsLengthHeld) {
  // CoupledContactTest.RodRestingOnTheGround... under the contact-space solve: every step
  // converges, the rod sinks once and then stays, and its length holds within the tolerance's
  // bound (tolerance x segment length). The sink: the regularisation's 2 eps g h^2 (2e-9 m), as
  // with the active-set loop, plus what the projected solve leaves, which stops with every row
  // within 0.05 x tolerance x segment length (5e-8 m; measured sink 7.3e-9 m, deepest end
  // 2.2e-8 m below the ground) where the active-set loop's factorisation is exact.
  constexpr double kTimeStep = 0.01;
  constexpr int kSteps = 200;
  constexpr double kSegmentLength = 0.1;  // m
  const double kSinkTolerance = 2 * kContactRegularization * kGravity * kTimeStep * kTimeStep +
                                0.05 * kDefaultConstraintTolerance * kSegmentLength;
  constexpr double kCreepTolerance = 1e-9;  // m over the steps after the first
  constexpr double kLength = kDefaultConstraintTolerance * kSegmentLength;  // m
  SimulatorOptions options;
  options.time_step_in_seconds = kTimeStep;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.contact_projection = ContactProjection::kCoupled;
  options.solver.contact_solver = ContactSolver::kContactSpace;
  options.solver.outer = RodOuterLoopDefaults();
  auto simulation = MakeSimulationWith(
      {StraightRod(10, 1.0, Vector3(0, kRadius, 0), Vector3::UnitX())}, Ground(0.5),
      std::nullopt, true, options);
  const RodState initial = simulation->state;
  RodState after_first_step;
  int num_unconverged = 0, num_solves = 0;
  double deepest = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite);
    num_unconverged += !summary.converged;
    num_solves += summary.num_contact_space_solves;
    if (step == 0) after_first_step = simulation->state;
    for (int s = 0; s < simulation->model->num_segments(); ++s) {
      deepest = std::min(deepest, MinGroundGap(*simulation->model, simulation->state, s,
                                               Vector3::UnitY()));
    }
  }
  double sink = 0, drift = 0;
  for (int s = 0; s < simulation->model->num_segments(); ++s) {
    sink = std::max(sink, (after_first_step.positions[s] - initial.positions[s]).norm());
    drift = std::max(drift, (simulation->state.positions[s] - after_first_step.positions[s]).norm());
  }
  EXPECT_EQ(num_unconverged, 0);
  EXPECT_GE(num_solves, kSteps);
  EXPECT_LT(sink, kSinkTolerance);
  EXPECT_LT(drift, kCreepTolerance);
  EXPECT_GT(deepest, -kSinkTolerance);
  EXPECT_NEAR(PolylineLength(RodPolyline(*simulation->model, simulation->state, 0)), 1.0, kLength);
  EXPECT_EQ(simulation->handler->statistics().num_active_ground_contacts, 20);
}

TEST(ContactSpaceSolverTest, ARodOnARodHoldsItsLengthAndDoesNotSinkIntoIt) {
  // The crossing with mu = 0.3 (contacts may slip) at the default tolerance for 100 steps (the
  // upper rod lands in step 2 and settles): every step converges, the overlap with the other
  // rod and the ground stays within tolerance x segment length (0.1 m), as in the active-set
  // loop's WarmStartedMultipliersStartASettledCrossingWhereItEnded, and each rod's length, over
  // every step, within its 9 joints' gaps of tolerance x segment length each (measured 3.7e-6).
  constexpr int kSteps = 100;
  constexpr double kDepth = kDefaultConstraintTolerance * 0.1;  // m
  constexpr double kLength = 9 * kDepth;  // m
  auto simulation =
      CrossingWithContactSolver(ContactSolver::kContactSpace, kDefaultConstraintTolerance, 0.3);
  const RodModel& model = *simulation->model;
  int num_unconverged = 0;
  double axis_distance = std::numeric_limits<double>::infinity(), ground_gap = 0, length = 0;
  for (int step = 0; step < kSteps; ++step) {
    const StepSummary summary = simulation->Step();
    ASSERT_TRUE(summary.finite) << step;
    num_unconverged += !summary.converged;
    for (int a = 0; a < 10; ++a) {
      for (int b = 10; b < 20; ++b) {
        axis_distance = std::min(axis_distance, AxisDistance(model, simulation->state, a, b));
      }
    }
    ground_gap = std::min(ground_gap, MinGroundGapOfAll(model, simulation->state, Vector3::UnitY()));
    for (int r = 0; r < 2; ++r) {
      length = std::max(length,
                        std::abs(PolylineLength(RodPolyline(model, simulation->state, r)) - 1.0));
    }
  }
  EXPECT_EQ(num_unconverged, 0);
  EXPECT_GT(simulation->handler->statistics().num_active_rod_contacts, 0);
  EXPECT_GT(axis_distance, 2 * kRadius - kDepth);
  EXPECT_GT(ground_gap, -kDepth);
  EXPECT_LT(length, kLength);
}

TEST(ContactSpaceSolverTest, ItIsRefusedWithTheKeyNamedWhereItCannotRun) {
  RodModel model = BuildModel({StraightRod(4, 1.0, Vector3::Zero(), Vector3::UnitX())});
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kCholmod;
  options.solver.contact_projection = ContactProjection::kCoupled;
  options.solver.contact_solver = ContactSolver::kContactSpace;
  std::string error;
  EXPECT_EQ(RodSimulator::Create(model, options, &error), nullptr);  // not direct
  EXPECT_NE(error.find("solver.contact_solver"), std::string::npos) << error;
  EXPECT_NE(error.find("direct"), std::string::npos) << error;
  options.solver.type = ProjectionSolverType::kDirect;
  options.solver.contact_projection = ContactProjection::kAlternating;
  error.clear();
  EXPECT_EQ(RodSimulator::Create(model, options, &error), nullptr);  // not coupled
  EXPECT_NE(error.find("solver.contact_solver"), std::string::npos) << error;
  EXPECT_NE(error.find("coupled"), std::string::npos) << error;
  options.solver.contact_projection = ContactProjection::kCoupled;
  EXPECT_NE(RodSimulator::Create(model, options, &error), nullptr) << error;
  // Junctions: the restricted solves need chains.
  JunctionDescription junction;
  junction.a.rod = 0;
  junction.a.segment = -1;
  junction.a.end = SegmentEnd::kEnd;
  junction.b.rod = 1;
  junction.b.segment = 0;
  junction.b.end = SegmentEnd::kStart;
  RodModel joined = BuildModel({StraightRod(4, 1.0, Vector3::Zero(), Vector3::UnitX()),
                                StraightRod(4, 1.0, Vector3(1, 0, 0), Vector3::UnitY())},
                               false, {junction});
  ASSERT_GT(joined.num_junction_joints(), 0);
  error.clear();
  EXPECT_EQ(RodSimulator::Create(joined, options, &error), nullptr);
  EXPECT_NE(error.find("solver.contact_solver"), std::string::npos) << error;
  EXPECT_NE(error.find("junction"), std::string::npos) << error;
  // A value that is not a solver, as a scene gives it.
  ProjectionSolverOptions parsed;
  error.clear();
  EXPECT_FALSE(ProjectionSolverSchema().SetFromText("contact_solver", "pgs",
                                                    "solver.contact_solver", &parsed, &error));
  EXPECT_NE(error.find("solver.contact_solver"), std::string::npos) << error;
  EXPECT_NE(error.find("contact_space"), std::string::npos) << error;
  EXPECT_EQ(parsed.contact_solver, ContactSolver::kActiveSet);
}

}  // namespace
}  // namespace rod
