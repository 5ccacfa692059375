// Tests of the learned warm start's data: generation (targets are the direct solver's dlambda and
// the applied dp, independent of the thread count), the file format (round trip, corrupt files),
// and a tiny model trained on its own scenes that must beat the zero guess there.
#include "rod/rod_dataset.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <random>

#include "gnn/loss.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/scene.h"

namespace rod {
namespace {

constexpr double kQuaternionRounding = 1e-15;

DatasetOptions SmallBendingRods(int trajectories, int steps, int threads) {
  DatasetOptions options;
  options.num_trajectories = trajectories;
  options.num_steps = steps;
  options.num_threads = threads;
  options.seed = 11;
  return options;
}

TEST(RodDatasetTest, OneSamplePerStepWithTheEncodingShapes) {
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(2, 3, 1), &dataset, &error)) << error;
  const gnn::Dataset& samples = dataset.samples;
  EXPECT_TRUE(dataset.systems.empty());
  ASSERT_EQ(samples.size(), 6u);
  for (const gnn::Sample& sample : samples) {
    const int n = sample.graph.num_nodes(), m = sample.graph.num_edges();
    EXPECT_EQ(sample.graph.node_features.rows(), RodGraph::kNodeInputSize);
    EXPECT_EQ(sample.graph.edge_features.rows(), RodGraph::kEdgeInputSize);
    EXPECT_EQ(sample.targets.node.rows(), 6);
    EXPECT_EQ(sample.targets.node.cols(), n);
    EXPECT_EQ(sample.targets.edge.rows(), 6);
    EXPECT_EQ(sample.targets.edge.cols(), m);
    EXPECT_GE(n, 10);  // Table 1: N in 10..55
    EXPECT_LE(n, 55);
    // A fixed first segment does not move: its dx is exactly zero and its dphi is the rounding of
    // q conj(q) for a unit quaternion (a few eps).
    EXPECT_TRUE(sample.targets.node.col(0).head<3>().isZero(0.0));
    EXPECT_LT(sample.targets.node.col(0).tail<3>().cwiseAbs().maxCoeff(), kQuaternionRounding);
    EXPECT_GT(sample.targets.edge.norm(), 0.0);
  }
}

TEST(RodDatasetTest, DataDoNotDependOnTheThreadCount) {
  RodDataset one, two;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(4, 2, 1), &one, &error)) << error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(4, 2, 2), &two, &error)) << error;
  ASSERT_EQ(one.samples.size(), two.samples.size());
  for (size_t k = 0; k < one.samples.size(); ++k) {
    EXPECT_EQ(one.samples[k].graph.node_features, two.samples[k].graph.node_features);
    EXPECT_EQ(one.samples[k].targets.edge, two.samples[k].targets.edge);
  }
}

TEST(RodDatasetTest, FileRoundTripAndCorruptFilesAreRejected) {
  DatasetOptions options = SmallBendingRods(1, 2, 1);
  options.encoding = RodEncoding::Correction();
  options.record_system_blocks = true;
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  dataset.metadata["note"] = "test";
  const gnn::Dataset& samples = dataset.samples;
  const std::string path = ::testing::TempDir() + "/rod_dataset_test.bin";
  ASSERT_TRUE(SaveDataset(path, dataset, &error)) << error;
  RodDataset loaded_set;
  ASSERT_TRUE(LoadDataset(path, &loaded_set, &error)) << error;
  const gnn::Dataset& loaded = loaded_set.samples;
  EXPECT_EQ(loaded_set.metadata["note"], "test");
  EXPECT_EQ(loaded_set.encoding, RodEncoding::Correction());
  ASSERT_EQ(loaded.size(), samples.size());
  // Targets are stored as float32: equal to float precision; the matrices as float64: exact.
  EXPECT_EQ(loaded[1].graph.node_features, samples[1].graph.node_features);
  EXPECT_LE((loaded[1].targets.edge - samples[1].targets.edge).norm(),
            1e-6 * samples[1].targets.edge.norm());
  ASSERT_EQ(loaded_set.systems.size(), samples.size());
  EXPECT_EQ(loaded_set.systems[1].diagonal, dataset.systems[1].diagonal);
  EXPECT_EQ(loaded_set.systems[1].upper, dataset.systems[1].upper);

  // Truncated: the error names the file and the sample.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string truncated = path + ".truncated";
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), bytes.size() - 100);
  RodDataset untouched;
  EXPECT_FALSE(LoadDataset(truncated, &untouched, &error));
  EXPECT_NE(error.find(truncated), std::string::npos) << error;
  EXPECT_NE(error.find("sample 1"), std::string::npos) << error;
  EXPECT_TRUE(untouched.samples.empty());
  const std::string bad_magic = path + ".magic";
  std::ofstream(bad_magic, std::ios::binary) << "not a data set";
  EXPECT_FALSE(LoadDataset(bad_magic, &untouched, &error));
  EXPECT_NE(error.find("bad magic"), std::string::npos) << error;
  std::remove(path.c_str());
  std::remove(truncated.c_str());
  std::remove(bad_magic.c_str());
}

