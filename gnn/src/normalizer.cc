// Fitting and validation of the per-feature normaliser.
#include "gnn/normalizer.h"

#include <cmath>
#include <sstream>

namespace gnn {
namespace {

void FitTransforms(const std::vector<const Eigen::MatrixXf*>& features,
                   std::vector<FeatureTransform>* transforms) {
  for (size_t f = 0; f < transforms->size(); ++f) {
    FeatureTransform& t = (*transforms)[f];
    double sum = 0.0;
    double sum_of_squares = 0.0;
    int64_t count = 0;
    for (const Eigen::MatrixXf* matrix : features) {
      for (Eigen::Index j = 0; j < matrix->cols(); ++j) {
        double value = (*matrix)(f, j);
        if (t.log10) value = std::log10(value);
        sum += value;
        sum_of_squares += value * value;
        ++count;
      }
    }
    if (count == 0) {
      t.mean = 0.0;
      t.std = 1.0;
      continue;
    }
    t.mean = sum / count;
    const double variance = std::max(0.0, sum_of_squares / count - t.mean * t.mean);
    // A (numerically) constant feature carries no information; std 1 keeps it at zero.
    constexpr double kMinRelativeStd = 1e-12;
    const double std_value = std::sqrt(variance);
    t.std = std_value > kMinRelativeStd * std::max(1.0, std::abs(t.mean)) ? std_value : 1.0;
  }
}

void FitNorms(const std::vector<const Eigen::MatrixXd*>& values, Eigen::VectorXd* norms) {
  norms->setZero();
  for (const Eigen::MatrixXd* matrix : values) {
    if (matrix->cols() == 0) continue;
    *norms = norms->cwiseMax(matrix->cwiseAbs().rowwise().maxCoeff());
  }
  for (Eigen::Index i = 0; i < norms->size(); ++i) {
    if (!((*norms)(i) > 0.0)) (*norms)(i) = 1.0;
  }
}

bool CheckTransforms(const std::vector<FeatureTransform>& transforms, int expected_size,
                     const char* key, std::string* error) {
  std::ostringstream message;
  if (static_cast<int>(transforms.size()) != expected_size) {
    message << "normalizer." << key << ": expected " << expected_size << " entries, found "
            << transforms.size();
  } else {
    for (size_t f = 0; f < transforms.size(); ++f) {
      if (!std::isfinite(transforms[f].mean) || !std::isfinite(transforms[f].std) ||
          !(transforms[f].std > 0.0)) {
        message << "normalizer." << key << "[" << f << "]: mean " << transforms[f].mean << ", std "
                << transforms[f].std << " (expected finite with std > 0)";
        break;
      }
    }
  }
  if (message.str().empty()) return true;
  if (error != nullptr) *error = message.str();
  return false;
}

bool CheckNorms(const Eigen::VectorXd& norms, int expected_size, const char* key,
                std::string* error) {
  std::ostringstream message;
  if (norms.size() != expected_size) {
    message << "normalizer." << key << ": expected " << expected_size << " entries, found "
            << norms.size();
  } else {
    for (Eigen::Index i = 0; i < norms.size(); ++i) {
      if (!std::isfinite(norms(i)) || !(norms(i) > 0.0)) {
        message << "normalizer." << key << "[" << i << "] = " << norms(i)
                << " (expected finite and > 0)";
        break;
      }
    }
  }
  if (message.str().empty()) return true;
  if (error != nullptr) *error = message.str();
  return false;
}

}  // namespace

Normalizer Normalizer::Identity(int node_input_size, int edge_input_size, int node_output_size,
                                int edge_output_size) {
  Normalizer normalizer;
  normalizer.node_inputs.resize(node_input_size);
  normalizer.edge_inputs.resize(edge_input_size);
  normalizer.node_output_norms = Eigen::VectorXd::Ones(node_output_size);
  normalizer.edge_output_norms = Eigen::VectorXd::Ones(edge_output_size);
  return normalizer;
}

void Normalizer::Fit(const std::vector<const Graph*>& graphs,
                     const std::vector<const GraphValues*>& targets) {
  std::vector<const Eigen::MatrixXf*> node_features;
  std::vector<const Eigen::MatrixXf*> edge_features;
  for (const Graph* graph : graphs) {
    node_features.push_back(&graph->node_features);
    edge_features.push_back(&graph->edge_features);
  }
  FitTransforms(node_features, &node_inputs);
  FitTransforms(edge_features, &edge_inputs);
  std::vector<const Eigen::MatrixXd*> node_targets;
  std::vector<const Eigen::MatrixXd*> edge_targets;
  for (const GraphValues* target : targets) {
    node_targets.push_back(&target->node);
    edge_targets.push_back(&target->edge);
  }
  FitNorms(node_targets, &node_output_norms);
  FitNorms(edge_targets, &edge_output_norms);
}

bool Normalizer::IsValid(int node_input_size, int edge_input_size, int node_output_size,
                         int edge_output_size, std::string* error) const {
  return CheckTransforms(node_inputs, node_input_size, "node_inputs", error) &&
         CheckTransforms(edge_inputs, edge_input_size, "edge_inputs", error) &&
         CheckNorms(node_output_norms, node_output_size, "node_output_norms", error) &&
         CheckNorms(edge_output_norms, edge_output_size, "edge_output_norms", error);
}

}  // namespace gnn
