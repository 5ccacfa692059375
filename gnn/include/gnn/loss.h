// The training loss interface: a value and its gradient with respect to the network's outputs
// (in physical units), per sample, so a caller can supply any loss (for example the rod warm
// start's energy norm (y - y*)' S (y - y*) with a sparse S it stores per sample).
#ifndef GNN_LOSS_H_
#define GNN_LOSS_H_

#include <Eigen/Core>

#include "gnn/graph.h"

namespace gnn {

/// What a loss may need besides prediction and target.
struct LossContext {
  int sample_index = -1;             ///< Index of the sample in the data set it came from.
  bool from_validation_set = false;  ///< True if that data set is the explicit validation set.
  const Eigen::VectorXd* node_output_norms = nullptr;  ///< The normaliser's output norms.
  const Eigen::VectorXd* edge_output_norms = nullptr;
};

/// A per-sample loss. Implementations must be thread-safe for concurrent const calls (the trainer
/// evaluates samples of a mini-batch on several threads) and deterministic.
class Loss {
 public:
  virtual ~Loss() = default;
  /// Returns the loss of one sample. prediction and target are in physical units (the network's
  /// tanh output times the norms). If `gradient` is not null, sets it to d loss / d prediction
  /// with the shapes of `prediction`. A non-finite value stops training (TrainingSummary).
  virtual double Evaluate(const GraphValues& prediction, const GraphValues& target,
                          const LossContext& context, GraphValues* gradient) const = 0;
};

/// Mean squared error in normalised units:
///   node_weight * mean over node components of ((y - y*) / norm)^2
/// + edge_weight * mean over edge components of ((y - y*) / norm)^2
/// (a term is 0 when it has no components). The default loss of the trainer.
class MseLoss final : public Loss {
 public:
  explicit MseLoss(double node_weight = 1.0, double edge_weight = 1.0)
      : node_weight_(node_weight), edge_weight_(edge_weight) {}
  double Evaluate(const GraphValues& prediction, const GraphValues& target,
                  const LossContext& context, GraphValues* gradient) const override;

 private:
  double node_weight_;
  double edge_weight_;
};

}  // namespace gnn

#endif  // GNN_LOSS_H_
