// Rod assemblies (junctions between rods): a rod cut in two and joined by a junction with its own
// moduli is the same rod, a symmetric Y stays symmetric, the tree LDL^T agrees with CHOLMOD,
// rigid junctions hold their angle, "direct" picks the solver for the structure, and every
// iterative solver and warm start works on the new systems.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "rod/projection_system.h"
#include "rod/rod_kernels.h"
#include "rod/rod_simulator.h"
#include "rod/tree_ldlt_solver.h"
#include "warmstart/cholmod_solver.h"
#include "assembly_descriptions.h"

namespace rod {
namespace {

constexpr double kGravity = 9.81;  // m/s^2

struct Simulation {
  RodModel model;
  std::unique_ptr<RodSimulator> simulator;
  RodState state;
};

std::unique_ptr<Simulation> MakeSimulation(const std::vector<RodDescription>& rods,
                                           const std::vector<JunctionDescription>& junctions,
                                           const SimulatorOptions& options) {
  auto simulation = std::make_unique<Simulation>();
  SceneEffects effects;
  effects.gravity = Vector3(0, -kGravity, 0);
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, junctions, effects, &simulation->model, &error)) << error;
  simulation->simulator = RodSimulator::Create(simulation->model, options, &error);
  EXPECT_NE(simulation->simulator, nullptr) << error;
  simulation->state = MakeInitialState(simulation->model);
  return simulation;
}

SimulatorOptions Options(ProjectionSolverType type) {
  SimulatorOptions options;
  options.time_step_in_seconds = 0.02;
  options.solver.type = type;
  return options;
}

// A stem along +x fixed at its first segment, two equal branches from its end at +-angle in the
// x-z plane, gravity along -y: mirror symmetric about z = 0.
std::vector<RodDescription> SymmetricY(double angle_deg = 30.0) {
  const double angle = angle_deg * std::numbers::pi / 180.0;
  return {Straight(10, 1.0, Vector3::Zero(), Vector3::UnitX(), FixedEnds::kFirst),
          Straight(8, 0.8, Vector3(1, 0, 0), Vector3(std::cos(angle), 0, std::sin(angle)),
                   FixedEnds::kNone),
          Straight(8, 0.8, Vector3(1, 0, 0), Vector3(std::cos(angle), 0, -std::sin(angle)),
                   FixedEnds::kNone)};
}

std::vector<JunctionDescription> YJunctions(JunctionType type) {
  return {EndToStart(0, 1, type), EndToStart(0, 2, type)};
}

// A small tree: a stem with three branches, each with two twigs (10 rods, loop-free).
void SmallTree(std::vector<RodDescription>* rods, std::vector<JunctionDescription>* junctions) {
  rods->push_back(Straight(8, 1.0, Vector3::Zero(), Vector3::UnitY(), FixedEnds::kFirst));
  for (int b = 0; b < 3; ++b) {
    const double azimuth = 2.0 * std::numbers::pi * b / 3.0;
    const Vector3 direction(0.6 * std::cos(azimuth), 0.8, 0.6 * std::sin(azimuth));
    const int branch = static_cast<int>(rods->size());
    rods->push_back(Straight(6, 0.6, Vector3(0, 1, 0), direction, FixedEnds::kNone));
    junctions->push_back(EndToStart(0, branch, JunctionType::kElastic));
    const Vector3 tip = Vector3(0, 1, 0) + 0.6 * direction.normalized();
    for (int t = 0; t < 2; ++t) {
      const Vector3 twig = direction.normalized() + Vector3(t == 0 ? 0.4 : -0.4, 0, 0.3);
      rods->push_back(Straight(4, 0.3, tip, twig, FixedEnds::kNone));
      junctions->push_back(EndToStart(branch, static_cast<int>(rods->size()) - 1,
                                      JunctionType::kRigid));
    }
  }
}

// The angle in radians between the junction's relative rotation and its rest one.
double JunctionAngleError(const Joint& joint, const RodState& state) {
  const Quaternion relative = state.orientations[joint.a].conjugate() * state.orientations[joint.b];
  return joint.rest_relative_rotation.angularDistance(relative);
}

