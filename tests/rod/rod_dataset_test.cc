// Tests of the learned warm start's data: generation (targets are the direct solver's dlambda and
// the applied dp, independent of the thread count; every outer iteration recorded on request,
// each with its own system; targets scaled per sample by the residual; the step target: the step's
// final multipliers less the previous step's), the file format (round
// trip, corrupt files), and a tiny model trained on its own scenes that must beat the zero guess
// there.
#include "rod/rod_dataset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "gnn/loss.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/paper_scenarios.h"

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

// Bending rods only: with -march=native on AVX-512 the last bits of helix data depend on memory
// addresses (rod_dataset.h), so a helix version of this test would fail there for a reason that
// is not a threading bug.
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

// What rodsim generate under mpiexec relies on: the shards, concatenated in shard order, are the
// whole set (the same trajectories with the same seeds, in the same order).
TEST(RodDatasetTest, ShardsInOrderAreTheWholeSet) {
  EXPECT_EQ(ShardTrajectories(5, 0, 2), std::make_pair(0, 2));
  EXPECT_EQ(ShardTrajectories(5, 1, 2), std::make_pair(2, 5));
  EXPECT_EQ(ShardTrajectories(3, 2, 3), std::make_pair(2, 3));
  RodDataset whole;
  std::string error;
  ASSERT_TRUE(GenerateDataset(SmallBendingRods(5, 2, 1), &whole, &error)) << error;
  std::vector<gnn::Sample> concatenated;
  for (int shard = 0; shard < 2; ++shard) {
    DatasetOptions options = SmallBendingRods(5, 2, 1);
    options.shard_index = shard;
    options.num_shards = 2;
    RodDataset part;
    ASSERT_TRUE(GenerateDataset(options, &part, &error)) << error;
    EXPECT_EQ(part.samples.size(), 2u * (shard == 0 ? 2 : 3));  // 2 steps per trajectory
    for (const gnn::Sample& sample : part.samples) concatenated.push_back(sample);
  }
  ASSERT_EQ(concatenated.size(), whole.samples.size());
  for (size_t k = 0; k < concatenated.size(); ++k) {
    EXPECT_EQ(concatenated[k].graph.node_features, whole.samples[k].graph.node_features);
    EXPECT_EQ(concatenated[k].targets.edge, whole.samples[k].targets.edge);
  }
}

