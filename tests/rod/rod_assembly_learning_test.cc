// Tests of the learned warm start on rod assemblies: the projection matrix a tree's sample keeps
// (bands plus the junctions' couplings) applies as the simulator's own S, a data set of trees
// (CG-driven, exact targets from tree LDL^T) survives its file round trip, and the shipped tree
// model (models/tree.json) drives a short held-out tree replay (see the last test for what it is
// and is not asserted to do).
#include "rod/rod_dataset.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "rod/assembly_generators.h"
#include "rod/projection_system.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/rod_simulator.h"
#include "warmstart/classical_warm_starts.h"

namespace rod {
namespace {

// A small tree whose junctions couple blocks that are not consecutive in joint order.
TreeOptions SmallTree() {
  TreeOptions tree;
  tree.depth = 2;
  tree.branching = 3;
  tree.segments = 4;
  tree.young_modulus = 1e6;
  return tree;
}

// Keeps S's blocks of the first solve it observes and checks them against S on random vectors.
class SystemCheck final : public warmstart::WarmStart {
 public:
  std::string Name() const override { return "system_check"; }
  SystemBlocks blocks;
  double max_relative_difference = -1;
  int num_rows = 0;

 protected:
  void DoPredictGuess(const warmstart::LinearOperator&, const warmstart::Vector&,
                      warmstart::Vector*) override {}
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector&,
                         const warmstart::Vector&) override {
    const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
    if (system == nullptr || max_relative_difference >= 0) return;
    RecordSystemBlocks(*system, &blocks);
    num_rows = op.rows();
    std::mt19937 random(3);
    std::normal_distribution<double> normal;
    max_relative_difference = 0;
    for (int trial = 0; trial < 3; ++trial) {
      warmstart::Vector x(op.rows()), expected(op.rows()), actual(op.rows());
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = normal(random);
      op.Apply(x, expected);
      blocks.Apply(x, actual);
      max_relative_difference =
          std::max(max_relative_difference, (actual - expected).norm() / expected.norm());
    }
  }
};

// Rounding of a sum of a few 6x6 products in another order than the operator's.
constexpr double kApplyRounding = 1e-13;

TEST(RodAssemblyLearningTest, RecordedBlocksOfATreeApplyAsItsProjectionSystem) {
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  GenerateTree(SmallTree(), &rods, &junctions);
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  ASSERT_TRUE(RodModel::Build(rods, junctions, effects, &model, &error)) << error;
  SimulatorOptions options;
  options.solver.outer = FixedOuterIterations(2);
  auto simulator = RodSimulator::Create(model, options, &error);
  ASSERT_NE(simulator, nullptr) << error;
  SystemCheck check;
  simulator->set_warm_start(&check);
  RodState state = MakeInitialState(model);
  ASSERT_TRUE(simulator->Step(&state).finite);
  ASSERT_EQ(check.num_rows, 6 * model.num_joints());
  // The junctions to the three children of the stem couple blocks far apart in joint order.
  EXPECT_FALSE(check.blocks.couplings.empty());
  EXPECT_EQ(check.blocks.couplings.size(), check.blocks.coupling_pairs.size());
  EXPECT_LT(check.max_relative_difference, kApplyRounding);
}

TEST(RodAssemblyLearningTest, TreeDataSetKeepsItsCouplingsThroughTheFile) {
  DatasetOptions options;
  options.num_trajectories = 2;
  options.num_steps = 3;
  options.num_threads = 1;
  options.encoding = RodEncoding::ProjectionCorrection();
  options.record_system_blocks = true;
  options.cg_tolerances = {1e-3};  // exact targets from tree LDL^T, states from loose CG
  options.assembly_name = "test_tree";
  options.assembly_ranges = "SmallTree()";
  options.assembly_sampler = [](std::mt19937&, std::vector<RodDescription>* rods,
                                std::vector<JunctionDescription>* junctions, std::string*) {
    GenerateTree(SmallTree(), rods, junctions);
    return true;
  };
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  ASSERT_EQ(dataset.samples.size(), 6u);  // no sample dropped: every target had its exact solve
  ASSERT_EQ(dataset.systems.size(), 6u);
  EXPECT_EQ(dataset.metadata["scenario"], "test_tree");
  EXPECT_FALSE(dataset.systems[0].couplings.empty());
  const std::string path = ::testing::TempDir() + "/rod_assembly_dataset.bin";
  ASSERT_TRUE(SaveDataset(path, dataset, &error)) << error;
  RodDataset loaded;
  ASSERT_TRUE(LoadDataset(path, &loaded, &error)) << error;
  EXPECT_EQ(loaded.metadata["system_couplings"], true);
  ASSERT_EQ(loaded.systems.size(), dataset.systems.size());
  for (size_t k = 0; k < dataset.systems.size(); ++k) {
    EXPECT_EQ(loaded.systems[k].diagonal, dataset.systems[k].diagonal);
    EXPECT_EQ(loaded.systems[k].upper, dataset.systems[k].upper);
    EXPECT_EQ(loaded.systems[k].coupling_pairs, dataset.systems[k].coupling_pairs);
    EXPECT_EQ(loaded.systems[k].couplings, dataset.systems[k].couplings);
  }
  // The energy loss accepts the set: the base guess's own error is the reference, so a zero
  // correction scores exactly 1 relative to it.
  auto loss = RodEnergyLoss::Create(loaded, nullptr, 0.0, &error, /*relative_to_base=*/true);
  ASSERT_NE(loss, nullptr) << error;
  gnn::GraphValues zero;
  zero.node = Eigen::MatrixXd::Zero(6, loaded.samples[2].graph.num_nodes());
  zero.edge = Eigen::MatrixXd::Zero(6, loaded.samples[2].graph.num_edges());
  gnn::LossContext context;
  context.sample_index = 2;
  EXPECT_NEAR(loss->Evaluate(zero, loaded.samples[2].targets, context, nullptr), 1.0, 1e-12);
  std::remove(path.c_str());
}

std::string SourceDir() {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

// A tree with keys inside the training ranges (apps/rodsim/assembly_samples.h) that no
// training draw has exactly (they are continuous draws): 15 rods of 8 segments, 120 segments.
RodModel HeldOutTree() {
  TreeOptions tree;
  tree.depth = 3;
  tree.branching = 2;
  tree.branch_angle_deg = 40;
  tree.length = 1.0;
  tree.radius = 0.05;
  tree.length_ratio = 0.75;
  tree.radius_ratio = 0.7;
  tree.young_modulus = 3e6;
  tree.segments = 8;
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  GenerateTree(tree, &rods, &junctions);
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, junctions, effects, &model, &error)) << error;
  return model;
}

