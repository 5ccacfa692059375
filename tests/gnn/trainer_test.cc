// Tests of training: overfitting one batch, learning a known graph function to a stated
// validation error, thread-count independence, early stopping, non-finite losses, checkpoints,
// and input validation.
#include "gnn/trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>

#include "gnn/model_file.h"
#include "test_graphs.h"

namespace gnn {
namespace {

using testing::MakeChainGraph;
using testing::MakeRandomGraph;
using testing::MakeTinyConfig;

// Samples whose node target is the sum of the features of the node's in-neighbours (over incoming
// edges): a function one GN-block with sum aggregation represents exactly.
Dataset MakeNeighbourSumDataset(int num_samples, uint64_t seed) {
  std::mt19937_64 engine(seed);
  Dataset samples;
  for (int s = 0; s < num_samples; ++s) {
    const int n = 6 + static_cast<int>(engine() % 10);
    const int m = n + static_cast<int>(engine() % n);
    Sample sample;
    sample.graph = MakeRandomGraph(n, m, 1, 1, engine());
    sample.targets.node = Eigen::MatrixXd::Zero(1, n);
    sample.targets.edge = Eigen::MatrixXd::Zero(0, m);
    for (int j = 0; j < m; ++j) {
      sample.targets.node(0, sample.graph.receivers[j]) +=
          sample.graph.node_features(0, sample.graph.senders[j]);
    }
    samples.push_back(std::move(sample));
  }
  return samples;
}

GraphNetworkConfig NeighbourSumConfig() {
  GraphNetworkConfig config = MakeTinyConfig(1, 1, 1, 0);
  config.latent_size = 16;
  config.hidden_width = 16;
  config.num_blocks = 1;
  return config;
}

// Root-mean-square error of the float network's node outputs over `samples`.
double RootMeanSquareError(const GraphNetwork& network, const Dataset& samples) {
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  double sum = 0.0;
  int64_t count = 0;
  for (const Sample& sample : samples) {
    network.Predict(sample.graph, &workspace, &outputs);
    sum += (outputs.node.cast<double>() - sample.targets.node).squaredNorm();
    count += sample.targets.node.size();
  }
  return std::sqrt(sum / count);
}

TEST(TrainerTest, TinyNetworkOverfitsOneSmallBatch) {
  // 2 graphs, one Adam step per epoch on both; the loss is normalised MSE (targets in [-1, 1]).
  constexpr double kOverfitLoss = 1e-4;
  Dataset samples;
  for (int s = 0; s < 2; ++s) {
    Sample sample;
    sample.graph = MakeChainGraph(5 + s, 3, 2, 20 + s);
    sample.targets.node = Eigen::MatrixXd::Random(2, 5 + s) * 0.5;
    sample.targets.edge = Eigen::MatrixXd::Random(1, 4 + s) * 0.5;
    samples.push_back(std::move(sample));
  }
  GraphNetworkConfig config = MakeTinyConfig(3, 2, 2, 1);
  config.latent_size = 16;
  config.hidden_width = 16;
  config.hidden_activation = Activation::kTanh;
  GraphNetwork network = GraphNetwork::CreateRandom(config, 21);
  TrainerOptions options;
  options.max_num_epochs = 1500;
  options.batch_size = 2;
  options.adam.learning_rate = 3e-3;
  const TrainingSummary summary = Trainer(options).Train(samples, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kMaxEpochs) << summary.BriefReport();
  EXPECT_LT(summary.best_loss, kOverfitLoss) << summary.BriefReport();
  EXPECT_EQ(summary.train_loss.size(), 1500u);
  EXPECT_TRUE(summary.validation_loss.empty());
  EXPECT_LT(summary.train_loss.back(), summary.train_loss.front() * 1e-2);
}

TEST(TrainerTest, LearnsTheSumOfNeighbourFeaturesToAStatedValidationError) {
  // Node features are uniform in [-1, 1], so targets have a root mean square of about
  // sqrt(in-degree / 3) ~ 0.8; the trained network must reach about 4% of that on unseen graphs
  // (this seed reaches 0.011).
  constexpr double kMaxValidationRootMeanSquareError = 0.03;
  const Dataset training = MakeNeighbourSumDataset(256, 30);
  const Dataset validation = MakeNeighbourSumDataset(64, 31);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 32);
  TrainerOptions options;
  options.max_num_epochs = 150;
  options.batch_size = 8;
  options.adam.learning_rate = 3e-3;
  options.learning_rate_decay = 0.98;
  options.early_stopping_patience = 20;
  options.seed = 33;
  const TrainingSummary summary =
      Trainer(options).Train(training, &validation, MseLoss(), &network);
  std::printf("%s\n", summary.BriefReport().c_str());
  const double error = RootMeanSquareError(network, validation);
  std::printf("validation root mean square error %.4f (limit %.4f)\n", error,
              kMaxValidationRootMeanSquareError);
  EXPECT_LT(error, kMaxValidationRootMeanSquareError);
  EXPECT_EQ(summary.validation_loss.size(), summary.train_loss.size());
  EXPECT_EQ(summary.num_validation_samples, 64);
}

// Trains copies of `network` with one and two threads; losses and weights must be bit-identical.
// Returns the one-thread summary.
TrainingSummary ExpectThreadCountIndependence(const Dataset& training, TrainerOptions options,
                                              const GraphNetwork& network) {
  GraphNetwork one_thread = network;
  GraphNetwork two_threads = network;
  options.num_threads = 1;
  const TrainingSummary a = Trainer(options).Train(training, nullptr, MseLoss(), &one_thread);
  options.num_threads = 2;
  const TrainingSummary b = Trainer(options).Train(training, nullptr, MseLoss(), &two_threads);
  EXPECT_EQ(a.train_loss, b.train_loss);
  EXPECT_EQ(a.validation_loss, b.validation_loss);
  Eigen::VectorXd flat_a, flat_b;
  one_thread.parameters().ToFlat(&flat_a);
  two_threads.parameters().ToFlat(&flat_b);
  EXPECT_EQ(flat_a, flat_b);
  return a;
}

TEST(TrainerTest, ResultsAreIndependentOfTheThreadCount) {
  const Dataset training = MakeNeighbourSumDataset(40, 40);
  TrainerOptions options;
  options.max_num_epochs = 5;
  options.batch_size = 7;  // a last, smaller batch too
  options.validation_fraction = 0.25;
  options.seed = 41;
  const TrainingSummary summary = ExpectThreadCountIndependence(
      training, options, GraphNetwork::CreateRandom(NeighbourSumConfig(), 42));
  EXPECT_EQ(summary.num_validation_samples, 10);
}

// Chains of 24 to 40 nodes whose node features are a per-chain offset plus noise in [-1, 1]; each
// node's target is the chain's mean feature: a quantity of the whole chain, which a node sees only
// through the coarse levels (three blocks reach three joints).
Dataset MakeChainMeanDataset(int num_samples, uint64_t seed) {
  std::mt19937_64 engine(seed);
  Dataset samples;
  for (int s = 0; s < num_samples; ++s) {
    const int n = 24 + static_cast<int>(engine() % 17);
    Sample sample;
    sample.graph = MakeChainGraph(n, 1, 1, engine());
    const float offset = static_cast<float>(testing::Uniform(engine, -1.0, 1.0));
    sample.graph.node_features.array() += offset;
    sample.targets.node =
        Eigen::MatrixXd::Constant(1, n, sample.graph.node_features.cast<double>().mean());
    sample.targets.edge = Eigen::MatrixXd::Zero(0, n - 1);
    samples.push_back(std::move(sample));
  }
  return samples;
}

// Targets (chain means) have a root mean square of about 0.58 (offsets uniform in [-1, 1]). Seen
// with these seeds: 0.081 for the multilevel network, 0.228 for three blocks, whose best is a mean
// of the few in-neighbours it sees (noise 0.58 / sqrt(4) ~ 0.29); the limits leave a margin of
// about 1.5x for other compilers and vector widths.
constexpr double kMultilevelChainMeanError = 0.12;

GraphNetworkConfig ChainMeanConfig(bool multilevel) {
  GraphNetworkConfig config = MakeTinyConfig(1, 1, 1, 0);
  config.latent_size = 16;
  config.hidden_width = 16;
  config.hidden_activation = Activation::kTanh;
  config.num_blocks = multilevel ? 1 : 3;
  config.max_num_levels = multilevel ? 8 : 0;
  return config;
}

TEST(TrainerTest, MultilevelNetworkLearnsAWholeChainQuantityTheSingleLevelOneCannotSee) {
  const Dataset training = MakeChainMeanDataset(96, 60);
  const Dataset validation = MakeChainMeanDataset(32, 61);
  TrainerOptions options;
  options.max_num_epochs = 60;
  options.batch_size = 8;
  options.adam.learning_rate = 3e-3;
  options.seed = 62;
  double errors[2];
  for (const bool multilevel : {false, true}) {
    GraphNetwork network = GraphNetwork::CreateRandom(ChainMeanConfig(multilevel), 63);
    const TrainingSummary summary =
        Trainer(options).Train(training, &validation, MseLoss(), &network);
    errors[multilevel] = RootMeanSquareError(network, validation);
    std::printf("%s: %s, validation root mean square error %.4f\n",
                multilevel ? "multilevel" : "single-level", summary.BriefReport().c_str(),
                errors[multilevel]);
  }
  EXPECT_LT(errors[1], kMultilevelChainMeanError);
  EXPECT_LT(errors[1], errors[0] / 2);  // seen: 2.8x lower
}

TEST(TrainerTest, MultilevelResultsAreIndependentOfTheThreadCount) {
  const Dataset training = MakeChainMeanDataset(20, 70);
  TrainerOptions options;
  options.max_num_epochs = 3;
  options.batch_size = 6;
  options.seed = 71;
  const TrainingSummary summary = ExpectThreadCountIndependence(
      training, options, GraphNetwork::CreateRandom(ChainMeanConfig(true), 72));
  EXPECT_LT(summary.train_loss.back(), summary.train_loss.front());  // it did train
}

TEST(TrainerTest, EarlyStoppingEndsTrainingWhenValidationStopsImproving) {
  const Dataset training = MakeNeighbourSumDataset(16, 50);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 51);
  TrainerOptions options;
  options.max_num_epochs = 100;
  options.adam.learning_rate = 1e-12;  // the loss cannot change by 1e-6 relative
  options.validation_fraction = 0.25;
  options.early_stopping_patience = 3;
  options.early_stopping_min_relative_improvement = 1e-6;
  const TrainingSummary summary = Trainer(options).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kEarlyStopping) << summary.BriefReport();
  EXPECT_EQ(summary.num_epochs, 4);
  EXPECT_EQ(summary.best_epoch, 1);
}

