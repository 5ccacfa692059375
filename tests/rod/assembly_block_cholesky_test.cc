// The generic block Cholesky (warmstart::BlockCholeskySolver) on the rod's projection systems: it
// equals CHOLMOD on a net (loops, fill), a chain and a tree, system by system and step by step,
// and keeps its symbolic analysis while the structure repeats.
#include <gtest/gtest.h>

#include <algorithm>

#include "rod/assembly_generators.h"
#include "rod/projection_system.h"
#include "rod/rod_simulator.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "assembly_descriptions.h"

namespace rod {
namespace {

// Two exact factorisations of the same SPD systems differ by round-off times the condition
// number of S (about 1e7 on these structures).
constexpr double kRelativeAgreement = 1e-9;

struct Structure {
  std::string name;
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
};

Structure Net9x9() {
  NetOptions options;  // 9 x 9 rods, corners pinned, the shipped nets' elastic stretch
  options.rows = options.columns = 9;
  options.stretch_compliance = 1e-4;
  Structure net{"net 9x9", {}, {}};
  GenerateNet(options, &net.rods, &net.junctions);
  return net;
}

Structure Chain() {
  return {"chain", {Straight(30, 1.5, Vector3::Zero(), Vector3::UnitX(), FixedEnds::kFirst)}, {}};
}

Structure Tree() {
  TreeOptions options;
  options.depth = 3;
  options.segments = 6;
  Structure tree{"tree", {}, {}};
  GenerateTree(options, &tree.rods, &tree.junctions);
  return tree;
}

RodModel Build(const Structure& structure) {
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(structure.rods, structure.junctions, effects, &model, &error))
      << error;
  return model;
}

SimulatorOptions Options(ProjectionSolverType type) {
  SimulatorOptions options;
  options.time_step_in_seconds = 0.02;
  options.solver.type = type;
  return options;
}

TEST(AssemblyBlockCholeskyTest, EqualsCholmodOnTheSystemsOfANetAChainAndATree) {
  for (const Structure& structure : {Net9x9(), Chain(), Tree()}) {
    SCOPED_TRACE(structure.name);
    const RodModel model = Build(structure);
    std::string error;
    auto simulator = RodSimulator::Create(model, Options(ProjectionSolverType::kCholmod), &error);
    ASSERT_NE(simulator, nullptr) << error;
    RodState state = MakeInitialState(model);
    warmstart::BlockCholeskySolver block;
    warmstart::CholmodSolver cholmod;
    // The residual test at 1e-10 relative, what the net's round-off allows (about 1.5e-11
    // relative after refinement); the agreement of the solutions is the test here.
    warmstart::StoppingCriteria criteria;
    criteria.relative_tolerance = 1e-10;
    // The system of the last outer iteration of each of three steps (a moving, bent state):
    // the same pattern with new values, so one analysis and three factorisations.
    for (int step = 0; step < 3; ++step) {
      ASSERT_TRUE(simulator->Step(&state).converged) << "step " << step;
      const ProjectionSystem* system = simulator->system();
      ASSERT_NE(system, nullptr);
      const warmstart::Vector rhs = warmstart::Vector::LinSpaced(system->rows(), -1.0, 2.0);
      warmstart::Vector x_block, x_cholmod;
      const warmstart::SolveSummary block_summary = block.Solve(*system, rhs, criteria, &x_block);
      ASSERT_TRUE(block_summary.IsConverged()) << block_summary.BriefReport();
      ASSERT_TRUE(cholmod.Solve(*system, rhs, criteria, &x_cholmod).IsConverged());
      EXPECT_LE((x_block - x_cholmod).norm(), kRelativeAgreement * x_cholmod.norm())
          << "step " << step;
    }
    EXPECT_EQ(block.factorization()->num_symbolic_analyses, 1);
    EXPECT_EQ(block.factorization()->num_numeric_factorizations, 3);
    // The blocks represent at least the scalar factor's entries (both orderings are AMD's,
    // of the block graph and of the scalar graph, and find about the same fill).
    EXPECT_GT(block.factorization()->factor_nonzeros, 0.5 * cholmod.factorization()->factor_nonzeros);
    EXPECT_LT(block.factorization()->factor_nonzeros, 2.0 * cholmod.factorization()->factor_nonzeros);
  }
}

TEST(AssemblyBlockCholeskyTest, ANetStepsLikeCholmodEveryStep) {
  const Structure net = Net9x9();
  const RodModel model = Build(net);
  std::string error;
  auto direct = RodSimulator::Create(model, Options(ProjectionSolverType::kDirect), &error);
  auto cholmod = RodSimulator::Create(model, Options(ProjectionSolverType::kCholmod), &error);
  ASSERT_NE(direct, nullptr) << error;
  EXPECT_EQ(direct->SolverName(), "block_cholesky");
  RodState state = MakeInitialState(model);
  for (int step = 0; step < 10; ++step) {
    RodState from_cholmod = state;
    ASSERT_TRUE(direct->Step(&state).converged) << "step " << step;
    ASSERT_TRUE(cholmod->Step(&from_cholmod).converged) << "step " << step;
    EXPECT_LE((state.multipliers - from_cholmod.multipliers).norm(),
              kRelativeAgreement * from_cholmod.multipliers.norm())
        << "step " << step;
    double position_difference = 0.0;
    for (int s = 0; s < model.num_segments(); ++s) {
      position_difference =
          std::max(position_difference, (state.positions[s] - from_cholmod.positions[s]).norm());
    }
    EXPECT_LE(position_difference, 1e-9) << "step " << step;  // m, a net of 0.8 m
  }
  // The run summary's factorisation statistics come from the block solver: one analysis for
  // the whole run, one factorisation per outer iteration.
  FactorizationStatistics statistics;
  ASSERT_TRUE(direct->Factorization(&statistics));
  EXPECT_EQ(statistics.num_symbolic_analyses, 1);
  EXPECT_GE(statistics.num_numeric_factorizations, 10);
  EXPECT_GT(statistics.factor_nonzeros, 0.0);
}

TEST(AssemblyBlockCholeskyTest, ANetOnTheGroundWithCoupledContactsStepsLikeCholmod) {
  // A 6 x 6 net 2 cm above the ground, its corners pinned, sags onto it within a few steps; with
  // coupled contacts each touching segment adds contact rows (blocks of fewer than 6 rows) to S,
  // and direct's dispatch sends those systems to the block Cholesky.
  nlohmann::json json = {
      {"time_step", 0.02},
      {"gravity", {0, -9.81, 0}},
      {"solver", {{"type", "direct"}, {"contact_projection", "coupled"}}},
      {"net", {{"rows", 6}, {"columns", 6}, {"spacing", 0.1}, {"segments_per_cell", 4},
               {"radius", 0.01}, {"stretch_compliance", 1e-4}, {"origin", {0, 0.02, 0}},
               {"pinned", "corners"}}},
      {"ground", {{"height", 0}, {"normal", {0, 1, 0}}, {"friction", 0.2}}}};
  Scene direct_scene, cholmod_scene;
  std::string error;
  ASSERT_TRUE(ParseScene(json, "net on the ground", &direct_scene, &error)) << error;
  json["solver"]["type"] = "cholmod";
  ASSERT_TRUE(ParseScene(json, "net on the ground", &cholmod_scene, &error)) << error;
  RodModel model;
  ASSERT_TRUE(BuildSceneModel(direct_scene, &model, &error)) << error;
  auto direct = CreateStepper(direct_scene, model, StepperExtras(), &error);
  auto cholmod = CreateStepper(cholmod_scene, model, StepperExtras(), &error);
  ASSERT_NE(direct, nullptr) << error;
  ASSERT_NE(cholmod, nullptr) << error;
  // The net's loops rule out the tree solver whatever the contacts, so direct names the block
  // Cholesky alone.
  EXPECT_EQ(direct->SolverName(), "block_cholesky");
  RodState state = MakeInitialState(model);
  int steps_with_contact_rows = 0;
  for (int step = 0; step < 8; ++step) {
    RodState from_cholmod = state;
    ASSERT_TRUE(direct->Step(&state).finite) << "step " << step;
    ASSERT_TRUE(cholmod->Step(&from_cholmod).finite) << "step " << step;
    if (direct->xpbd()->system()->rows() > 6 * model.num_joints()) ++steps_with_contact_rows;
    EXPECT_LE((state.multipliers - from_cholmod.multipliers).norm(),
              kRelativeAgreement * from_cholmod.multipliers.norm())
        << "step " << step;
    double position_difference = 0.0;
    for (int s = 0; s < model.num_segments(); ++s) {
      position_difference =
          std::max(position_difference, (state.positions[s] - from_cholmod.positions[s]).norm());
    }
    EXPECT_LE(position_difference, 1e-9) << "step " << step;  // m
  }
  EXPECT_GE(steps_with_contact_rows, 6);  // 7 measured: all but the first
}

}  // namespace
}  // namespace rod
