// Per-feature normalisation: inputs are standardised (optionally after log10, for quantities such
// as Young's modulus that span orders of magnitude), outputs are scaled by recorded max-abs norms
// so the network predicts output / norm in [-1, 1] (the paper's "relative correction values").
#ifndef GNN_NORMALIZER_H_
#define GNN_NORMALIZER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gnn/graph.h"

namespace gnn {

/// One input feature's transform: x' = (f(x) - mean) / std with f = log10 if log10 is set.
struct FeatureTransform {
  bool log10 = false;
  double mean = 0.0;
  double std = 1.0;  ///< > 0.
  bool operator==(const FeatureTransform&) const = default;
};

/// Input standardisation and output norms of a network.
struct Normalizer {
  std::vector<FeatureTransform> node_inputs;  ///< d_v entries.
  std::vector<FeatureTransform> edge_inputs;  ///< d_e entries.
  Eigen::VectorXd node_output_norms;          ///< d_v_out entries, > 0.
  Eigen::VectorXd edge_output_norms;          ///< d_e_out entries, > 0.

  /// The identity normaliser for the given sizes (mean 0, std 1, norms 1, no log10).
  static Normalizer Identity(int node_input_size, int edge_input_size, int node_output_size,
                             int edge_output_size);

  /// Sets mean/std of every input feature (keeping each feature's log10 flag) and the max-abs
  /// norm of every output component from the samples. A constant feature gets std 1; an output
  /// that is zero everywhere gets norm 1. Sizes must match this normaliser's; log10 features must
  /// be > 0 (both are checked by the caller through ValidateSamples / ValidateGraph).
  void Fit(const std::vector<const Graph*>& graphs, const std::vector<const GraphValues*>& targets);

  /// Writes the standardised features of `raw` (d x n) into `standardised` (d x n).
  template <typename Scalar, typename RawDerived, typename OutDerived>
  static void StandardiseInputs(const std::vector<FeatureTransform>& transforms,
                                const Eigen::MatrixBase<RawDerived>& raw,
                                Eigen::MatrixBase<OutDerived>& standardised);

  /// True if sizes match the given sizes and every value is finite with std > 0 and norms > 0.
  bool IsValid(int node_input_size, int edge_input_size, int node_output_size, int edge_output_size,
               std::string* error) const;

  bool operator==(const Normalizer&) const = default;
};

template <typename Scalar, typename RawDerived, typename OutDerived>
void Normalizer::StandardiseInputs(const std::vector<FeatureTransform>& transforms,
                                   const Eigen::MatrixBase<RawDerived>& raw,
                                   Eigen::MatrixBase<OutDerived>& standardised) {
  for (int f = 0; f < static_cast<int>(transforms.size()); ++f) {
    const FeatureTransform& t = transforms[f];
    const Scalar mean = static_cast<Scalar>(t.mean);
    const Scalar inverse_std = static_cast<Scalar>(1.0 / t.std);
    if (t.log10) {
      standardised.row(f) =
          ((raw.row(f).template cast<Scalar>().array().log10() - mean) * inverse_std).matrix();
    } else {
      standardised.row(f) =
          ((raw.row(f).template cast<Scalar>().array() - mean) * inverse_std).matrix();
    }
  }
}

}  // namespace gnn

#endif  // GNN_NORMALIZER_H_
