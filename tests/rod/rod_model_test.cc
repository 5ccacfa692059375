// Checks the model builder: masses and inertias, fixed flags, clamp joints, rest Darboux vectors
// of straight rods and helices, and rejection of invalid descriptions.
#include "rod/rod_model.h"

#include <numbers>

#include <gtest/gtest.h>

#include "rod/rod_kernels.h"
#include "rod/rod_state.h"

namespace rod {
namespace {

constexpr double kRoundoff = 1e-12;  // relative; a handful of floating-point operations

RodModel BuildOrDie(const std::vector<RodDescription>& rods, const SceneEffects& effects = {}) {
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, effects, &model, &error)) << error;
  return model;
}

TEST(RodModelTest, StraightRodHasCylinderMassAndInertia) {
  RodDescription rod;
  rod.num_segments = 10;
  rod.length = 2.0;
  rod.radius = 0.1;
  rod.density = 500;
  const RodModel model = BuildOrDie({rod});
  ASSERT_EQ(model.num_segments(), 10);
  ASSERT_EQ(model.num_joints(), 9);
  const Segment& segment = model.segments()[5];
  const double mass = std::numbers::pi * 0.01 * 0.2 * 500;
  EXPECT_NEAR(segment.mass, mass, kRoundoff * mass);
  EXPECT_NEAR(segment.inertia.x(), mass * (3 * 0.01 + 0.04) / 12, kRoundoff);
  EXPECT_NEAR(segment.inertia.z(), mass * 0.01 / 2, kRoundoff);
  EXPECT_TRUE(model.segments()[0].fixed);
  EXPECT_EQ(model.segments()[0].inverse_mass, 0.0);
  EXPECT_FALSE(model.segments()[9].fixed);
}

TEST(RodModelTest, ClampJointHasHalfTheAverageLength) {
  RodDescription rod;
  rod.num_segments = 4;
  rod.length = 4.0;
  const RodModel model = BuildOrDie({rod});
  EXPECT_TRUE(model.joints()[0].clamp);
  EXPECT_NEAR(model.joints()[0].average_length, 0.5, kRoundoff);
  EXPECT_FALSE(model.joints()[1].clamp);
  EXPECT_NEAR(model.joints()[1].average_length, 1.0, kRoundoff);
}

TEST(RodModelTest, LastFixedMakesTheLastJointTheClamp) {
  RodDescription rod;
  rod.num_segments = 5;
  rod.fixed = FixedEnds::kLast;
  const RodModel model = BuildOrDie({rod});
  EXPECT_FALSE(model.segments()[0].fixed);
  EXPECT_TRUE(model.segments()[4].fixed);
  EXPECT_FALSE(model.joints()[0].clamp);
  EXPECT_TRUE(model.joints()[3].clamp);
}

TEST(RodModelTest, BothEndsFixedWithTwoSegmentsHasNoJoint) {
  RodDescription rod;
  rod.num_segments = 2;
  rod.fixed = FixedEnds::kBoth;
  const RodModel model = BuildOrDie({rod});
  EXPECT_EQ(model.num_joints(), 0);
}

TEST(RodModelTest, RestPoseSatisfiesEveryConstraint) {
  RodDescription straight;
  straight.angle_deg = 30;
  straight.direction = Vector3(1, 0, 1);
  RodDescription helix;
  helix.shape = RodShape::kHelix;
  helix.num_segments = 60;
  helix.origin = Vector3(0, 2, 0);
  const RodModel model = BuildOrDie({straight, helix});
  const RodState state = MakeInitialState(model);
  for (const Joint& joint : model.joints()) {
    Vector6 value;
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], &value, nullptr, nullptr);
    EXPECT_LT(value.norm(), 1e-12);
  }
  EXPECT_EQ(model.rods()[1].first_joint, model.rods()[0].num_joints);
}

TEST(RodModelTest, TiltedStraightRodRisesByTheAngle) {
  RodDescription rod;
  rod.angle_deg = 30;
  rod.fixed = FixedEnds::kNone;
  const RodModel model = BuildOrDie({rod});
  const RodState state = MakeInitialState(model);
  const std::vector<Vector3> polyline = RodPolyline(model, state, 0);
  EXPECT_NEAR(polyline.back().y(), 4.0 * std::sin(std::numbers::pi / 6), 1e-12);
  EXPECT_NEAR(PolylineLength(polyline), 4.0, 1e-12);
  // The tangent is the local z axis.
  EXPECT_LT((state.orientations[3] * Vector3::UnitZ() -
             Vector3(std::cos(std::numbers::pi / 6), std::sin(std::numbers::pi / 6), 0))
                .norm(),
            1e-12);
}

TEST(RodModelTest, HelixHasTheRequestedWindingsAndCurvature) {
  RodDescription helix;
  helix.shape = RodShape::kHelix;
  helix.num_segments = 400;
  helix.helix_radius = 0.5;
  helix.helix_height = 0.5;
  helix.windings = 2.5;
  const RodModel model = BuildOrDie({helix});
  const double arc = std::hypot(2 * std::numbers::pi * 0.5 * 2.5, 0.5);
  EXPECT_NEAR(model.rods()[0].rest_length, arc, 1e-4 * arc);  // chords: O(1/N^2) shorter
  // Curvature of a helix: R / (R^2 + c^2), c = H / (2 pi W).
  const double c = 0.5 / (2 * std::numbers::pi * 2.5);
  const double curvature = 0.5 / (0.25 + c * c);
  const Joint& joint = model.joints()[200];
  EXPECT_NEAR(joint.rest_darboux.head<2>().norm(), curvature, 1e-3 * curvature);
}

TEST(RodModelTest, RejectsNegativeRadiusNamingTheField) {
  RodDescription rod;
  rod.radius = -1;
  RodModel model;
  std::string error;
  EXPECT_FALSE(RodModel::Build({rod}, {}, &model, &error));
  EXPECT_NE(error.find("rods[0].radius"), std::string::npos) << error;
  EXPECT_EQ(model.num_segments(), 0);
}

TEST(RodModelTest, RejectsZeroSegments) {
  RodDescription rod;
  rod.num_segments = 0;
  RodModel model;
  std::string error;
  EXPECT_FALSE(RodModel::Build({rod}, {}, &model, &error));
  EXPECT_NE(error.find("segments"), std::string::npos) << error;
}

TEST(RodModelTest, ListsOnlyTheEffectsTheSceneAsksFor) {
  RodDescription rod;
  EXPECT_TRUE(BuildOrDie({rod}).EffectNames().empty());
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  effects.linear_damping = 0.1;
  EXPECT_EQ(BuildOrDie({rod}, effects).EffectNames(),
            (std::vector<std::string>{"gravity", "damping"}));
}

}  // namespace
}  // namespace rod
