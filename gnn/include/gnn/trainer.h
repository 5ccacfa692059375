// Mini-batch training of a GraphNetwork with Adam and a pluggable loss: normaliser fitting,
// seeded shuffling, train/validation split, early stopping, checkpoints, and threads over the
// samples of a mini-batch with results independent of the thread count.
#ifndef GNN_TRAINER_H_
#define GNN_TRAINER_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "gnn/adam.h"
#include "gnn/graph.h"
#include "gnn/graph_network.h"
#include "gnn/loss.h"

namespace gnn {

/// One training sample: a graph with raw features and its target outputs (physical units).
struct Sample {
  Graph graph;
  GraphValues targets;  ///< node: d_v_out x n, edge: d_e_out x m.
};
/// A data set: samples of any sizes.
using Dataset = std::vector<Sample>;

/// What the progress callback receives after each epoch.
struct EpochReport {
  int epoch = 0;                ///< 1-based.
  double train_loss = -1;       ///< Mean sample loss over the epoch.
  double validation_loss = -1;  ///< -1 without a validation set.
  double elapsed_seconds = 0;   ///< Since the start of training.
};

/// Training settings. Defaults follow the paper where it states them (Adam, learning rate 1e-3).
struct TrainerOptions {
  int max_num_epochs = 100;          ///< >= 1.
  int batch_size = 16;               ///< Samples per Adam step, >= 1.
  AdamOptions adam;                  ///< learning rate, betas, epsilon, weight decay.
  double learning_rate_decay = 1.0;  ///< Per-epoch factor on the learning rate, in (0, 1].
  uint64_t seed = 0;                 ///< Shuffling and the validation split.
  /// Fraction of the samples held out for validation when no explicit validation set is given.
  double validation_fraction = 0.0;  ///< In [0, 1).
  /// Stop after this many epochs without a lower validation loss (training loss without a
  /// validation set); 0 disables early stopping.
  int early_stopping_patience = 0;
  /// An epoch improves only if its loss is below best * (1 - this), in [0, 1).
  double early_stopping_min_relative_improvement = 0.0;
  bool restore_best_parameters = true;  ///< End with the weights of the best epoch.
  std::string checkpoint_path;          ///< Empty: no checkpoints.
  int checkpoint_interval = 0;          ///< Save every this many epochs (> 0 with a path).
  int num_threads = 2;                  ///< Threads over the samples of a mini-batch, >= 1.
  /// Fit input mean/std and output norms on the training samples before training (keeps the
  /// network normaliser's log10 flags). Off: use the network's normaliser as it is.
  bool fit_normalizer = true;
  std::function<void(const EpochReport&)> progress_callback;  ///< Called after every epoch.

  bool IsValid(std::string* error) const;
};

/// Why training stopped.
enum class TrainingTermination {
  kMaxEpochs,         ///< Ran max_num_epochs.
  kEarlyStopping,     ///< No improvement for early_stopping_patience epochs.
  kNonFiniteLoss,     ///< A mini-batch loss or gradient was NaN or infinite, or the trained
                      ///< weights overflow float32 (the network then keeps its old weights).
  kCheckpointFailed,  ///< A checkpoint could not be written.
  kInvalidInput,      ///< Options, samples or the fitted normaliser invalid; nothing was trained.
};
std::string_view TrainingTerminationName(TrainingTermination termination);

/// The result of a training run. Losses are the loss's own units (MseLoss: normalised).
struct TrainingSummary {
  TrainingTermination termination = TrainingTermination::kInvalidInput;
  std::string message;
  std::vector<double> train_loss;       ///< Per epoch.
  std::vector<double> validation_loss;  ///< Per epoch; empty without a validation set.
  int num_epochs = 0;
  int num_steps = 0;      ///< Adam steps.
  int best_epoch = -1;    ///< 1-based epoch of the lowest monitored loss.
  double best_loss = -1;  ///< Lowest validation (or training) loss.
  double time_in_seconds = -1;
  int num_training_samples = 0;
  int num_validation_samples = 0;

  /// One line: termination, epochs, best loss and time.
  std::string BriefReport() const;
  /// A table of the loss per epoch.
  std::string FullReport() const;
};

/// Trains a GraphNetwork in double precision (the network's float weights are the start and
/// receive the result). Deterministic for a given seed, whatever num_threads is.
class Trainer {
 public:
  explicit Trainer(const TrainerOptions& options) : options_(options) {}

  /// Trains `network` on `training` (validated: graph shapes, target shapes, finiteness), using
  /// `validation` if not null, else a seeded split of validation_fraction of `training`.
  /// LossContext::sample_index is the index in the data set the sample came from.
  TrainingSummary Train(const Dataset& training, const Dataset* validation, const Loss& loss,
                        GraphNetwork* network) const;

 private:
  TrainerOptions options_;
};

/// Checks every sample against the network (ValidateGraph, target shapes, finite targets).
bool ValidateSamples(const GraphNetwork& network, const Dataset& samples, std::string* error);

}  // namespace gnn

#endif  // GNN_TRAINER_H_