struct Replay {
  int iterations = 0;
  int unconverged = 0;
  bool finite = true;
};

// kSteps steps of Jacobi-CG at rtol 1e-6 (per_step), 4 outer iterations: the evaluation's setting.
constexpr int kReplaySteps = 10;
Replay RunReplay(const RodModel& model, warmstart::WarmStart* warm_start) {
  SimulatorOptions options;
  options.solver.type = ProjectionSolverType::kConjugateGradient;
  options.solver.preconditioner = warmstart::PreconditionerType::kJacobi;
  options.solver.inner.relative_tolerance = 1e-6;
  options.solver.inner.max_num_iterations = 10000;
  options.solver.outer = FixedOuterIterations(4);
  std::string error;
  auto simulator = RodSimulator::Create(model, options, &error);
  EXPECT_NE(simulator, nullptr) << error;
  Replay replay;
  if (simulator == nullptr) return replay;
  simulator->set_warm_start(warm_start);
  RodState state = MakeInitialState(model);
  for (int step = 0; step < kReplaySteps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    replay.iterations += summary.num_inner_iterations;
    replay.unconverged += summary.num_unconverged_solves;
    replay.finite = replay.finite && summary.finite;
  }
  return replay;
}

TEST(RodAssemblyLearningTest, ShippedTreeModelLoadsAndGivesSafeguardedGuessesOnAHeldOutTree) {
  std::string error;
  const RodNetwork network = LoadRodNetwork(SourceDir() + "/models/tree.json", &error);
  ASSERT_NE(network.network, nullptr) << error;
  EXPECT_EQ(network.encoding, RodEncoding::ProjectionCorrection());
  const RodModel model = HeldOutTree();
  warmstart::ClassicalWarmStartOptions later;
  later.type = warmstart::WarmStartType::kProjection;
  auto learned = MakeLearnedWarmStart(network, {}, later, 4, nullptr, &error);
  ASSERT_NE(learned, nullptr) << error;
  const Replay with_model = RunReplay(model, learned.get());
  warmstart::ClassicalWarmStartOptions zero_options;
  auto zero = warmstart::CreateOuterIterationWarmStart(zero_options, 4, &error);
  ASSERT_NE(zero, nullptr) << error;
  const Replay with_zero = RunReplay(model, zero.get());
  const auto& slot = dynamic_cast<const RodLearnedWarmStart&>(learned->slot(0));
  ASSERT_TRUE(with_model.finite);
  EXPECT_EQ(with_model.unconverged, 0);
  EXPECT_EQ(slot.statistics().num_inferences, kReplaySteps);  // every step's first iteration
  EXPECT_EQ(slot.statistics().num_encoding_failures, 0) << slot.statistics().last_error;
  EXPECT_EQ(slot.num_rejected_guesses(), 0);  // finite and of the right size, every step
  EXPECT_TRUE(slot.last_outputs().edge.allFinite());
  warmstart::ClassicalWarmStartOptions projection_options;
  projection_options.type = warmstart::WarmStartType::kProjection;
  auto projection = warmstart::CreateOuterIterationWarmStart(projection_options, 4, &error);
  ASSERT_NE(projection, nullptr) << error;
  const Replay with_projection = RunReplay(model, projection.get());
  std::printf("held-out tree, %d steps: learned %d, projection(4) %d, zero %d CG iterations\n",
              kReplaySteps, with_model.iterations, with_projection.iterations,
              with_zero.iterations);
  // Measured: learned 2945, zero 3504 (0.84x). The bound 0.9x leaves 6% for rounding changes
  // (other compilers, -march). It is the projection base (and projection(4) in the later outer
  // iterations) that saves them: the network's correction is nearly zero (projection(4) alone
  // took 2942, printed above; docs/learned_warm_start.md, "Rod assemblies"), so this asserts
  // that the shipped model keeps that gain, not that the network adds one.
  constexpr double kMaxRatioToZero = 0.9;
  EXPECT_LT(with_model.iterations, kMaxRatioToZero * with_zero.iterations);
}

}  // namespace
}  // namespace rod
