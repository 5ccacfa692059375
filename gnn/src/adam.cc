// The Adam update.
#include "gnn/adam.h"

#include <cmath>
#include <sstream>

namespace gnn {

bool AdamOptions::IsValid(std::string* error) const {
  std::ostringstream message;
  if (!(learning_rate > 0.0) || !std::isfinite(learning_rate)) {
    message << "learning_rate = " << learning_rate << ", expected finite and > 0";
  } else if (!(beta1 >= 0.0 && beta1 < 1.0)) {
    message << "beta1 = " << beta1 << ", expected in [0, 1)";
  } else if (!(beta2 >= 0.0 && beta2 < 1.0)) {
    message << "beta2 = " << beta2 << ", expected in [0, 1)";
  } else if (!(epsilon > 0.0)) {
    message << "epsilon = " << epsilon << ", expected > 0";
  } else if (!(weight_decay >= 0.0) || !std::isfinite(weight_decay)) {
    message << "weight_decay = " << weight_decay << ", expected finite and >= 0";
  }
  if (message.str().empty()) return true;
  if (error != nullptr) *error = message.str();
  return false;
}

Adam::Adam(const AdamOptions& options, Eigen::Index num_parameters)
    : options_(options),
      first_moment_(Eigen::VectorXd::Zero(num_parameters)),
      second_moment_(Eigen::VectorXd::Zero(num_parameters)) {}

void Adam::Step(const Eigen::VectorXd& gradient, Eigen::VectorXd* parameters,
                double learning_rate_scale) {
  ++num_steps_;
  const double b1 = options_.beta1;
  const double b2 = options_.beta2;
  first_moment_ = b1 * first_moment_ + (1.0 - b1) * gradient;
  second_moment_ = b2 * second_moment_ + (1.0 - b2) * gradient.cwiseAbs2();
  const double correction1 = 1.0 - std::pow(b1, num_steps_);
  const double correction2 = 1.0 - std::pow(b2, num_steps_);
  const double learning_rate = options_.learning_rate * learning_rate_scale;
  parameters->array() -=
      learning_rate * ((first_moment_.array() / correction1) /
                           ((second_moment_.array() / correction2).sqrt() + options_.epsilon) +
                       options_.weight_decay * parameters->array());
}

}  // namespace gnn