TEST(AssemblyTest, RodJoinedEndToEndByAnElasticJunctionIsTheSingleRod) {
  // A junction with the rod's own moduli between segment 11 of one rod and segment 0 of the next
  // is the same constraint as the single rod's joint 11 (same points, rest rotation, lbar,
  // compliances); only the row order of S differs, so the exact solves agree to round-off.
  const Vector3 direction(1, 0, 0);
  auto single = MakeSimulation({Straight(20, 2.0, Vector3::Zero(), direction, FixedEnds::kFirst)},
                               {}, Options(ProjectionSolverType::kDirect));
  JunctionDescription junction = EndToStart(0, 1, JunctionType::kElastic);
  junction.young_modulus = 1e5;  // the default rod's E; G defaults to E / 2.6 on both
  auto joined = MakeSimulation(
      {Straight(12, 1.2, Vector3::Zero(), direction, FixedEnds::kFirst),
       Straight(8, 0.8, Vector3(1.2, 0, 0), direction, FixedEnds::kNone)},
      {junction}, Options(ProjectionSolverType::kDirect));
  EXPECT_EQ(joined->simulator->SolverName(), "tree_ldlt");
  // Round-off of two exact solves of the same system in different row orders, amplified over
  // 100 steps of a soft rod (tip deflection about 0.2 m): far below any physical difference.
  constexpr double kTolerance = 1e-9;  // m
  for (int step = 0; step < 100; ++step) {
    ASSERT_TRUE(single->simulator->Step(&single->state).converged);
    ASSERT_TRUE(joined->simulator->Step(&joined->state).converged);
  }
  for (int s = 0; s < 20; ++s) {
    EXPECT_NEAR((single->state.positions[s] - joined->state.positions[s]).norm(), 0.0, kTolerance)
        << "segment " << s;
  }
  EXPECT_GT(std::abs(single->state.positions[19].y()), 0.05);  // it did bend
}

TEST(AssemblyTest, SymmetricYStaysSymmetricToRoundOff) {
  auto y = MakeSimulation(SymmetricY(), YJunctions(JunctionType::kRigid),
                          Options(ProjectionSolverType::kDirect));
  EXPECT_EQ(y->simulator->SolverName(), "tree_ldlt");
  // Round-off only: the two branches see the same arithmetic up to the order of the rows.
  constexpr double kTolerance = 1e-10;  // m
  double max_asymmetry = 0.0;
  for (int step = 0; step < 100; ++step) {
    ASSERT_TRUE(y->simulator->Step(&y->state).converged) << "step " << step;
    for (int i = 0; i < 8; ++i) {
      const Vector3& left = y->state.positions[10 + i];
      const Vector3& right = y->state.positions[18 + i];
      max_asymmetry = std::max(max_asymmetry, (left - Vector3(right.x(), right.y(), -right.z())).norm());
    }
    for (int i = 0; i < 10; ++i) {
      max_asymmetry = std::max(max_asymmetry, std::abs(y->state.positions[i].z()));
    }
  }
  EXPECT_LT(max_asymmetry, kTolerance);
  EXPECT_GT(-y->state.positions[17].y(), 0.05);  // the branches moved
}

TEST(AssemblyTest, TreeLdltAgreesWithCholmodEveryStep) {
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  SmallTree(&rods, &junctions);
  auto tree = MakeSimulation(rods, junctions, Options(ProjectionSolverType::kDirect));
  auto cholmod = MakeSimulation(rods, junctions, Options(ProjectionSolverType::kCholmod));
  ASSERT_EQ(tree->simulator->SolverName(), "tree_ldlt");
  // Two exact factorisations of the same SPD systems: they differ by round-off times the
  // condition number of S (about 1e7 here).
  constexpr double kRelativeTolerance = 1e-9;
  for (int step = 0; step < 30; ++step) {
    RodState from_cholmod = tree->state;
    tree->simulator->Step(&tree->state);
    cholmod->simulator->Step(&from_cholmod);
    const double difference = (tree->state.multipliers - from_cholmod.multipliers).norm();
    EXPECT_LE(difference, kRelativeTolerance * from_cholmod.multipliers.norm()) << "step " << step;
    double position_difference = 0.0;
    for (int s = 0; s < tree->model.num_segments(); ++s) {
      position_difference =
          std::max(position_difference, (tree->state.positions[s] - from_cholmod.positions[s]).norm());
    }
    EXPECT_LE(position_difference, 1e-9) << "step " << step;  // m, positions of about 1 m
  }
}

