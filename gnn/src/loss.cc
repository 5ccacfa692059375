// The default mean-squared-error loss in normalised output units.
#include "gnn/loss.h"

namespace gnn {
namespace {

// weight * mean(((p - t) / norm)^2) and its gradient with respect to p.
double NormalisedMeanSquare(const Eigen::MatrixXd& prediction, const Eigen::MatrixXd& target,
                            const Eigen::VectorXd* norms, double weight,
                            Eigen::MatrixXd* gradient) {
  if (gradient != nullptr) gradient->setZero(prediction.rows(), prediction.cols());
  if (prediction.size() == 0) return 0.0;
  const Eigen::VectorXd inverse_norms = norms != nullptr
                                            ? Eigen::VectorXd(norms->cwiseInverse())
                                            : Eigen::VectorXd::Ones(prediction.rows()).eval();
  const Eigen::MatrixXd residual = (prediction - target).array().colwise() * inverse_norms.array();
  const double scale = weight / static_cast<double>(prediction.size());
  if (gradient != nullptr) {
    *gradient = (2.0 * scale) * (residual.array().colwise() * inverse_norms.array()).matrix();
  }
  return scale * residual.squaredNorm();
}

}  // namespace

double MseLoss::Evaluate(const GraphValues& prediction, const GraphValues& target,
                         const LossContext& context, GraphValues* gradient) const {
  return NormalisedMeanSquare(prediction.node, target.node, context.node_output_norms, node_weight_,
                              gradient != nullptr ? &gradient->node : nullptr) +
         NormalisedMeanSquare(prediction.edge, target.edge, context.edge_output_norms, edge_weight_,
                              gradient != nullptr ? &gradient->edge : nullptr);
}

}  // namespace gnn
