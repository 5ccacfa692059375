// Names of the activation functions as written in model files.
#include "gnn/activation.h"

namespace gnn {

std::string_view ActivationName(Activation activation) {
  switch (activation) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kRelu:
      return "relu";
    case Activation::kTanh:
      return "tanh";
    case Activation::kSigmoid:
      return "sigmoid";
  }
  return "identity";
}

std::optional<Activation> ParseActivation(std::string_view name) {
  for (Activation activation :
       {Activation::kIdentity, Activation::kRelu, Activation::kTanh, Activation::kSigmoid}) {
    if (ActivationName(activation) == name) return activation;
  }
  return std::nullopt;
}

}  // namespace gnn
