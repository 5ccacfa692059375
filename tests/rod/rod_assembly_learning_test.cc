// Tests of the learned warm start on rod assemblies: the projection matrix a tree's sample keeps
// (bands plus the junctions' couplings) applies as the simulator's own S, a data set of trees
// (CG-driven, exact targets from tree LDL^T) survives its file round trip, rodsim's net sampler
// (apps/rodsim/assembly_samples.h) draws valid nets inside its ranges, reproducibly, and refuses
// bad ranges by key, a net data set gets exact targets through its loops, and the shipped tree
// and net models (models/tree.json, models/net.json) drive short held-out replays (see those
// tests for what they are and are not asserted to do).
#include "rod/rod_dataset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "held_out_net.h"
#include "assembly_samples.h"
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

// Enough draws that every integer value and both pinnings occur (8..8 values per key).
constexpr int kNumDraws = 200;

TEST(RodAssemblyLearningTest, NetSamplerDrawsValidNetsInsideItsRanges) {
  const rodsim::NetRanges ranges;
  std::string error;
  ASSERT_TRUE(ranges.IsValid(&error)) << error;
  std::mt19937 random(11);
  int num_corners = 0, num_edges = 0, min_segments = 1 << 30, max_segments = 0;
  for (int draw = 0; draw < kNumDraws; ++draw) {
    const NetOptions net = rodsim::SampleNet(ranges, random);
    ASSERT_TRUE(net.IsValid(&error)) << error;
    EXPECT_GE(net.rows, ranges.min_rows);
    EXPECT_LE(net.rows, ranges.max_rows);
    EXPECT_GE(net.columns, ranges.min_columns);
    EXPECT_LE(net.columns, ranges.max_columns);
    EXPECT_GE(net.spacing, ranges.min_spacing);
    EXPECT_LE(net.spacing, ranges.max_spacing);
    EXPECT_GE(net.segments_per_cell, ranges.min_segments_per_cell);
    EXPECT_LE(net.segments_per_cell, ranges.max_segments_per_cell);
    EXPECT_GE(net.radius, ranges.min_radius);
    EXPECT_LE(net.radius, ranges.max_radius);
    EXPECT_GE(std::log10(net.young_modulus), ranges.min_log10_young_modulus - 1e-12);
    EXPECT_LE(std::log10(net.young_modulus), ranges.max_log10_young_modulus + 1e-12);
    EXPECT_GT(net.stretch_compliance, 0.0);
    EXPECT_EQ(net.junction, JunctionType::kElastic);
    ASSERT_TRUE(net.pinned == NetPinning::kCorners || net.pinned == NetPinning::kEdges);
    (net.pinned == NetPinning::kCorners ? num_corners : num_edges) += 1;
    std::vector<RodDescription> rods;
    std::vector<JunctionDescription> junctions;
    GenerateNet(net, &rods, &junctions);
    ASSERT_EQ(rods.size(), static_cast<size_t>(net.rows + net.columns));
    ASSERT_EQ(junctions.size(), static_cast<size_t>(net.rows * net.columns));
    int segments = 0;
    for (const RodDescription& rod : rods) segments += rod.num_segments;
    min_segments = std::min(min_segments, segments);
    max_segments = std::max(max_segments, segments);
  }
  // The header's size bound: k (2 rows columns - rows - columns) segments, 48..448.
  EXPECT_GE(min_segments, 48);
  EXPECT_LE(max_segments, 448);
  EXPECT_GT(num_corners, 0);
  EXPECT_GT(num_edges, 0);
  // The sampler's draws build models with junction joints (a junction between two pinned
  // segments constrains nothing and has no joint, hence at most one per crossing).
  const rod::AssemblySampler sampler = rodsim::NetSampler(ranges);
  for (int draw = 0; draw < 3; ++draw) {
    std::vector<RodDescription> rods;
    std::vector<JunctionDescription> junctions;
    ASSERT_TRUE(sampler(random, &rods, &junctions, &error)) << error;
    RodModel model;
    ASSERT_TRUE(RodModel::Build(rods, junctions, SceneEffects(), &model, &error)) << error;
    EXPECT_GT(model.num_junction_joints(), 0);
    EXPECT_LE(model.num_junction_joints(), static_cast<int>(junctions.size()));
  }
}