TEST(RodDatasetTest, InvalidShardIsRejected) {
  DatasetOptions options = SmallBendingRods(3, 1, 1);
  options.num_shards = 4;  // more shards than trajectories
  RodDataset dataset;
  std::string error;
  EXPECT_FALSE(GenerateDataset(options, &dataset, &error));
  EXPECT_EQ(error, "num_shards = 4 must be in [1, num_trajectories = 3]");
  options.num_shards = 2;
  options.shard_index = 2;
  EXPECT_FALSE(GenerateDataset(options, &dataset, &error));
  EXPECT_EQ(error, "shard_index = 2 must be in [0, 1]");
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

// The residual input of a data set is the run time's (the same function, tested against S in
// rod_learned_warm_start_test), and it is b - S x_base for this sample's own system: the target is
// x* - x_base with S x* = b, so D_j^{-1} (S target)_j from the recorded blocks must equal it.
// Agreement to float32 features (6e-8 of each entry) plus the direct solve's rounding (a few eps
// of |S| |x*|, at most 1e-8 of r here): 1e-6 of the sample's largest entry.
constexpr double kResidualFeatureAgreement = 1e-6;

TEST(RodDatasetTest, ResidualInputIsTheSystemTimesTheTargetScaledByItsBlocks) {
  DatasetOptions options = SmallBendingRods(2, 6, 1);
  options.encoding = RodEncoding::ProjectionCorrectionWithResidual();
  options.record_system_blocks = true;
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  ASSERT_EQ(dataset.samples.size(), 12u);
  ASSERT_EQ(dataset.systems.size(), dataset.samples.size());
  EXPECT_EQ(dataset.metadata["rod_encoding"]["residual_input"], true);
  for (size_t k = 0; k < dataset.samples.size(); ++k) {
    const gnn::Sample& sample = dataset.samples[k];
    const int m = sample.graph.num_edges();
    ASSERT_EQ(sample.graph.edge_features.rows(), 17);
    const Eigen::VectorXd target =
        Eigen::Map<const Eigen::VectorXd>(sample.targets.edge.data(), 6 * m);
    Eigen::VectorXd product(6 * m);
    dataset.systems[k].Apply(target, product);
    Eigen::VectorXd expected(6 * m), encoded(6 * m);
    for (int j = 0; j < m; ++j) {
      expected.segment<6>(6 * j) =
          dataset.systems[k].diagonal[j].ldlt().solve(product.segment<6>(6 * j));
      encoded.segment<6>(6 * j) = sample.graph.edge_features.col(j).tail<6>().cast<double>();
    }
    EXPECT_LE((encoded - expected).cwiseAbs().maxCoeff(),
              kResidualFeatureAgreement * expected.cwiseAbs().maxCoeff())
        << "sample " << k;
  }
  // The file keeps the option and the 17 inputs.
  const std::string path = ::testing::TempDir() + "/rod_dataset_residual.bin";
  ASSERT_TRUE(SaveDataset(path, dataset, &error)) << error;
  RodDataset loaded;
  ASSERT_TRUE(LoadDataset(path, &loaded, &error)) << error;
  EXPECT_EQ(loaded.encoding, RodEncoding::ProjectionCorrectionWithResidual());
  EXPECT_EQ(loaded.samples[3].graph.edge_features, dataset.samples[3].graph.edge_features);
  std::remove(path.c_str());
}

// The residual input of sample `k` against D_j^{-1} (S target)_j from its own recorded blocks
// (see the test above): the largest deviation relative to the sample's largest entry.
double ResidualInputMismatch(const RodDataset& dataset, size_t k) {
  const gnn::Sample& sample = dataset.samples[k];
  const int m = sample.graph.num_edges();
  const Eigen::VectorXd target =
      Eigen::Map<const Eigen::VectorXd>(sample.targets.edge.data(), 6 * m);
  Eigen::VectorXd product(6 * m), expected(6 * m), encoded(6 * m);
  dataset.systems[k].Apply(target, product);
  for (int j = 0; j < m; ++j) {
    expected.segment<6>(6 * j) =
        dataset.systems[k].diagonal[j].ldlt().solve(product.segment<6>(6 * j));
    encoded.segment<6>(6 * j) = sample.graph.edge_features.col(j).tail<6>().cast<double>();
  }
  return (encoded - expected).cwiseAbs().maxCoeff() / expected.cwiseAbs().maxCoeff();
}

TEST(RodDatasetTest, OuterIterationsToRecordAreParsedAndABadValueNamesTheKey) {
  OuterIterationSet set = OuterIterationSet::kAll;
  std::string error;
  ASSERT_TRUE(ParseOuterIterationSet("--record-outer-iterations", "first", &set, &error));
  EXPECT_EQ(set, OuterIterationSet::kFirst);
  ASSERT_TRUE(ParseOuterIterationSet("--record-outer-iterations", "all", &set, &error));
  EXPECT_EQ(set, OuterIterationSet::kAll);
  for (const char* bad : {"every", "All", "", "2"}) {
    EXPECT_FALSE(ParseOuterIterationSet("--record-outer-iterations", bad, &set, &error));
    EXPECT_EQ(error, "--record-outer-iterations: '" + std::string(bad) +
                         "' is not one of first, all");
    EXPECT_EQ(set, OuterIterationSet::kAll);  // untouched
  }
  EXPECT_STREQ(OuterIterationSetToString(OuterIterationSet::kFirst), "first");
  EXPECT_STREQ(OuterIterationSetToString(OuterIterationSet::kAll), "all");
}

// Recording every outer iteration: four samples per step (outer_iterations = 4), in order; the
// first of each step is the sample the default recording writes, bit for bit; the later ones are
// the later iterations' own systems: their residual input is D_j^{-1} S target for their own
// recorded S (the iteration-0 system would not fit it), their S and state differ from the first
// iteration's, and their right-hand sides (so residuals) are orders of magnitude smaller.
TEST(RodDatasetTest, RecordingEveryOuterIterationWritesTheLaterIterationsSystems) {
  DatasetOptions options = SmallBendingRods(2, 6, 1);
  options.encoding = RodEncoding::ProjectionCorrectionWithResidual();
  options.record_system_blocks = true;
  options.cg_tolerances = {1e-6};
  RodDataset first, all;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &first, &error)) << error;
  options.record_outer_iterations = OuterIterationSet::kAll;
  ASSERT_TRUE(GenerateDataset(options, &all, &error)) << error;
  const size_t kOuter = static_cast<size_t>(options.outer_iterations);
  ASSERT_EQ(first.samples.size(), 12u);
  ASSERT_EQ(all.samples.size(), kOuter * first.samples.size());
  ASSERT_EQ(all.systems.size(), all.samples.size());
  EXPECT_EQ(all.metadata["recorded_outer_iterations"], "all");
  EXPECT_FALSE(first.metadata.contains("recorded_outer_iterations"));
  EXPECT_EQ(all.metadata["samples"], 48);
  for (size_t t = 0; t < first.samples.size(); ++t) {
    const size_t k0 = kOuter * t;
    EXPECT_EQ(all.samples[k0].graph.node_features, first.samples[t].graph.node_features) << t;
    EXPECT_EQ(all.samples[k0].graph.edge_features, first.samples[t].graph.edge_features) << t;
    EXPECT_EQ(all.samples[k0].targets.edge, first.samples[t].targets.edge) << t;
    EXPECT_EQ(all.samples[k0].targets.node, first.samples[t].targets.node) << t;
    EXPECT_EQ(all.systems[k0].diagonal, first.systems[t].diagonal) << t;
    const double first_residual =
        all.samples[k0].graph.edge_features.bottomRows(6).cwiseAbs().maxCoeff();
    for (size_t k = k0 + 1; k < k0 + kOuter; ++k) {
      EXPECT_LE(ResidualInputMismatch(all, k), kResidualFeatureAgreement) << "sample " << k;
      EXPECT_NE(all.systems[k].diagonal, all.systems[k0].diagonal) << "sample " << k;
      EXPECT_NE(all.samples[k].graph.node_features, all.samples[k0].graph.node_features)
          << "sample " << k;
      EXPECT_LT(all.samples[k].graph.edge_features.bottomRows(6).cwiseAbs().maxCoeff(),
                1e-1 * first_residual)
          << "sample " << k;
      EXPECT_TRUE(all.samples[k].targets.node.allFinite()) << "sample " << k;
    }
  }
  // The iteration-0 system does not explain a later sample's residual, so the check can fail
  // (measured: 0.46 for sample 1, 0.006-0.46 over the steps, against 4e-8 with its own).
  RodDataset swapped = all;
  std::swap(swapped.systems[1], swapped.systems[0]);
  EXPECT_GT(ResidualInputMismatch(swapped, 1), 1e3 * kResidualFeatureAgreement);
}

