// The Adam optimiser (Kingma and Ba 2015) on a flat parameter vector, with optional decoupled
// weight decay (AdamW, Loshchilov and Hutter 2019).
#ifndef GNN_ADAM_H_
#define GNN_ADAM_H_

#include <Eigen/Core>
#include <string>

namespace gnn {

/// Adam settings; the defaults are the paper's (learning rate 1e-3) and Adam's usual betas.
struct AdamOptions {
  double learning_rate = 1e-3;  ///< > 0.
  double beta1 = 0.9;           ///< in [0, 1).
  double beta2 = 0.999;         ///< in [0, 1).
  double epsilon = 1e-8;        ///< > 0.
  double weight_decay = 0.0;    ///< >= 0; decoupled: p -= learning_rate * weight_decay * p.
  bool IsValid(std::string* error) const;
};

/// Adam state for one parameter vector of fixed size.
class Adam {
 public:
  Adam(const AdamOptions& options, Eigen::Index num_parameters);
  /// One step: parameters -= lr * (m_hat / (sqrt(v_hat) + eps) + weight_decay * parameters).
  /// `learning_rate_scale` multiplies the learning rate (learning-rate decay).
  void Step(const Eigen::VectorXd& gradient, Eigen::VectorXd* parameters,
            double learning_rate_scale = 1.0);
  int num_steps() const { return num_steps_; }

 private:
  AdamOptions options_;
  Eigen::VectorXd first_moment_;
  Eigen::VectorXd second_moment_;
  int num_steps_ = 0;
};

}  // namespace gnn

#endif  // GNN_ADAM_H_