// Every key that reaches the rods, compared exactly.
bool SameRods(const std::vector<RodDescription>& a, const std::vector<RodDescription>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].num_segments != b[i].num_segments || a[i].length != b[i].length ||
        a[i].radius != b[i].radius || a[i].young_modulus != b[i].young_modulus ||
        a[i].stretch_compliance != b[i].stretch_compliance || a[i].fixed != b[i].fixed ||
        a[i].origin != b[i].origin || a[i].direction != b[i].direction) {
      return false;
    }
  }
  return true;
}

TEST(RodAssemblyLearningTest, NetSamplerIsDeterministicForASeed) {
  const rod::AssemblySampler sampler = rodsim::NetSampler();
  auto draw = [&](uint32_t seed, std::vector<RodDescription>* rods) {
    std::seed_seq seeds{seed, 0u, 5u};  // as rod::GenerateDataset seeds trajectory 5
    std::mt19937 random(seeds);
    std::vector<JunctionDescription> junctions;
    std::string error;
    EXPECT_TRUE(sampler(random, rods, &junctions, &error)) << error;
  };
  std::vector<RodDescription> first, again, other;
  draw(1, &first);
  draw(1, &again);
  draw(2, &other);
  EXPECT_TRUE(SameRods(first, again));
  EXPECT_FALSE(SameRods(first, other));  // continuous draws: another seed, another net
}

template <typename Ranges>
struct BadRanges {
  const char* what;
  std::function<void(Ranges*)> change;
  std::vector<std::string> expected;  // substrings of the message
};

// Each case's ranges are refused with a message that starts with `prefix` and names the key,
// and the sampler made from them refuses them the same way and draws nothing.
template <typename Ranges>
void ExpectRefused(const std::vector<BadRanges<Ranges>>& cases, const std::string& prefix,
                   rod::AssemblySampler (*make_sampler)(const Ranges&)) {
  for (const BadRanges<Ranges>& c : cases) {
    SCOPED_TRACE(c.what);
    Ranges ranges;
    c.change(&ranges);
    std::string error;
    EXPECT_FALSE(ranges.IsValid(&error));
    EXPECT_EQ(error.rfind(prefix, 0), 0u) << error;
    for (const std::string& part : c.expected) EXPECT_NE(error.find(part), std::string::npos) << error;
    std::vector<RodDescription> rods(1);
    std::vector<JunctionDescription> junctions;
    std::mt19937 random(1);
    std::string sampler_error;
    EXPECT_FALSE(make_sampler(ranges)(random, &rods, &junctions, &sampler_error));
    EXPECT_EQ(sampler_error, error);
    EXPECT_EQ(rods.size(), 1u);
    EXPECT_TRUE(junctions.empty());
  }
}

TEST(RodAssemblyLearningTest, BadNetRangesAreRefusedWithAMessageNamingTheKey) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  using R = rodsim::NetRanges;
  const std::vector<BadRanges<R>> cases = {
      {"min above max", [](R* r) { r->min_rows = 9; }, {"max_rows", ">= min_rows"}},
      {"too few rows", [](R* r) { r->min_rows = 1; }, {"min_rows", "[2, 1000]"}},
      {"too many segments per cell", [](R* r) { r->max_segments_per_cell = 101; },
       {"max_segments_per_cell", "[1, 100]"}},
      {"zero radius", [](R* r) { r->min_radius = 0; }, {"min_radius", "> 0"}},
      {"NaN spacing", [nan](R* r) { r->max_spacing = nan; }, {"max_spacing"}},
      {"huge E",
       [](R* r) {
         r->min_log10_young_modulus = 40;
         r->max_log10_young_modulus = 41;
       },
       {"min_log10_young_modulus", "[-30, 30]"}},
      {"no pinning", [](R* r) { r->pinnings.clear(); }, {"pinnings", "empty"}},
      {"a pinning twice", [](R* r) { r->pinnings = {NetPinning::kEdges, NetPinning::kEdges}; },
       {"pinnings", "edges", "twice"}}};
  ExpectRefused(cases, "net ranges: ", &rodsim::NetSampler);
}