class NanLoss final : public Loss {
 public:
  double Evaluate(const GraphValues& prediction, const GraphValues&, const LossContext&,
                  GraphValues* gradient) const override {
    if (gradient != nullptr) {
      gradient->node = Eigen::MatrixXd::Zero(prediction.node.rows(), prediction.node.cols());
      gradient->edge = Eigen::MatrixXd::Zero(prediction.edge.rows(), prediction.edge.cols());
    }
    return std::numeric_limits<double>::quiet_NaN();
  }
};

TEST(TrainerTest, NonFiniteLossStopsTrainingAndKeepsTheWeights) {
  const Dataset training = MakeNeighbourSumDataset(8, 60);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 61);
  const GraphNetwork initial = network;
  TrainerOptions options;
  options.fit_normalizer = false;
  const TrainingSummary summary = Trainer(options).Train(training, nullptr, NanLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kNonFiniteLoss);
  EXPECT_NE(summary.message.find("epoch 1"), std::string::npos) << summary.message;
  Eigen::VectorXd before, after;
  initial.parameters().ToFlat(&before);
  network.parameters().ToFlat(&after);
  EXPECT_EQ(before, after);
}

// Records which samples the trainer passed, to check sample indices and the validation flag.
class CheckingLoss final : public Loss {
 public:
  CheckingLoss(const Dataset* training, const Dataset* validation)
      : training_(training), validation_(validation) {}
  double Evaluate(const GraphValues& prediction, const GraphValues& target,
                  const LossContext& context, GraphValues* gradient) const override {
    const Dataset& samples = context.from_validation_set ? *validation_ : *training_;
    // The index must name exactly this sample's targets.
    if (&samples.at(context.sample_index).targets != &target) {
      ADD_FAILURE() << "wrong sample index " << context.sample_index;
    }
    return MseLoss().Evaluate(prediction, target, context, gradient);
  }