TEST(AssemblyTest, TreeLdltSolvesOneSystemLikeCholmod) {
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  SmallTree(&rods, &junctions);
  RodModel model;
  std::string error;
  ASSERT_TRUE(RodModel::Build(rods, junctions, SceneEffects(), &model, &error)) << error;
  // A bent state, so that the couplings are not those of the straight rest pose.
  RodState state = MakeInitialState(model);
  for (int s = 0; s < model.num_segments(); ++s) {
    ApplyRotation(Vector3(0.05 * std::sin(s), 0.03 * std::cos(2.0 * s), 0.02), &state.orientations[s]);
  }
  std::vector<Matrix6> ja(model.num_joints()), jb(model.num_joints()), w(model.num_segments());
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints()[j];
    EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                  state.positions[joint.b], state.orientations[joint.b], nullptr, &ja[j], &jb[j]);
  }
  for (int s = 0; s < model.num_segments(); ++s) {
    w[s] = InverseMassMatrix(model.segments()[s], state.orientations[s]);
  }
  ProjectionSystem system;
  system.Initialize(model, OperatorForm::kAssembled);
  system.Assemble(ja, jb, w, 0.02);
  ASSERT_FALSE(system.IsBlockTridiagonal());
  ASSERT_TRUE(TreeLdltSolver::IsLoopFree(system));
  const warmstart::Vector rhs = warmstart::Vector::LinSpaced(system.rows(), -1.0, 2.0);
  warmstart::StoppingCriteria criteria;
  criteria.relative_tolerance = 1e-12;
  TreeLdltSolver tree;
  warmstart::CholmodSolver cholmod;
  warmstart::Vector x_tree = warmstart::Vector::Zero(rhs.size());
  warmstart::Vector x_cholmod = x_tree;
  const warmstart::SolveSummary tree_summary = tree.Solve(system, rhs, criteria, &x_tree);
  const warmstart::SolveSummary cholmod_summary = cholmod.Solve(system, rhs, criteria, &x_cholmod);
  EXPECT_TRUE(tree_summary.IsConverged()) << tree_summary.message;
  EXPECT_TRUE(cholmod_summary.IsConverged()) << cholmod_summary.message;
  EXPECT_LE((x_tree - x_cholmod).norm(), 1e-9 * x_cholmod.norm());
  // The ordering is computed once per structure.
  tree.Solve(system, rhs, criteria, &x_tree);
  EXPECT_EQ(tree.num_symbolic_analyses(), 1);
}