TEST(RodAssemblyLearningTest, BadTreeRangesAreRefusedWithAMessageNamingTheKey) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  using R = rodsim::TreeRanges;
  std::string error;
  EXPECT_TRUE(R().IsValid(&error)) << error;  // the defaults that rodsim generate uses
  const std::vector<BadRanges<R>> cases = {
      {"min above max", [](R* r) { r->min_segments = 11; }, {"max_segments", ">= min_segments"}},
      {"NaN angle", [nan](R* r) { r->min_branch_angle_deg = nan; }, {"max_branch_angle_deg", ">= min_branch_angle_deg"}},
      {"angle beyond 90 degrees", [](R* r) { r->max_branch_angle_deg = 95; },
       {"max_branch_angle_deg", "[0, 90]"}},
      {"no branching", [](R* r) { r->min_branching = 0; }, {"min_branching", "[1, 8]"}},
      {"ratio above one", [](R* r) { r->max_length_ratio = 1.5; }, {"max_length_ratio"}},
      {"zero radius", [](R* r) { r->min_radius = 0; }, {"min_radius", "> 0"}},
      {"huge E",
       [](R* r) {
         r->min_log10_young_modulus = 40;
         r->max_log10_young_modulus = 41;
       },
       {"min_log10_young_modulus", "[-30, 30]"}},
      {"deep trees of three children",
       [](R* r) {
         r->min_depth = 4;
         r->max_depth = 4;
       },
       {"min_depth", "<= 3 while max_branching >= 3"}}};
  ExpectRefused(cases, "tree ranges: ", &rodsim::TreeSampler);
}

TEST(RodAssemblyLearningTest, NetDataSetGetsExactTargetsThroughItsLoops) {
  // The smallest nets of the ranges: 4 x 4 rods, 2 segments per cell (48 segments).
  rodsim::NetRanges ranges;
  ranges.max_rows = ranges.min_rows;
  ranges.max_columns = ranges.min_columns;
  ranges.max_segments_per_cell = ranges.min_segments_per_cell;
  DatasetOptions options;
  options.num_trajectories = 2;
  options.num_steps = 3;
  options.num_threads = 1;
  options.encoding = RodEncoding::ProjectionCorrection();
  options.record_system_blocks = true;
  options.cg_tolerances = {1e-3};  // exact targets from the block Cholesky, states from loose CG
  options.assembly_name = "net";
  options.assembly_ranges = ranges.Describe();
  options.assembly_sampler = rodsim::NetSampler(ranges);
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  ASSERT_EQ(dataset.samples.size(), 6u);  // no sample dropped: every target had its exact solve
  ASSERT_EQ(dataset.systems.size(), 6u);
  EXPECT_EQ(dataset.metadata["scenario"], "net");
  EXPECT_NE(dataset.metadata["ranges"].get<std::string>().find("4..4 rows"), std::string::npos);
  EXPECT_FALSE(dataset.systems[0].couplings.empty());  // the crossings close loops
  for (const gnn::Sample& sample : dataset.samples) {
    EXPECT_TRUE(sample.targets.edge.allFinite());
    EXPECT_TRUE(sample.targets.node.allFinite());
  }
}

