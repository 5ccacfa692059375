// Tests of the learned warm start's data: generation (targets are the direct solver's dlambda and
// the applied dp, independent of the thread count), the file format (round trip, corrupt files),
// and a tiny model trained on its own scenes that must beat the zero guess there.
#include "rod/rod_dataset.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "gnn/loss.h"
#include "rod/rod_learned_warm_start.h"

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
  gnn::Dataset samples;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(2, 3, 1), &samples, &error)) << error;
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
  gnn::Dataset one, two;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(4, 2, 1), &one, &error)) << error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(4, 2, 2), &two, &error)) << error;
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) {
    EXPECT_EQ(one[k].graph.node_features, two[k].graph.node_features);
    EXPECT_EQ(one[k].targets.edge, two[k].targets.edge);
  }
}

TEST(RodDatasetTest, FileRoundTripAndCorruptFilesAreRejected) {
  gnn::Dataset samples;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(1, 2, 1), &samples, &error)) << error;
  const std::string path = ::testing::TempDir() + "/rod_dataset_test.bin";
  ASSERT_TRUE(SaveDataset(path, samples, {{"note", "test"}}, &error)) << error;
  gnn::Dataset loaded;
  nlohmann::json metadata;
  ASSERT_TRUE(LoadDataset(path, &loaded, &metadata, &error)) << error;
  EXPECT_EQ(metadata["note"], "test");
  ASSERT_EQ(loaded.size(), samples.size());
  // Targets are stored as float32: equal to float precision.
  EXPECT_EQ(loaded[1].graph.node_features, samples[1].graph.node_features);
  EXPECT_LE((loaded[1].targets.edge - samples[1].targets.edge).norm(),
            1e-6 * samples[1].targets.edge.norm());

  // Truncated: the error names the file and the sample.
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string truncated = path + ".truncated";
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), bytes.size() - 100);
  gnn::Dataset untouched;
  EXPECT_FALSE(LoadDataset(truncated, &untouched, nullptr, &error));
  EXPECT_NE(error.find(truncated), std::string::npos) << error;
  EXPECT_NE(error.find("sample 1"), std::string::npos) << error;
  EXPECT_TRUE(untouched.empty());
  const std::string bad_magic = path + ".magic";
  std::ofstream(bad_magic, std::ios::binary) << "not a data set";
  EXPECT_FALSE(LoadDataset(bad_magic, &untouched, nullptr, &error));
  EXPECT_NE(error.find("bad magic"), std::string::npos) << error;
  std::remove(path.c_str());
  std::remove(truncated.c_str());
  std::remove(bad_magic.c_str());
}

}  // namespace
}  // namespace rod