TEST(AssemblyTest, LoopsAreNotLoopFreeAndDirectPicksTheBlockCholesky) {
  // A square of four rods joined at its corners: one loop.
  std::vector<RodDescription> rods = {
      Straight(4, 1.0, Vector3(0, 0, 0), Vector3::UnitX(), FixedEnds::kFirst),
      Straight(4, 1.0, Vector3(1, 0, 0), Vector3::UnitZ(), FixedEnds::kNone),
      Straight(4, 1.0, Vector3(1, 0, 1), -Vector3::UnitX(), FixedEnds::kNone),
      Straight(4, 1.0, Vector3(0, 0, 1), -Vector3::UnitZ(), FixedEnds::kNone)};
  std::vector<JunctionDescription> junctions = {
      EndToStart(0, 1, JunctionType::kElastic), EndToStart(1, 2, JunctionType::kElastic),
      EndToStart(2, 3, JunctionType::kElastic)};
  JunctionDescription closing = EndToStart(3, 0, JunctionType::kElastic);
  closing.b.segment = 1;  // segment 0 is fixed; close the loop on segment 1's start
  junctions.push_back(closing);
  auto square = MakeSimulation(rods, junctions, Options(ProjectionSolverType::kDirect));
  EXPECT_EQ(square->simulator->SolverName(), "block_cholesky");
  for (int step = 0; step < 20; ++step) {
    ASSERT_TRUE(square->simulator->Step(&square->state).converged) << "step " << step;
  }
  // The tree solver refuses the loop instead of factorising it with fill.
  const ProjectionSystem* system = square->simulator->system();
  ASSERT_NE(system, nullptr);
  EXPECT_FALSE(TreeLdltSolver::IsLoopFree(*system));
  TreeLdltSolver tree;
  warmstart::Vector x = warmstart::Vector::Zero(system->rows());
  const warmstart::SolveSummary refused =
      tree.Solve(*system, warmstart::Vector::Ones(system->rows()), warmstart::StoppingCriteria(), &x);
  EXPECT_EQ(refused.termination_type, warmstart::TerminationType::kInvalidInput) << refused.message;
  // The fill and the factorisations are reported; the structure is analysed once.
  FactorizationStatistics statistics;
  ASSERT_TRUE(square->simulator->Factorization(&statistics));
  EXPECT_EQ(statistics.num_symbolic_analyses, 1);
  EXPECT_GE(statistics.num_numeric_factorizations, 20);
  EXPECT_GE(statistics.factor_nonzeros, 6.0 * 6.0 * square->model.num_joints() / 2);
  EXPECT_GT(statistics.factorization_seconds, 0.0);
  // The tree solver reports none (it is not a sparse factorisation).
  std::vector<RodDescription> rods_y = SymmetricY();
  auto y = MakeSimulation(rods_y, YJunctions(JunctionType::kRigid),
                          Options(ProjectionSolverType::kDirect));
  y->simulator->Step(&y->state);
  EXPECT_FALSE(y->simulator->Factorization(&statistics));
}

TEST(AssemblyTest, RigidJunctionAnglesHoldOverAThousandSteps) {
  auto y = MakeSimulation(SymmetricY(45.0), YJunctions(JunctionType::kRigid),
                          Options(ProjectionSolverType::kDirect));
  // A converged step has every scaled bend-twist row below solver.constraint_tolerance: per row
  // lbar |C_bt| = 2 |Im(rq) - Im(rq_0)| <= 1e-5, and the angle between rq and rq_0 is 2 |Im| of
  // their difference rotation to first order, so over the three rows at most sqrt(3) 1e-5.
  const double tolerance = y->simulator->options().solver.outer.violation_tolerance;
  ASSERT_GT(tolerance, 0.0);
  double max_angle = 0.0;
  for (int step = 0; step < 1000; ++step) {
    ASSERT_TRUE(y->simulator->Step(&y->state).converged) << "step " << step;
    for (const Joint& joint : y->model.joints()) {
      if (joint.junction >= 0) max_angle = std::max(max_angle, JunctionAngleError(joint, y->state));
    }
  }
  EXPECT_LE(max_angle, std::sqrt(3.0) * tolerance);
  EXPECT_GT(max_angle, 0.0);  // measured, not trivially zero
  EXPECT_EQ(y->model.num_junction_joints(), 2);
}

TEST(AssemblyTest, IterativeSolversAndEveryWarmStartMatchTheDirectTree) {
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  SmallTree(&rods, &junctions);
  auto reference = MakeSimulation(rods, junctions, Options(ProjectionSolverType::kDirect));
  for (int step = 0; step < 10; ++step) reference->simulator->Step(&reference->state);
  struct Case {
    ProjectionSolverType type;
    warmstart::WarmStartType warm_start;
    warmstart::PreconditionerType preconditioner = warmstart::PreconditionerType::kJacobi;
  };
  std::vector<Case> cases;
  for (warmstart::WarmStartType warm_start : warmstart::AllWarmStartTypes()) {
    cases.push_back({ProjectionSolverType::kConjugateGradient, warm_start});
    cases.push_back({ProjectionSolverType::kGaussSeidel, warm_start});
  }
  for (warmstart::PreconditionerType preconditioner :
       {warmstart::PreconditionerType::kBlockJacobi,
        warmstart::PreconditionerType::kIncompleteCholesky}) {
    cases.push_back({ProjectionSolverType::kConjugateGradient, warmstart::WarmStartType::kPrevious,
                     preconditioner});
  }
  for (const Case& c : cases) {
    SimulatorOptions options = Options(c.type);
    options.warm_start.type = c.warm_start;
    options.solver.preconditioner = c.preconditioner;
    options.solver.outer.max_num_outer_iterations = 200;
    auto simulation = MakeSimulation(rods, junctions, options);
    for (int step = 0; step < 10; ++step) {
      const StepSummary summary = simulation->simulator->Step(&simulation->state);
      ASSERT_TRUE(summary.finite);

    }
    double difference = 0.0;
    for (int s = 0; s < simulation->model.num_segments(); ++s) {
      difference = std::max(difference,
                            (simulation->state.positions[s] - reference->state.positions[s]).norm());
    }
    // Each step stops at the constraint tolerance (1e-5, scaled), not at the exact solution:
    // 10 steps of differences of that size stay well below a millimetre.
    EXPECT_LT(difference, 1e-3) << simulation->simulator->SolverName() << " with "
                                << warmstart::WarmStartTypeToString(c.warm_start);
  }
}