std::string SourceDir() {
  const char* dir = std::getenv("WARMSTART_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

// An assembly's model under gravity.
RodModel BuildUnderGravity(const std::vector<RodDescription>& rods,
                           const std::vector<JunctionDescription>& junctions) {
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build(rods, junctions, effects, &model, &error)) << error;
  return model;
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
  return BuildUnderGravity(rods, junctions);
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

// The replays of a shipped assembly model on a held-out assembly: the model loads and fits its
// encoding, is inferred at every step's first outer iteration without an encoding failure or a
// rejected guess, no solve is unconverged; returns the CG iterations with the model (projection(4)
// in the later outer iterations), with zero and with projection(4) alone, and prints them.
struct ShippedModelReplays {
  int learned = 0, zero = 0, projection = 0;
};

ShippedModelReplays ReplayShippedModel(const std::string& file, const RodModel& model,
                                       const char* what) {
  ShippedModelReplays replays;
  std::string error;
  const RodNetwork network = LoadRodNetwork(SourceDir() + "/models/" + file, &error);
  EXPECT_NE(network.network, nullptr) << error;
  if (network.network == nullptr) return replays;
  EXPECT_EQ(network.encoding, RodEncoding::ProjectionCorrection());
  warmstart::ClassicalWarmStartOptions projection_options;
  projection_options.type = warmstart::WarmStartType::kProjection;
  auto learned = MakeLearnedWarmStart(network, {}, projection_options, 4, nullptr, &error);
  auto zero = warmstart::CreateOuterIterationWarmStart({}, 4, &error);
  auto projection = warmstart::CreateOuterIterationWarmStart(projection_options, 4, &error);
  EXPECT_TRUE(learned != nullptr && zero != nullptr && projection != nullptr) << error;
  if (learned == nullptr || zero == nullptr || projection == nullptr) return replays;
  const Replay with_model = RunReplay(model, learned.get());
  const auto& slot = dynamic_cast<const RodLearnedWarmStart&>(learned->slot(0));
  EXPECT_TRUE(with_model.finite);
  EXPECT_EQ(with_model.unconverged, 0);
  EXPECT_EQ(slot.statistics().num_inferences, kReplaySteps);  // every step's first iteration
  EXPECT_EQ(slot.statistics().num_encoding_failures, 0) << slot.statistics().last_error;
  EXPECT_EQ(slot.num_rejected_guesses(), 0);  // finite and of the right size, every step
  EXPECT_TRUE(slot.last_outputs().edge.allFinite());
  replays.learned = with_model.iterations;
  replays.zero = RunReplay(model, zero.get()).iterations;
  replays.projection = RunReplay(model, projection.get()).iterations;
  std::printf("%s, %d steps: learned %d, projection(4) %d, zero %d CG iterations\n", what,
              kReplaySteps, replays.learned, replays.projection, replays.zero);
  return replays;
}

TEST(RodAssemblyLearningTest, ShippedTreeModelLoadsAndGivesSafeguardedGuessesOnAHeldOutTree) {
  const ShippedModelReplays replays = ReplayShippedModel("tree.json", HeldOutTree(), "held-out tree");
  // Measured: learned 2945, zero 3504 (0.84x). The bound 0.9x leaves 6% for rounding changes
  // (other compilers, -march). It is the projection base (and projection(4) in the later outer
  // iterations) that saves them: the network's correction is nearly zero (projection(4) alone
  // took 2942, printed above; docs/learned_warm_start.md, "Rod assemblies"), so this asserts
  // that the shipped model keeps that gain, not that the network adds one.
  constexpr double kMaxRatioToZero = 0.9;
  EXPECT_LT(replays.learned, kMaxRatioToZero * replays.zero);
}

TEST(RodAssemblyLearningTest, ShippedNetModelLoadsAndGivesSafeguardedGuessesOnAHeldOutNet) {
  const ShippedModelReplays replays = ReplayShippedModel("net.json", HeldOutNet(), "held-out net");
  // Measured: learned 7988, projection(4) 7958, zero 8696 (0.92x). The bound 0.97x leaves 5% for
  // rounding changes (other compilers, -march). As on trees the gain is the projection base's
  // (docs/learned_warm_start.md, section 9): this asserts that the shipped model keeps it, not
  // that the network adds one.
  constexpr double kMaxRatioToZero = 0.97;
  EXPECT_LT(replays.learned, kMaxRatioToZero * replays.zero);
}

}  // namespace
}  // namespace rod