// With scale_by_residual every sample's residual input has largest magnitude 1 and its target is
// the unscaled one divided by the same s: later iterations' targets become O(1).
TEST(RodDatasetTest, ScaledResidualTargetsAreTheCorrectionOverTheResidualsLargestEntry) {
  DatasetOptions options = SmallBendingRods(1, 6, 1);
  options.encoding = RodEncoding::ProjectionCorrectionWithResidual();
  options.record_system_blocks = true;
  options.cg_tolerances = {1e-6};
  options.record_outer_iterations = OuterIterationSet::kAll;
  RodDataset plain, scaled;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &plain, &error)) << error;
  options.encoding = RodEncoding::ProjectionCorrectionWithScaledResidual();
  ASSERT_TRUE(GenerateDataset(options, &scaled, &error)) << error;
  EXPECT_EQ(scaled.metadata["rod_encoding"]["scale_by_residual"], true);
  ASSERT_EQ(plain.samples.size(), scaled.samples.size());
  double smallest_plain = 1e300, smallest_scaled = 1e300;
  for (size_t k = 0; k < plain.samples.size(); ++k) {
    const double s = plain.samples[k].graph.edge_features.bottomRows(6).cwiseAbs().maxCoeff();
    ASSERT_GT(s, 0.0);
    EXPECT_NEAR(scaled.samples[k].graph.edge_features.bottomRows(6).cwiseAbs().maxCoeff(), 1.0,
                kResidualFeatureAgreement);
    EXPECT_LE((scaled.samples[k].targets.edge * s - plain.samples[k].targets.edge).norm(),
              kResidualFeatureAgreement * plain.samples[k].targets.edge.norm())
        << "sample " << k;
    // The base guess's inputs stay in dlambda's units.
    EXPECT_EQ(scaled.samples[k].graph.edge_features.middleRows(5, 6),
              plain.samples[k].graph.edge_features.middleRows(5, 6));
    smallest_plain = std::min(smallest_plain, plain.samples[k].targets.edge.cwiseAbs().maxCoeff());
    smallest_scaled =
        std::min(smallest_scaled, scaled.samples[k].targets.edge.cwiseAbs().maxCoeff());
  }
  // Measured: the smallest largest entry of an unscaled target is 2.5e-9 (a later outer
  // iteration), of a scaled one 1.0.
  EXPECT_LT(smallest_plain, 1e-3);
  EXPECT_GT(smallest_scaled, 1e-2);
  // The energy loss refuses the zero reference on scaled targets (its lambda* would mix units).
  auto loss = RodEnergyLoss::Create(scaled, nullptr, 0.01, &error);
  EXPECT_EQ(loss, nullptr);
  EXPECT_NE(error.find("--energy-reference base"), std::string::npos) << error;
  EXPECT_NE(RodEnergyLoss::Create(scaled, nullptr, 0.01, &error, true, true), nullptr) << error;
}

