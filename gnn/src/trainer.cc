// The training loop: per-sample gradients on worker threads, summed in sample order (so the
// result does not depend on the thread count), Adam steps, validation and early stopping.
#include "gnn/trainer.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <random>
#include <sstream>
#include <thread>

#include "gnn/backpropagation.h"
#include "gnn/model_file.h"

namespace gnn {
namespace {

// Buffers one worker thread keeps across mini-batches.
struct ThreadWorkspace {
  TrainingWorkspace training;
  GraphNetworkParameters<double> gradient;
};

struct SampleReference {
  const Sample* sample;
  int index;
  bool from_validation_set;
};

// Loss (and gradient, flattened) of every sample in `samples`, on num_threads threads. Thread t
// takes samples t, t + T, ...; each result goes to its own slot.
void EvaluateSamples(const GraphNetworkConfig& config,
                     const GraphNetworkParameters<double>& parameters, const Normalizer& normalizer,
                     const Loss& loss, const std::vector<SampleReference>& samples, int num_threads,
                     std::vector<ThreadWorkspace>* workspaces, std::vector<double>* losses,
                     std::vector<Eigen::VectorXd>* gradients) {
  const int count = static_cast<int>(samples.size());
  losses->assign(count, 0.0);
  if (gradients != nullptr && static_cast<int>(gradients->size()) < count) {
    gradients->resize(count);
  }
  const int num_workers = std::max(1, std::min(num_threads, count));
  if (static_cast<int>(workspaces->size()) < num_workers) workspaces->resize(num_workers);
  auto work = [&](int thread_index, int stride) {
    ThreadWorkspace& workspace = (*workspaces)[thread_index];
    GraphNetworkParameters<double>& gradient = workspace.gradient;
    if (gradients != nullptr && gradient.NumScalars() != parameters.NumScalars()) {
      gradient = ZeroParameters(config);
    }
    for (int i = thread_index; i < count; i += stride) {
      const SampleReference& reference = samples[i];
      if (gradients != nullptr) gradient.SetZero();
      LossContext context;
      context.sample_index = reference.index;
      context.from_validation_set = reference.from_validation_set;
      (*losses)[i] = EvaluateLossAndGradient(
          config, parameters, normalizer, reference.sample->graph, reference.sample->targets, loss,
          context, gradients != nullptr ? &gradient : nullptr, &workspace.training);
      if (gradients != nullptr) gradient.ToFlat(&(*gradients)[i]);
    }
  };
  if (num_workers == 1) {
    work(0, 1);
    return;
  }
  std::vector<std::thread> threads;
  for (int t = 1; t < num_workers; ++t) threads.emplace_back(work, t, num_workers);
  work(0, num_workers);
  for (std::thread& thread : threads) thread.join();
}

double MeanLoss(const GraphNetworkConfig& config, const GraphNetworkParameters<double>& parameters,
                const Normalizer& normalizer, const Loss& loss,
                const std::vector<SampleReference>& samples, int num_threads,
                std::vector<ThreadWorkspace>* workspaces) {
  std::vector<double> losses;
  EvaluateSamples(config, parameters, normalizer, loss, samples, num_threads, workspaces, &losses,
                  nullptr);
  double sum = 0.0;
  for (double value : losses) sum += value;
  return samples.empty() ? 0.0 : sum / static_cast<double>(samples.size());
}

// Fisher-Yates with the engine's raw output: the same order on every standard library.
void Shuffle(std::vector<SampleReference>* items, std::mt19937_64* engine) {
  for (size_t i = items->size(); i > 1; --i) {
    const size_t j = static_cast<size_t>((*engine)() % i);
    std::swap((*items)[i - 1], (*items)[j]);
  }
}

}  // namespace

std::string_view TrainingTerminationName(TrainingTermination termination) {
  switch (termination) {
    case TrainingTermination::kMaxEpochs:
      return "max_epochs";
    case TrainingTermination::kEarlyStopping:
      return "early_stopping";
    case TrainingTermination::kNonFiniteLoss:
      return "non_finite_loss";
    case TrainingTermination::kCheckpointFailed:
      return "checkpoint_failed";
    case TrainingTermination::kInvalidInput:
      return "invalid_input";
  }
  return "invalid_input";
}

bool TrainerOptions::IsValid(std::string* error) const {
  std::ostringstream message;
  if (max_num_epochs < 1) {
    message << "max_num_epochs = " << max_num_epochs << ", expected >= 1";
  } else if (batch_size < 1) {
    message << "batch_size = " << batch_size << ", expected >= 1";
  } else if (!adam.IsValid(error)) {
    return false;
  } else if (!(learning_rate_decay > 0.0 && learning_rate_decay <= 1.0)) {
    message << "learning_rate_decay = " << learning_rate_decay << ", expected in (0, 1]";
  } else if (!(validation_fraction >= 0.0 && validation_fraction < 1.0)) {
    message << "validation_fraction = " << validation_fraction << ", expected in [0, 1)";
  } else if (early_stopping_patience < 0) {
    message << "early_stopping_patience = " << early_stopping_patience << ", expected >= 0";
  } else if (!(early_stopping_min_relative_improvement >= 0.0 &&
               early_stopping_min_relative_improvement < 1.0)) {
    message << "early_stopping_min_relative_improvement = "
            << early_stopping_min_relative_improvement << ", expected in [0, 1)";
  } else if (!checkpoint_path.empty() && checkpoint_interval < 1) {
    message << "checkpoint_interval = " << checkpoint_interval
            << ", expected >= 1 when checkpoint_path is set";
  } else if (num_threads < 1) {
    message << "num_threads = " << num_threads << ", expected >= 1";
  }
  if (message.str().empty()) return true;
  if (error != nullptr) *error = message.str();
  return false;
}

bool ValidateSamples(const GraphNetwork& network, const Dataset& samples, std::string* error) {
  const GraphNetworkConfig& config = network.config();
  for (size_t i = 0; i < samples.size(); ++i) {
    const Sample& sample = samples[i];
    std::string graph_error;
    std::ostringstream message;
    if (!ValidateGraph(network, sample.graph, &graph_error)) {
      message << "sample " << i << ": " << graph_error;
    } else if (sample.targets.node.rows() != config.node_output_size ||
               sample.targets.node.cols() != sample.graph.num_nodes()) {
      message << "sample " << i << ": targets.node: expected shape " << config.node_output_size
              << "x" << sample.graph.num_nodes() << ", found " << sample.targets.node.rows() << "x"
              << sample.targets.node.cols();
    } else if (sample.targets.edge.rows() != config.edge_output_size ||
               sample.targets.edge.cols() != sample.graph.num_edges()) {
      message << "sample " << i << ": targets.edge: expected shape " << config.edge_output_size
              << "x" << sample.graph.num_edges() << ", found " << sample.targets.edge.rows() << "x"
              << sample.targets.edge.cols();
    } else if (!sample.targets.node.allFinite() || !sample.targets.edge.allFinite()) {
      message << "sample " << i << ": targets not finite";
    }
    if (!message.str().empty()) {
      if (error != nullptr) *error = message.str();
      return false;
    }
  }
  return true;
}

std::string TrainingSummary::BriefReport() const {
  std::ostringstream report;
  report << "Training: " << TrainingTerminationName(termination) << " after " << num_epochs
         << " epochs (" << num_steps << " steps, " << num_training_samples << " training / "
         << num_validation_samples << " validation samples), best loss " << best_loss
         << " at epoch " << best_epoch << ", " << std::fixed << std::setprecision(2)
         << time_in_seconds << " s";
  if (!message.empty()) report << ": " << message;
  return report.str();
}

std::string TrainingSummary::FullReport() const {
  std::ostringstream report;
  report << BriefReport() << "\n epoch   train_loss   validation_loss\n";
  for (size_t e = 0; e < train_loss.size(); ++e) {
    report << std::setw(6) << e + 1 << "   " << std::setw(11) << std::setprecision(5)
           << std::scientific << train_loss[e] << "   ";
    if (e < validation_loss.size()) report << std::setw(11) << validation_loss[e];
    report << "\n";
  }
  return report.str();
}

TrainingSummary Trainer::Train(const Dataset& training, const Dataset* validation, const Loss& loss,
                               GraphNetwork* network) const {
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  TrainingSummary summary;
  std::string error;
  if (!options_.IsValid(&error)) {
    summary.message = "TrainerOptions: " + error;
    return summary;
  }
  if (training.empty()) {
    summary.message = "no training samples";
    return summary;
  }
  if (!ValidateSamples(*network, training, &error)) {
    summary.message = "training " + error;
    return summary;
  }
  if (validation != nullptr && !ValidateSamples(*network, *validation, &error)) {
    summary.message = "validation " + error;
    return summary;
  }

  std::mt19937_64 engine(options_.seed);
  std::vector<SampleReference> train_samples;
  std::vector<SampleReference> validation_samples;
  for (size_t i = 0; i < training.size(); ++i) {
    train_samples.push_back({&training[i], static_cast<int>(i), false});
  }
  if (validation != nullptr) {
    for (size_t i = 0; i < validation->size(); ++i) {
      validation_samples.push_back({&(*validation)[i], static_cast<int>(i), true});
    }
  } else if (options_.validation_fraction > 0.0) {
    Shuffle(&train_samples, &engine);
    const size_t num_validation = static_cast<size_t>(
        std::floor(options_.validation_fraction * static_cast<double>(train_samples.size())));
    if (num_validation >= train_samples.size()) {
      summary.message = "validation_fraction leaves no training samples";
      return summary;
    }
    validation_samples.assign(train_samples.end() - num_validation, train_samples.end());
    train_samples.resize(train_samples.size() - num_validation);
  }
  summary.num_training_samples = static_cast<int>(train_samples.size());
  summary.num_validation_samples = static_cast<int>(validation_samples.size());

  if (options_.fit_normalizer) {
    Normalizer normalizer = network->normalizer();
    std::vector<const Graph*> graphs;
    std::vector<const GraphValues*> targets;
    for (const SampleReference& reference : train_samples) {
      graphs.push_back(&reference.sample->graph);
      targets.push_back(&reference.sample->targets);
    }
    normalizer.Fit(graphs, targets);
    if (!network->SetNormalizer(normalizer, &error)) {
      summary.message = "fitted normalizer: " + error;
      return summary;
    }
  }
  const GraphNetworkConfig& config = network->config();
  const Normalizer& normalizer = network->normalizer();
  GraphNetworkParameters<double> parameters = network->parameters().Cast<double>();
  Eigen::VectorXd flat_parameters;
  parameters.ToFlat(&flat_parameters);
  Eigen::VectorXd best_parameters = flat_parameters;
  Adam adam(options_.adam, flat_parameters.size());
  std::vector<double> losses;
  std::vector<Eigen::VectorXd> gradients;
  std::vector<ThreadWorkspace> workspaces;
  std::vector<SampleReference> batch;
  Eigen::VectorXd gradient(flat_parameters.size());
  double learning_rate_scale = 1.0;
  int epochs_without_improvement = 0;
  const bool has_validation = !validation_samples.empty();
  summary.termination = TrainingTermination::kMaxEpochs;

  for (int epoch = 1; epoch <= options_.max_num_epochs; ++epoch) {
    Shuffle(&train_samples, &engine);
    double loss_sum = 0.0;
    bool finite = true;
    for (size_t first = 0; first < train_samples.size() && finite; first += options_.batch_size) {
      const size_t last = std::min(train_samples.size(), first + options_.batch_size);
      batch.assign(train_samples.begin() + first, train_samples.begin() + last);
      EvaluateSamples(config, parameters, normalizer, loss, batch, options_.num_threads,
                      &workspaces, &losses, &gradients);
      gradient.setZero();
      double batch_loss = 0.0;
      for (size_t i = 0; i < batch.size(); ++i) {
        batch_loss += losses[i];
        gradient += gradients[i];
      }
      gradient /= static_cast<double>(batch.size());
      if (!std::isfinite(batch_loss) || !gradient.allFinite()) {
        finite = false;
        break;
      }
      loss_sum += batch_loss;
      adam.Step(gradient, &flat_parameters, learning_rate_scale);
      parameters.FromFlat(flat_parameters);
      ++summary.num_steps;
    }
    if (!finite) {
      summary.termination = TrainingTermination::kNonFiniteLoss;
      summary.message = "non-finite loss or gradient in epoch " + std::to_string(epoch);
      break;
    }
    summary.num_epochs = epoch;
    const double train_loss = loss_sum / static_cast<double>(train_samples.size());
    summary.train_loss.push_back(train_loss);
    double monitored = train_loss;
    if (has_validation) {
      monitored = MeanLoss(config, parameters, normalizer, loss, validation_samples,
                           options_.num_threads, &workspaces);
      summary.validation_loss.push_back(monitored);
    }
    if (options_.progress_callback) {
      options_.progress_callback({epoch, train_loss, has_validation ? monitored : -1.0, elapsed()});
    }
    if (!std::isfinite(monitored)) {
      summary.termination = TrainingTermination::kNonFiniteLoss;
      summary.message = "non-finite validation loss in epoch " + std::to_string(epoch);
      break;
    }
    if (summary.best_epoch < 0 ||
        monitored < summary.best_loss * (1.0 - options_.early_stopping_min_relative_improvement)) {
      summary.best_loss = monitored;
      summary.best_epoch = epoch;
      best_parameters = flat_parameters;
      epochs_without_improvement = 0;
    } else {
      ++epochs_without_improvement;
    }
    if (!options_.checkpoint_path.empty() && epoch % options_.checkpoint_interval == 0) {
      GraphNetwork checkpoint = *network;
      nlohmann::json& metadata = *checkpoint.mutable_metadata();
      // SaveModel names metadata that is not an object; operator[] would throw on it.
      if (metadata.is_object()) metadata["checkpoint_epoch"] = epoch;
      if (!checkpoint.SetParameters(parameters.Cast<float>(), &error) ||
          !SaveModel(checkpoint, options_.checkpoint_path, &error)) {
        summary.termination = TrainingTermination::kCheckpointFailed;
        summary.message = error;
        break;
      }
    }
    if (options_.early_stopping_patience > 0 &&
        epochs_without_improvement >= options_.early_stopping_patience) {
      summary.termination = TrainingTermination::kEarlyStopping;
      summary.message =
          "no improvement for " + std::to_string(epochs_without_improvement) + " epochs";
      break;
    }
    learning_rate_scale *= options_.learning_rate_decay;
  }
  if (options_.restore_best_parameters ||
      summary.termination == TrainingTermination::kNonFiniteLoss) {
    // After a non-finite loss the current weights are unusable: always go back to the best.
    parameters.FromFlat(best_parameters);
  }
  // Finite double weights beyond the float range become infinite: a numerical outcome, reported
  // in the summary with the network left as it was.
  if (!network->SetParameters(parameters.Cast<float>(), &error)) {
    summary.termination = TrainingTermination::kNonFiniteLoss;
    summary.message = "trained weights do not fit float32: " + error;
  }
  summary.time_in_seconds = elapsed();
  return summary;
}

}  // namespace gnn
