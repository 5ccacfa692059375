// The hard cases for rod assemblies (the project's standing requirement, docs/rod_simulator.md
// "The hard-case grid", extended to trees and nets): small trees and nets, stiff (E x 1000),
// soft (E / 1000), fine (4x the segments), coarse (half), a big time step (x4) and a long run
// (2,000 steps), each run with the solver "direct" picks. Every case must keep a finite state, report each step as converged or
// not (and, here, converge), keep the rods' lengths within what the constraint tolerance and the
// stretch compliance allow, and never gain energy: released from rest under gravity with no
// damping, the total energy may only fall (XPBD's implicit step dissipates). The net also drops
// onto the ground, and sags onto a bar fixed at both ends (contacts between the net's rods and
// another rod), with coupled contacts (friction too), where the same must hold and no segment may
// rest deeper than the contact rows' depth limit.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rod/contact_geometry.h"
#include "rod/rod_kernels.h"
#include "rod/rod_state.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "rod_energy.h"

namespace rod {
namespace {

// The outer loop's default stopping rule (SimulatorOptions): every scaled row of C + alpha_tilde
// lambda below 1e-5 (stretch rows: a strain; bend-twist rows: an angle).
constexpr double kConstraintTolerance = 1e-5;
// Rows with a compliance below this (in their units: m/N or 1/(N m^3)) are constraints, not
// springs: the inextensible default 1e-10 m/N and the rigid 0. They store no energy worth
// counting (0.5 alpha F^2 <= 0.5e-10 (M g)^2, below 1e-9 J here), while 0.5 C^2 / alpha would
// turn the allowed constraint error into spurious energy.
constexpr double kSpringCompliance = 1e-8;

// What the net meets besides gravity (net only).
enum class Support {
  kNone,
  // Released 10 cm above the ground (friction 0.2, coupled contact rows), so its centre lands
  // after about 6 steps and most of it lies on the ground by the end.
  kGround,
  // A stiff bar fixed at both ends, 5 cm below the net across its middle (rod contacts with
  // friction 0.2, coupled): the net sags onto it within a few steps and hangs over it.
  kBar,
};

struct HardCase {
  std::string name;
  std::string structure;  // "tree" or "net"
  double young_modulus_factor = 1;
  double segments_factor = 1;  // 0.5: coarse (half the segments)
  double time_step_factor = 1;
  int num_steps = 100;
  Support support = Support::kNone;
  // Split a step that does not converge, up to this many substeps (the scene key; 0: never). The
  // soft net (E / 1000) needs more than the default cap of 25 outer iterations in 2 of its 100
  // steps (measured: worst residual 0.012; with a cap of 100, or split steps, all converge).
  int max_substeps = 0;
};

void PrintTo(const HardCase& c, std::ostream* os) { *os << c.name; }

constexpr double kTimeStep = 0.02;  // s, as the shipped scenes
constexpr double kDropHeight = 0.1;  // m, of the net's plane above the ground (kGround)
constexpr double kBarDepth = 0.05;   // m, of the bar's axis below the net's plane (kBar)
// A pushing contact row counts any depth beyond a tenth of the radius in its residual
// (CoupledContactRow::depth_limit), so a converged step rests within it.
constexpr double kDepthLimitPerRadius = 0.1;

// A small tree (15 rods of 8 segments: depth 3, two children, the shipped tree's material) or a
// small net (6 x 6 rods joined at 36 crossings, 240 segments, corners pinned, the shipped net's
// material and elastic stretch) without ground, released from rest under gravity, no damping.
nlohmann::json SceneJson(const HardCase& c) {
  nlohmann::json scene = {{"time_step", kTimeStep * c.time_step_factor},
                          {"steps", c.num_steps},
                          {"gravity", {0, -9.81, 0}},
                          {"solver", {{"type", "direct"}}}};
  if (c.max_substeps > 0) scene["max_substeps"] = c.max_substeps;
  if (c.structure == "tree") {
    scene["tree"] = {{"depth", 3},          {"branching", 2},    {"branch_angle_deg", 35},
                     {"length", 1.0},       {"radius", 0.05},    {"length_ratio", 0.75},
                     {"radius_ratio", 0.7}, {"segments", static_cast<int>(8 * c.segments_factor)},
                     {"density", 1000},     {"young_modulus", 2e7 * c.young_modulus_factor},
                     {"junction", "elastic"}};
  } else {
    scene["net"] = {{"rows", 6},
                    {"columns", 6},
                    {"spacing", 0.1},
                    {"segments_per_cell", static_cast<int>(4 * c.segments_factor)},
                    {"radius", 0.01},
                    {"density", 1000},
                    {"young_modulus", 1e6 * c.young_modulus_factor},
                    {"stretch_compliance", 1e-4},
                    {"origin", {0, 1.0, 0}},
                    {"pinned", "corners"},
                    {"junction", "elastic"}};
    if (c.support == Support::kGround) {
      scene["net"]["origin"] = {0, kDropHeight, 0};
      scene["ground"] = {{"height", 0}, {"normal", {0, 1, 0}}, {"friction", 0.2}};
    } else if (c.support == Support::kBar) {
      // Along x under the middle row of crossings (z = 0.25 m of the 0.5 m net), 0.25 m beyond
      // the net on both sides; 20 segments of the net's radius, stiff (E 1e9 Pa).
      scene["rods"] = {{{"shape", "straight"}, {"segments", 20}, {"length", 1.0},
                        {"radius", 0.01}, {"young_modulus", 1e9},
                        {"origin", {-0.25, 1.0 - kBarDepth, 0.25}}, {"direction", {1, 0, 0}},
                        {"angle_deg", 0}, {"fixed", "both"}}};
      scene["rod_contacts"] = {{"friction", 0.2}, {"thickness_margin", 0.005}};
    }
    if (c.support != Support::kNone) scene["solver"]["contact_projection"] = "coupled";
  }
  return scene;
}

// Kinetic (translational and rotational), gravitational and elastic energy (every row with a
// spring's compliance: bend-twist rows, elastic junctions, the nets' elastic stretch), J.
double TotalEnergy(const RodModel& model, const RodState& state) {
  return RodEnergy(model, state, [](const Joint& joint, int row) {
    return joint.compliance[row] >= kSpringCompliance;
  });
}

// The deepest contact with the support, per radius (negative: a gap). The ground: a segment's
// centre is on its centreline, so a centre below r (1 - limit) is a contact deeper than the limit
// (its lower end can only be deeper still). The bar (rod 0, the scene's "rods" come first): the
// closest points of the axes of a bar segment and a net segment, r_a + r_b less their distance,
// per the smaller radius (the contact rows' own measure, CoupledContactRow::depth_limit).
double DeepestContact(Support support, const RodModel& model, const RodState& state) {
  const std::vector<Segment>& segments = model.segments();
  double deepest = -INFINITY;
  if (support == Support::kGround) {
    for (int s = 0; s < model.num_segments(); ++s) {
      deepest = std::max(deepest, (segments[s].radius - state.positions[s].y()) / segments[s].radius);
    }
    return deepest;
  }
  const RodRange& bar = model.rods()[0];
  for (int a = bar.first_segment; a < bar.first_segment + bar.num_segments; ++a) {
    Vector3 a0, a1;
    SegmentEndPoints(segments[a], state.positions[a], state.orientations[a], &a0, &a1);
    for (int b = bar.first_segment + bar.num_segments; b < model.num_segments(); ++b) {
      Vector3 b0, b1;
      SegmentEndPoints(segments[b], state.positions[b], state.orientations[b], &b0, &b1);
      const double distance = std::sqrt(ClosestPointsBetweenSegments(a0, a1, b0, b1).distance_squared);
      deepest = std::max(deepest, (segments[a].radius + segments[b].radius - distance) /
                                      std::min(segments[a].radius, segments[b].radius));
    }
  }
  return deepest;
}

// A scene's model and stepper (the stepper refers to the model, so this object stays put).
struct PreparedScene {
  Scene scene;
  RodModel model;
  std::unique_ptr<SceneStepper> stepper;
};

// Parses, builds and makes the stepper of `json`; a refusal fails the calling test.
void Prepare(const nlohmann::json& json, const std::string& name, PreparedScene* prepared) {
  std::string error;
  ASSERT_TRUE(ParseScene(json, name, &prepared->scene, &error)) << error;
  ASSERT_TRUE(BuildSceneModel(prepared->scene, &prepared->model, &error)) << error;
  prepared->stepper = CreateStepper(prepared->scene, prepared->model, StepperExtras(), &error);
  ASSERT_NE(prepared->stepper, nullptr) << error;
}

class AssemblyHardCaseTest : public ::testing::TestWithParam<HardCase> {};

TEST_P(AssemblyHardCaseTest, StaysFiniteConvergesKeepsItsLengthAndGainsNoEnergy) {
  const HardCase& c = GetParam();
  PreparedScene prepared;
  ASSERT_NO_FATAL_FAILURE(Prepare(SceneJson(c), c.name, &prepared));
  const Scene& scene = prepared.scene;
  const RodModel& model = prepared.model;
  SceneStepper* stepper = prepared.stepper.get();
  ASSERT_EQ(scene.simulator.solver.outer.violation_tolerance, kConstraintTolerance);
  EXPECT_EQ(stepper->SolverName(), c.structure == "tree" ? "tree_ldlt" : "block_cholesky");
  RodState state = MakeInitialState(model);
  const double h = scene.simulator.time_step_in_seconds;

  // The energy may exceed its initial value only by what the tolerated constraint error can
  // hide: a strain of kConstraintTolerance at every joint moves a segment by at most that times
  // its path length from a pinned segment (the tree: the longest root-to-tip path; the net: half
  // its perimeter between neighbouring corners), so the gravity energy is uncertain by
  // M g kConstraintTolerance L_path.
  double total_mass = 0;
  for (const Segment& segment : model.segments()) total_mass += segment.fixed ? 0 : segment.mass;
  const double path_length =
      c.structure == "tree" ? 1.0 * (1 + 0.75 + 0.75 * 0.75 + 0.75 * 0.75 * 0.75) : 0.5;
  const double energy_tolerance = total_mass * 9.81 * kConstraintTolerance * path_length;
  const double initial_energy = TotalEnergy(model, state);

  std::vector<double> rest_length(model.num_rods());
  for (int r = 0; r < model.num_rods(); ++r) {
    rest_length[r] = PolylineLength(RodPolyline(model, state, r));
  }
  // Each joint's three stretch rows hold to the tolerance around the elastic gap alpha F (F =
  // |lambda_s| / h^2 with h of the last substep, the step's tension), so its gap |C_s| is at most alpha F + sqrt(3)
  // kConstraintTolerance lbar, and a rod's polyline through its joint points changes length by
  // at most the sum of its joints' gaps: the bound, per rod and step, that the length must keep.
  double max_length_change = 0, max_elastic_share = 0, worst_bound_ratio = 0;
  double max_energy_excess = -INFINITY, max_depth = -INFINITY;
  int num_unconverged = 0, first_unconverged = -1, max_outer = 0;
  for (int step = 0; step < c.num_steps; ++step) {
    const StepSummary summary = stepper->Step(&state);
    ASSERT_TRUE(summary.finite) << "step " << step;
    ASSERT_TRUE(summary.has_tolerance);
    // Convergence is reported, never silent: a converged step's final residual is below the
    // tolerance, an unconverged one's above it.
    EXPECT_EQ(summary.converged, summary.violation <= kConstraintTolerance) << "step " << step;
    if (!summary.converged) {
      if (first_unconverged < 0) first_unconverged = step;
      ++num_unconverged;
    }
    max_outer = std::max(max_outer, summary.num_outer_iterations);
    std::vector<double> elastic_gap(model.num_rods(), 0.0), tolerated_gap(model.num_rods(), 0.0);
    for (int j = 0; j < model.num_joints(); ++j) {
      const Joint& joint = model.joints()[j];
      if (joint.junction >= 0) continue;
      // lambda is the last substep's (h / num_substeps when the step was split).
      const double substep = h / summary.num_substeps;
      const double force = state.multipliers.segment<3>(6 * j).norm() / (substep * substep);
      elastic_gap[joint.rod] += joint.compliance[0] * force;
      tolerated_gap[joint.rod] += std::sqrt(3.0) * kConstraintTolerance * joint.average_length;
    }
    for (int r = 0; r < model.num_rods(); ++r) {
      const double change = std::abs(PolylineLength(RodPolyline(model, state, r)) / rest_length[r] - 1);
      const double bound = (elastic_gap[r] + tolerated_gap[r]) / rest_length[r];
      ASSERT_LE(change, bound) << "rod " << r << ", step " << step
                               << (summary.converged ? ", converged" : ", not converged");
      max_length_change = std::max(max_length_change, change);
      max_elastic_share = std::max(max_elastic_share, elastic_gap[r] / rest_length[r]);
      worst_bound_ratio = std::max(worst_bound_ratio, change / bound);
    }
    max_energy_excess = std::max(max_energy_excess, TotalEnergy(model, state) - initial_energy);
    if (c.support != Support::kNone) {
      const double depth = DeepestContact(c.support, model, state);
      max_depth = std::max(max_depth, depth);
      if (summary.converged) {
        ASSERT_LE(depth, kDepthLimitPerRadius) << "step " << step;
      }
    }
  }
  for (const Vector3& x : state.positions) ASSERT_TRUE(x.allFinite());
  EXPECT_EQ(num_unconverged, 0) << "first at step " << first_unconverged
                                << ", max outer iterations " << max_outer;
  EXPECT_LE(max_energy_excess, energy_tolerance)
      << "initial energy " << initial_energy << " J, tolerance " << energy_tolerance << " J";
  // Something happened: the tree sways, the net sags (energy went into motion and springs).
  EXPECT_LT(TotalEnergy(model, state), initial_energy);
  if (c.support != Support::kNone) {
    // It reached the ground or the bar: some segment touches it (within 1% of r).
    EXPECT_GT(max_depth, -0.01) << "the net never touched its support";
    std::printf("%s: deepest segment %.3g r\n", c.name.c_str(), max_depth);
  }
  std::printf("%s: %d segments, max outer %d, length change %.3g (elastic %.3g, worst change / "
              "bound %.2f), energy excess %.3g J (tolerance %.3g J, initial %.4g J, final %.4g J)\n",
              c.name.c_str(), model.num_segments(), max_outer, max_length_change, max_elastic_share,
              worst_bound_ratio, max_energy_excess, energy_tolerance, initial_energy,
              TotalEnergy(model, state));
}

INSTANTIATE_TEST_SUITE_P(
    Grid, AssemblyHardCaseTest,
    ::testing::Values(HardCase{"tree", "tree"}, HardCase{"tree_stiff", "tree", 1000},
                      HardCase{"tree_fine", "tree", 1, 4}, HardCase{"tree_big_step", "tree", 1, 1, 4},
                      HardCase{"tree_long_run", "tree", 1, 1, 1, 2000}, HardCase{"net", "net"},
                      HardCase{"net_stiff", "net", 1000}, HardCase{"net_fine", "net", 1, 4},
                      HardCase{"net_big_step", "net", 1, 1, 4},
                      HardCase{"net_long_run", "net", 1, 1, 1, 500},
                      HardCase{"tree_soft", "tree", 1e-3}, HardCase{"tree_coarse", "tree", 1, 0.5},
                      HardCase{"net_soft", "net", 1e-3, 1, 1, 100, Support::kNone, 8}, HardCase{"net_coarse", "net", 1, 0.5},
                      HardCase{"net_on_ground", "net", 1, 1, 1, 40, Support::kGround},
                      HardCase{"net_on_ground_big_step", "net", 1, 1, 4, 10, Support::kGround},
                      HardCase{"net_on_bar", "net", 1, 1, 1, 100, Support::kBar}),
    [](const ::testing::TestParamInfo<HardCase>& info) { return info.param.name; });

// The dropped net is a case the coupling must solve: with the contacts as a separate pass after
// each outer iteration (the alternative the scenes can choose) the junctions and the contacts
// undo each other, and at the default cap most steps after the landing end above the tolerance
// (35 of 40 measured). The hard case above, coupled, must converge every step.
TEST(AssemblyOnTheGroundTest, TheAlternatingContactPassLeavesTheDroppedNetUnconverged) {
  HardCase c{"net_on_ground_alternating", "net", 1, 1, 1, 40, Support::kGround};
  nlohmann::json json = SceneJson(c);
  json["solver"]["contact_projection"] = "alternating";
  PreparedScene prepared;
  ASSERT_NO_FATAL_FAILURE(Prepare(json, c.name, &prepared));
  RodState state = MakeInitialState(prepared.model);
  int num_unconverged = 0;
  for (int step = 0; step < c.num_steps; ++step) {
    const StepSummary summary = prepared.stepper->Step(&state);
    ASSERT_TRUE(summary.finite) << "step " << step;
    EXPECT_EQ(summary.converged, summary.violation <= kConstraintTolerance) << "step " << step;
    if (!summary.converged) ++num_unconverged;
  }
  EXPECT_GE(num_unconverged, c.num_steps / 2);
}

// Rod contacts on a tree whose branches never strike each other: the segments that touch at
// rest (each branch's base on its parent and on its sibling) are held by the junctions and are
// no contact pair (TouchingAtRest in rod_contacts.cc), so the tree sways exactly as without
// contacts. When siblings, which no junction joins directly, were contact pairs, they pushed
// apart from the first step (the shipped tree: 20 steps unconverged, a length change of 0.22).
TEST(AssemblyContactsTest, ATreeWithRodContactsSwaysAsWithout) {
  const HardCase c{"tree_with_rod_contacts", "tree", 1, 1, 1, 50};
  std::vector<RodState> states;
  for (const bool contacts : {false, true}) {
    nlohmann::json json = SceneJson(c);
    if (contacts) {
      json["rod_contacts"] = {{"friction", 0.3}};
      json["solver"]["contact_projection"] = "coupled";
    }
    PreparedScene prepared;
    ASSERT_NO_FATAL_FAILURE(Prepare(json, c.name, &prepared));
    RodState state = MakeInitialState(prepared.model);
    for (int step = 0; step < c.num_steps; ++step) {
      ASSERT_TRUE(prepared.stepper->Step(&state).converged) << (contacts ? "contacts, " : "") << "step " << step;
    }
    states.push_back(state);
  }
  double largest = 0;
  for (std::size_t s = 0; s < states[0].positions.size(); ++s) {
    largest = std::max(largest, (states[1].positions[s] - states[0].positions[s]).norm());
  }
  // The same systems solved by the same exact solver: equal but for round-off.
  EXPECT_LT(largest, 1e-12);
}

// Contacts between two rods of one assembly away from their junction: a bar fixed at both ends
// (y = 0.5 m) and a rod hinged to its end by a very soft elastic junction, pointing back over it
// 20 degrees up. Gravity folds the rod down onto the bar. The segments that touch at rest near
// the hinge are no contact pair (as in one rod); the ones further out are, so the rod lands on
// the bar (mu = 1) and stays on it, its tip above it (measured: 0.68 m, still swaying by 2 mm:
// nothing damps it; lowest over the second second 0.67 m). Without rod contacts the same rod
// swings through the bar and below it (lowest -0.28 m). A rule that skipped every pair of one
// assembly would let it through as well.
TEST(AssemblyContactsTest, ARodFoldedOntoTheRodItIsJoinedToStaysOnIt) {
  const double bar_height = 0.5, radius = 0.02;
  std::vector<double> tip_heights;
  for (const bool contacts : {true, false}) {
    nlohmann::json json = {
        {"time_step", 0.01},
        {"steps", 200},
        {"gravity", {0, -9.81, 0}},
        {"solver", {{"type", "direct"}}},
        {"rods",
         {{{"shape", "straight"}, {"segments", 20}, {"length", 1.0}, {"radius", radius},
           {"young_modulus", 1e8}, {"origin", {0, bar_height, 0}}, {"direction", {1, 0, 0}},
           {"angle_deg", 0}, {"fixed", "both"}},
          {{"shape", "straight"}, {"segments", 16}, {"length", 0.8}, {"radius", radius},
           {"young_modulus", 1e8}, {"origin", {1, bar_height, 0}},
           {"direction", {-std::cos(20 * M_PI / 180), std::sin(20 * M_PI / 180), 0}},
           {"angle_deg", 0}, {"fixed", "none"}}}},
        {"connections",
         {{{"a", {{"rod", 0}, {"segment", "end"}}},
           {"b", {{"rod", 1}, {"segment", "start"}}},
           {"type", "elastic"},
           {"young_modulus", 1e3}}}}};
    if (contacts) {
      json["rod_contacts"] = {{"friction", 1.0}};
      json["solver"]["contact_projection"] = "coupled";
    }
    PreparedScene prepared;
    ASSERT_NO_FATAL_FAILURE(Prepare(json, "folded_rod", &prepared));
    const RodModel& model = prepared.model;
    ASSERT_EQ(model.AssemblyOf(0), model.AssemblyOf(1));
    RodState state = MakeInitialState(model);
    const int tip = model.num_segments() - 1;
    // The tip's lowest height over the second second (it lands within the first).
    double lowest = INFINITY;
    for (int step = 0; step < 200; ++step) {
      ASSERT_TRUE(prepared.stepper->Step(&state).converged)
          << (contacts ? "contacts, " : "") << "step " << step;
      if (step >= 100) lowest = std::min(lowest, state.positions[tip].y());
    }
    tip_heights.push_back(lowest);
  }
  // With contacts the tip stays above the bar's top surface plus its own radius; without them
  // it went through the bar.
  EXPECT_GT(tip_heights[0], bar_height + 2 * radius);
  EXPECT_LT(tip_heights[1], bar_height - 2 * radius);
  std::printf("folded rod: lowest tip over the second second %.3f m with contacts, %.3f m "
              "without\n", tip_heights[0], tip_heights[1]);
}

}  // namespace
}  // namespace rod