// The energy losses' gradients against central differences, for every variant (plain, log10,
// Jacobi norm; relative to zero or to the base guess), on samples of the shipped recipe's
// encoding (projection correction, CG-driven). A wrong factor, sign or norm fails here.
TEST(RodDatasetTest, EnergyLossGradientsMatchFiniteDifferences) {
  DatasetOptions options = SmallBendingRods(1, 4, 1);
  options.encoding = RodEncoding::ProjectionCorrection();
  options.record_system_blocks = true;
  options.cg_tolerances = {1e-3};
  RodDataset dataset;
  std::string error;
  ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
  ASSERT_EQ(dataset.systems.size(), dataset.samples.size());
  const gnn::Sample& sample = dataset.samples.back();  // a step with a non-zero base
  EXPECT_GT(sample.graph.edge_features.bottomRows(6).norm(), 0.0);
  const Eigen::VectorXd node_norms = Eigen::VectorXd::Constant(6, 0.3);
  const Eigen::VectorXd edge_norms = Eigen::VectorXd::Constant(6, 1.0);
  gnn::LossContext context;
  context.sample_index = static_cast<int>(dataset.samples.size()) - 1;
  context.node_output_norms = &node_norms;
  context.edge_output_norms = &edge_norms;
  struct Variant {
    bool relative_to_base, logarithmic, jacobi;
  };
  for (const Variant& variant :
       {Variant{false, false, false}, Variant{true, false, false}, Variant{true, true, false},
        Variant{false, true, true}, Variant{true, true, true}}) {
    auto loss = RodEnergyLoss::Create(dataset, nullptr, 0.5, &error, variant.relative_to_base,
                                      variant.logarithmic, variant.jacobi);
    ASSERT_NE(loss, nullptr) << error;
    gnn::GraphValues prediction = sample.targets;
    std::mt19937 random(5);
    std::normal_distribution<double> noise(0.0, 1.0);
    const double edge_scale = sample.targets.edge.cwiseAbs().maxCoeff();
    // Errors of the size of the target itself keep every variant's value near 1, so that the
    // differences are not lost to rounding.
    for (double& value : prediction.edge.reshaped()) value *= 1.0 + 0.3 * noise(random);
    for (double& value : prediction.node.reshaped()) value += 0.1 * noise(random);
    gnn::GraphValues gradient;
    const double value = loss->Evaluate(prediction, sample.targets, context, &gradient);
    ASSERT_TRUE(std::isfinite(value));
    auto check = [&](Eigen::MatrixXd* entries, const Eigen::MatrixXd& analytic, double step) {
      for (Eigen::Index k = 0; k < entries->size(); k += 7) {
        const double saved = entries->data()[k];
        entries->data()[k] = saved + step;
        const double plus = loss->Evaluate(prediction, sample.targets, context, nullptr);
        entries->data()[k] = saved - step;
        const double minus = loss->Evaluate(prediction, sample.targets, context, nullptr);
        entries->data()[k] = saved;
        const double numeric = (plus - minus) / (2 * step);
        // Central differences: O(step^2) truncation, so 1e-5 of the gradient's scale.
        EXPECT_NEAR(analytic.data()[k], numeric, 1e-5 * (analytic.cwiseAbs().maxCoeff() + 1e-300))
            << "variant " << variant.relative_to_base << variant.logarithmic << variant.jacobi
            << " entry " << k;
      }
    };
    // Small steps: in stiff rows a step of 1e-4 of the largest entry already bends the log.
    check(&prediction.edge, gradient.edge, 1e-7 * edge_scale);
    check(&prediction.node, gradient.node, 1e-5);
  }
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
  options.solver.outer = FixedOuterIterations(4);  // as the data were generated
  options.solver.inner.relative_tolerance = 1e-3;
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

// The end-to-end test of the learning pipeline: a small network trained here, with the energy
// loss, on two short trajectories must start CG closer to the solution than zero does on those
// same scenes, so the first outer iterations need fewer CG iterations. It fails if the data, the
// loss, the encoding or the decoding is wrong (a wrong-signed or mis-ordered guess costs
// iterations).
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
  ASSERT_TRUE(network.SetNormalizer(RodNormalizerLayout(), &error)) << error;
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

// The step target (--encoding step_correction): one sample per step after a trajectory's first,
// encoded at the step's first outer iteration (p*, its S), whose edge target plus its base
// (edge inputs 5..10, the previous step's final multipliers) is the step's final multipliers, and
// whose node target is the whole step's dp (finite; zero at the fixed end). Checked against the
// same trajectory simulated here, driven by the direct solver and by a loose CG (the target is
// what the step ended with, not an exact solve).
TEST(RodDatasetTest, StepTargetIsTheStepsFinalMultipliersLessThePreviousOnes) {
  // float32 edge inputs hold the base: its rounding, relative to the multipliers' size.
  constexpr double kFloatRounding = 1e-6;
  for (const std::vector<double>& tolerances : {std::vector<double>{}, std::vector<double>{1e-3}}) {
    DatasetOptions options = SmallBendingRods(1, 4, 1);
    options.encoding = RodEncoding::StepCorrection();
    options.record_system_blocks = true;
    options.cg_tolerances = tolerances;
    RodDataset dataset;
    std::string error;
    ASSERT_TRUE(GenerateDataset(options, &dataset, &error)) << error;
    ASSERT_EQ(dataset.samples.size(), 3u);  // steps 2..4
    ASSERT_EQ(dataset.systems.size(), 3u);
    EXPECT_EQ(dataset.encoding, RodEncoding::StepCorrection());
    // The same trajectory, with its final multipliers and states per step.
    std::seed_seq seeds{static_cast<uint32_t>(options.seed),
                        static_cast<uint32_t>(options.seed >> 32), 0u};
    std::mt19937 random(seeds);
    SceneEffects effects;
    effects.gravity = Vector3(0, -9.81, 0);
    RodModel model;
    ASSERT_TRUE(RodModel::Build({SampleBendingRod(BendingRodRanges(), random)}, {}, effects,
                                &model, &error))
        << error;
    SimulatorOptions simulator_options;
    simulator_options.time_step_in_seconds = options.time_step_in_seconds;
    simulator_options.solver.type = ProjectionSolverType::kDirect;
    simulator_options.solver.outer = FixedOuterIterations(options.outer_iterations);
    if (!tolerances.empty()) {
      simulator_options.solver.type = ProjectionSolverType::kConjugateGradient;
      simulator_options.solver.preconditioner = warmstart::PreconditionerType::kJacobi;
      simulator_options.solver.inner.max_num_iterations = 10000;
      simulator_options.solver.inner.relative_tolerance = tolerances[0];
    }
    auto simulator = RodSimulator::Create(model, simulator_options, &error);
    ASSERT_NE(simulator, nullptr) << error;
    RodState state = MakeInitialState(model);
    std::vector<Eigen::VectorXd> final_multipliers;
    for (int step = 0; step < options.num_steps; ++step) {
      simulator->Step(&state);
      final_multipliers.push_back(state.multipliers);
    }
    const int m = model.num_joints();
    for (size_t k = 0; k < dataset.samples.size(); ++k) {
      const gnn::Sample& sample = dataset.samples[k];
      const size_t step = k + 1;
      ASSERT_EQ(sample.graph.num_edges(), m);
      ASSERT_EQ(sample.graph.edge_features.rows(), 11);
      const Eigen::VectorXd& previous = final_multipliers[step - 1];
      const Eigen::VectorXd& expected = final_multipliers[step];
      const Eigen::MatrixXd base = sample.graph.edge_features.middleRows(5, 6).cast<double>();
      EXPECT_LE((Eigen::Map<const Eigen::VectorXd>(base.data(), 6 * m) - previous).norm(),
                kFloatRounding * previous.norm())
          << "sample " << k;
      // The target itself is kept in double: plus the exact base it is the final lambda.
      const Eigen::VectorXd target =
          Eigen::Map<const Eigen::VectorXd>(sample.targets.edge.data(), 6 * m);
      EXPECT_LE((target + previous - expected).norm(), 1e-12 * expected.norm())
          << "sample " << k;
      EXPECT_GT(target.norm(), 0.0);
      // dp of the whole step (its end less the prediction p*): finite, zero at the fixed end.
      EXPECT_TRUE(sample.targets.node.allFinite()) << "sample " << k;
      EXPECT_TRUE(sample.targets.node.col(0).head<3>().isZero(0.0)) << "sample " << k;
    }
  }
}

// The step target has one sample per step: recording every outer iteration is refused, naming
// the key.
TEST(RodDatasetTest, StepTargetRefusesEveryOuterIteration) {
  DatasetOptions options = SmallBendingRods(1, 2, 1);
  options.encoding = RodEncoding::StepCorrection();
  options.record_outer_iterations = OuterIterationSet::kAll;
  std::string error;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("record_outer_iterations"), std::string::npos) << error;
  EXPECT_NE(error.find("step_correction_to_previous"), std::string::npos) << error;
}

}  // namespace
}  // namespace rod