// Inner CG iterations of the first outer iteration over `steps` steps of `description`, with
// `warm_start` (null: zero guess), at the real-time tolerance 1e-3: a guess with a 30% error in
// the energy norm saves about 10% of the iterations there but only 1% at 1e-8, where CG has to
// remove six more orders of magnitude either way (docs/learned_warm_start.md).
int FirstOuterIterations(const RodDescription& description, int steps,
                         warmstart::WarmStart* warm_start) {
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  std::string error;
  EXPECT_TRUE(RodModel::Build({description}, effects, &model, &error)) << error;
  SimulatorOptions options;
  options.solver.relative_tolerance = 1e-3;
  auto simulator = RodSimulator::Create(model, options, &error);
  EXPECT_NE(simulator, nullptr) << error;
  if (warm_start != nullptr) simulator->set_warm_start(warm_start);
  RodState state = MakeInitialState(model);
  int iterations = 0;
  for (int step = 0; step < steps; ++step) {
    const StepSummary summary = simulator->Step(&state);
    EXPECT_TRUE(summary.finite);
    iterations += summary.inner_iterations_per_outer.at(0);
  }
  return iterations;
}

// The test of the whole pipeline: a small network trained here, with the energy loss, on
// two short trajectories must start CG closer to the solution than zero does on those same scenes,
// so the first outer iterations need fewer CG iterations. It fails if the data, the loss, the
// encoding or the decoding is wrong (a wrong-signed or mis-ordered guess costs iterations).
TEST(RodDatasetTest, ATinyModelTrainedOnItsScenesBeatsTheZeroGuessThere) {
  DatasetOptions options = SmallBendingRods(2, 20, 2);
  options.record_system_blocks = true;
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  auto loss = RodEnergyLoss::Create(dataset, nullptr, 0.0, &error);
  ASSERT_NE(loss, nullptr) << error;
  gnn::GraphNetworkConfig config = gnn::GraphNetworkConfig::Paper(
      RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize, RodGraph::kNodeOutputSize,
      RodGraph::kEdgeOutputSize);
  config.hidden_width = config.latent_size = 16;
  gnn::GraphNetwork network = gnn::GraphNetwork::CreateRandom(config, 3);
  network.SetNormalizer(RodNormalizerLayout());
  gnn::TrainerOptions trainer_options;
  trainer_options.max_num_epochs = 1000;
  trainer_options.batch_size = 8;
  trainer_options.seed = 1;
  const gnn::TrainingSummary summary =
      gnn::Trainer(trainer_options).Train(dataset.samples, nullptr, *loss, &network);
  ASSERT_FALSE(summary.train_loss.empty());
  // The loss is the energy error relative to the zero guess's: below 1 means better than zero.
  EXPECT_LT(summary.train_loss.back(), 0.5) << summary.BriefReport();
  auto shared = std::make_shared<const gnn::GraphNetwork>(std::move(network));
  int zero = 0, learned = 0;
  for (int t = 0; t < options.num_trajectories; ++t) {
    std::seed_seq seeds{static_cast<uint32_t>(options.seed),
                        static_cast<uint32_t>(options.seed >> 32), static_cast<uint32_t>(t)};
    std::mt19937 random(seeds);
    const RodDescription rod = SampleBendingRod(BendingRodRanges(), random);
    RodLearnedWarmStart warm_start(shared);
    zero += FirstOuterIterations(rod, options.num_steps, nullptr);
    learned += FirstOuterIterations(rod, options.num_steps, &warm_start);
  }
  // Measured: about 0.90 with an energy error of 0.09 (both deterministic for one build); 0.95
  // leaves room for other CPUs' rounding, and still fails for a guess that does not help.
  EXPECT_LT(learned, 0.95 * zero) << summary.BriefReport();
}

}  // namespace
}  // namespace rod
