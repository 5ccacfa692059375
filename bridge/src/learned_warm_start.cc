// The learned warm start: encode, infer, decode, each timed; failures fall back to zero.
#include "bridge/learned_warm_start.h"

#include <chrono>
#include <optional>
#include <utility>

#include "gnn/model_file.h"

namespace bridge {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

LearnedWarmStart::LearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                                   std::shared_ptr<GraphEncoding> encoding)
    : network_(std::move(network)), encoding_(std::move(encoding)) {}

void LearnedWarmStart::DoPredictGuess(const warmstart::LinearOperator& op,
                                      const warmstart::Vector& rhs, warmstart::Vector* guess) {
  auto start = std::chrono::steady_clock::now();
  std::string error;
  const bool encoded = encoding_->Encode(op, rhs, &graph_, &error) &&
                       gnn::ValidateGraph(*network_, graph_, &error);
  statistics_.encode_seconds += SecondsSince(start);
  if (!encoded) {
    ++statistics_.num_encoding_failures;
    statistics_.last_error = error;
    return;  // the zero guess
  }
  start = std::chrono::steady_clock::now();
  network_->Predict(graph_, &workspace_, &outputs_, encoding_->EdgeInputsUnchanged());
  statistics_.inference_seconds += SecondsSince(start);
  ++statistics_.num_inferences;
  start = std::chrono::steady_clock::now();
  encoding_->Decode(outputs_, op, rhs, guess);
  statistics_.decode_seconds += SecondsSince(start);
}

void LearnedWarmStart::DoObserveSolution(const warmstart::LinearOperator& op,
                                         const warmstart::Vector& rhs,
                                         const warmstart::Vector& solution) {
  encoding_->Observe(op, rhs, solution);
}

void LearnedWarmStart::DoReset() {
  encoding_->Reset();
  workspace_.InvalidateEdgeCache();
}

bool NetworkFitsShape(const gnn::GraphNetwork& network, const EncodingShape& shape,
                      std::string* error) {
  const gnn::GraphNetworkConfig& config = network.config();
  auto check = [&](const char* name, int expected, int found) {
    if (expected == found) return true;
    if (error != nullptr) {
      *error = std::string("model ") + name + " is " + std::to_string(found) +
               ", the encoding needs " + std::to_string(expected);
    }
    return false;
  };
  return check("node_input_size", shape.node_inputs, config.node_input_size) &&
         check("edge_input_size", shape.edge_inputs, config.edge_input_size) &&
         check("node_output_size", shape.node_outputs, config.node_output_size) &&
         check("edge_output_size", shape.edge_outputs, config.edge_output_size);
}

std::shared_ptr<const gnn::GraphNetwork> LoadNetworkFor(const std::string& path,
                                                        const EncodingShape& shape,
                                                        std::string* error) {
  std::optional<gnn::GraphNetwork> network;
  std::string load_error;
  if (!gnn::LoadModel(path, &network, &load_error)) {
    if (error != nullptr) *error = load_error;
    return nullptr;
  }
  std::string shape_error;
  if (!NetworkFitsShape(*network, shape, &shape_error)) {
    if (error != nullptr) *error = path + ": " + shape_error;
    return nullptr;
  }
  return std::make_shared<const gnn::GraphNetwork>(std::move(*network));
}

}  // namespace bridge