TEST(AssemblyTest, NonlinearGaussSeidelProjectsJunctions) {
  // Classic XPBD sweeps over the joints, junctions included: one step from rest converges to the
  // constraint tolerance and lands on the direct step's result. (Rigid junctions in the larger
  // tree make the sweeps converge too slowly for a short test: 2.4e-5 after 1000 sweeps.)
  const std::vector<RodDescription> rods = SymmetricY();
  const std::vector<JunctionDescription> junctions = YJunctions(JunctionType::kElastic);
  auto reference = MakeSimulation(rods, junctions, Options(ProjectionSolverType::kDirect));
  SimulatorOptions options = Options(ProjectionSolverType::kXpbdGaussSeidel);
  options.solver.outer.max_num_outer_iterations = 1000;
  auto xpbd = MakeSimulation(rods, junctions, options);
  ASSERT_TRUE(reference->simulator->Step(&reference->state).converged);
  const StepSummary summary = xpbd->simulator->Step(&xpbd->state);
  ASSERT_TRUE(summary.converged) << summary.violation;
  double difference = 0.0;
  for (int s = 0; s < xpbd->model.num_segments(); ++s) {
    difference = std::max(difference, (xpbd->state.positions[s] - reference->state.positions[s]).norm());
  }
  // Both stop at the scaled violation 1e-5 (stretch rows: 1e-5 of a segment length, 1 mm here
  // at most, in practice far less).
  EXPECT_LT(difference, 1e-4);
}

TEST(AssemblyTest, JunctionsAreValidatedWithTheKeyNamed) {
  const std::vector<RodDescription> rods = SymmetricY();
  RodModel model;
  std::string error;
  JunctionDescription bad_rod = EndToStart(0, 5, JunctionType::kRigid);
  EXPECT_FALSE(RodModel::Build(rods, {bad_rod}, SceneEffects(), &model, &error));
  EXPECT_NE(error.find("connections[0].b.rod"), std::string::npos) << error;
  JunctionDescription bad_segment = EndToStart(0, 1, JunctionType::kRigid);
  bad_segment.a.segment = 10;
  EXPECT_FALSE(RodModel::Build(rods, {bad_segment}, SceneEffects(), &model, &error));
  EXPECT_NE(error.find("connections[0].a.segment"), std::string::npos) << error;
  JunctionDescription same = EndToStart(1, 1, JunctionType::kRigid);
  same.b.segment = 7;  // segment -1 of the 8-segment rod 1, the one side a names
  EXPECT_FALSE(RodModel::Build(rods, {EndToStart(0, 1, JunctionType::kRigid), same},
                               SceneEffects(), &model, &error));
  EXPECT_NE(error.find("connections[1].b.segment"), std::string::npos) << error;
  JunctionDescription soft = EndToStart(0, 1, JunctionType::kElastic);
  soft.young_modulus = -1;
  EXPECT_FALSE(RodModel::Build(rods, {soft}, SceneEffects(), &model, &error));
  EXPECT_NE(error.find("connections[0].young_modulus"), std::string::npos) << error;
  EXPECT_EQ(model.num_segments(), 0);  // untouched
}

}  // namespace
}  // namespace rod