 private:
  const Dataset* training_;
  const Dataset* validation_;
};

TEST(TrainerTest, LossReceivesTheIndexOfEachSampleInItsDataSet) {
  const Dataset training = MakeNeighbourSumDataset(12, 70);
  const Dataset validation = MakeNeighbourSumDataset(5, 71);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 72);
  TrainerOptions options;
  options.max_num_epochs = 2;
  options.batch_size = 5;
  const TrainingSummary summary =
      Trainer(options).Train(training, &validation, CheckingLoss(&training, &validation), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kMaxEpochs) << summary.BriefReport();
}

TEST(TrainerTest, CheckpointsAreLoadableModelFiles) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "gnn_trainer_test_checkpoint.json").string();
  std::filesystem::remove(path);
  const Dataset training = MakeNeighbourSumDataset(8, 80);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 81);
  TrainerOptions options;
  options.max_num_epochs = 4;
  options.checkpoint_path = path;
  options.checkpoint_interval = 2;
  std::vector<int> reported_epochs;
  options.progress_callback = [&reported_epochs](const EpochReport& report) {
    reported_epochs.push_back(report.epoch);
  };
  const TrainingSummary summary = Trainer(options).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kMaxEpochs) << summary.BriefReport();
  EXPECT_EQ(reported_epochs, (std::vector<int>{1, 2, 3, 4}));
  std::optional<GraphNetwork> checkpoint;
  std::string error;
  ASSERT_TRUE(LoadModel(path, &checkpoint, &error)) << error;
  EXPECT_EQ(checkpoint->metadata().at("checkpoint_epoch").get<int>(), 4);
  EXPECT_EQ(checkpoint->normalizer(), network.normalizer());
  std::filesystem::remove(path);
}

