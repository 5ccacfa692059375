// The element-wise activation functions of the MLP layers, their names in model files, and their
// derivatives written in terms of the activation's output (so backpropagation stores outputs only).
#ifndef GNN_ACTIVATION_H_
#define GNN_ACTIVATION_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>

namespace gnn {

/// Element-wise activation of one MLP layer. Every derivative is a function of the output y.
enum class Activation {
  kIdentity,  ///< y = x
  kRelu,      ///< y = max(x, 0)
  kTanh,      ///< y = tanh(x)
  kSigmoid,   ///< y = 1 / (1 + exp(-x))
};

/// The name used in model files: "identity", "relu", "tanh", "sigmoid".
std::string_view ActivationName(Activation activation);

/// Parses a name written by ActivationName; std::nullopt for an unknown name.
std::optional<Activation> ParseActivation(std::string_view name);

/// Applies `activation` in place to every coefficient of `values`.
template <typename Derived>
void ApplyActivation(Activation activation, Eigen::MatrixBase<Derived>& values) {
  using Scalar = typename Derived::Scalar;
  switch (activation) {
    case Activation::kIdentity:
      break;
    case Activation::kRelu:
      values = values.cwiseMax(Scalar(0));
      break;
    case Activation::kTanh:
      values = values.array().tanh().matrix();
      break;
    case Activation::kSigmoid:
      values = (Scalar(1) / (Scalar(1) + (-values.array()).exp())).matrix();
      break;
  }
}

/// Multiplies `gradient` in place by the activation's derivative, given the activation's output.
template <typename Derived, typename OutputDerived>
void MultiplyByActivationDerivative(Activation activation,
                                    const Eigen::MatrixBase<OutputDerived>& output,
                                    Eigen::MatrixBase<Derived>& gradient) {
  using Scalar = typename Derived::Scalar;
  switch (activation) {
    case Activation::kIdentity:
      break;
    case Activation::kRelu:
      gradient = (output.array() > Scalar(0)).select(gradient, Scalar(0));
      break;
    case Activation::kTanh:
      gradient = gradient.cwiseProduct((Scalar(1) - output.array().square()).matrix());
      break;
    case Activation::kSigmoid:
      gradient = gradient.cwiseProduct((output.array() * (Scalar(1) - output.array())).matrix());
      break;
  }
}

}  // namespace gnn

#endif  // GNN_ACTIVATION_H_