TEST(TrainerTest, CheckpointThatCannotBeWrittenIsReportedInTheSummary) {
  const Dataset training = MakeNeighbourSumDataset(8, 82);
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 83);
  TrainerOptions options;
  options.max_num_epochs = 3;
  options.checkpoint_path = "/nonexistent/checkpoint.json";
  options.checkpoint_interval = 1;
  TrainingSummary summary = Trainer(options).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kCheckpointFailed) << summary.BriefReport();
  EXPECT_NE(summary.message.find("/nonexistent/checkpoint.json: cannot open the file for writing"),
            std::string::npos)
      << summary.message;
  EXPECT_EQ(summary.num_epochs, 1);
  // Metadata the model file cannot hold stops the run the same way, without an exception.
  const std::string path =
      (std::filesystem::temp_directory_path() / "gnn_trainer_test_bad_metadata.json").string();
  options.checkpoint_path = path;
  *network.mutable_metadata() = nlohmann::json::array();
  summary = Trainer(options).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kCheckpointFailed) << summary.BriefReport();
  EXPECT_NE(summary.message.find(path + ": metadata: expected an object"), std::string::npos)
      << summary.message;
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(TrainerTest, InvalidSamplesAndOptionsAreReportedWithoutTraining) {
  Dataset training = MakeNeighbourSumDataset(3, 90);
  training[2].targets.node.resize(2, training[2].graph.num_nodes());
  GraphNetwork network = GraphNetwork::CreateRandom(NeighbourSumConfig(), 91);
  TrainingSummary summary = Trainer(TrainerOptions()).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kInvalidInput);
  EXPECT_NE(summary.message.find("training sample 2: targets.node: expected shape 1x"),
            std::string::npos)
      << summary.message;
  TrainerOptions options;
  options.batch_size = 0;
  summary = Trainer(options).Train(training, nullptr, MseLoss(), &network);
  EXPECT_EQ(summary.termination, TrainingTermination::kInvalidInput);
  EXPECT_NE(summary.message.find("batch_size"), std::string::npos) << summary.message;
  EXPECT_EQ(summary.num_epochs, 0);
}

}  // namespace
}  // namespace gnn
