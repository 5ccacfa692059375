// The graph network (COPINGNet, "Accurately Solving Rod Dynamics with Graph Learning", NeurIPS
// 2021, Section 3.2) for float32 inference on any graph: encode, M GN-blocks, decode, tanh, times
// the recorded output norms; optionally multilevel (a graph U-Net over coarsened copies of the
// graph, so that information crosses the whole graph). This is the main header of the gnn library.
//
// Design note
// -----------
// Stages of one Predict call on a graph (or a batch concatenated by BatchGraphs) of n nodes and m
// edges, l = latent size:
//   1. standardise the raw inputs (Normalizer: (log10?(x) - mean) / std)
//   2. encode: V = MLP_node_enc(x_v) (l x n), E = MLP_edge_enc(x_e) (l x m); E may be reused from
//      the workspace when the edge inputs are constant (the paper's cached encoded edges)
//   3. for each of the M blocks: E' = MLP_edge([E; V_sender; V_receiver]),
//      A_i = sum (or mean) of E'_j over edges j with receiver i, V' = MLP_node([V; A]),
//      then E += E', V += V' (residual) or E = E', V = V'
//   3b. multilevel (config.max_num_levels > 0, a graph U-Net): down the graph's hierarchy
//      (graph_hierarchy.h, cached in the workspace by structure) restrict V and E to each coarse
//      level by the mean and run the shared coarse blocks there; back up, V_finer +=
//      MLP_prolongation([V_finer; V_parent]) and run the shared up blocks on the finer level
//   4. decode: y_v = tanh(MLP_node_dec(V)) .* node_norms, y_e = tanh(MLP_edge_dec(E)) .* edge_norms
// Layout: every feature matrix is d x count, column-major, so every layer is one matrix product
// over all nodes or edges (W * X + b).
// The first edge-MLP layer is split by input block: [W_s; W_r] * V is computed once per node and
// its two halves are gathered per edge, instead of building the 3l x m concatenation (see
// docs/gnn.md). The node MLP input [V; A] is one 2l x n buffer, so its first layer is one product.
// Aggregation is a scatter-add over receivers in edge order (deterministic).
// Kernels: by default the fused float kernels of gnn/src/internal/dense_kernel.h. Each layer is a
// register-blocked product over tiles of 96 columns (intermediates stay in L1) whose accumulators
// start from the bias, or for an edge's first layer from its gathered sender and receiver
// projections, and whose epilogue applies ReLU and stores, or adds the result to the edge and to
// its receiver's aggregate, or to the node state (residual), while it is in registers; inputs are
// read in place (no packing), weights are padded to the SIMD width once per network. The first
// implementation (Eigen GEMMs over chunks of kChunkColumns, then separate bias, activation, gather
// and scatter passes) stays selectable for tests and benchmarks
// (InferenceWorkspace::UseReferenceKernels); the two agree within float rounding.
// Memory: all buffers live in an InferenceWorkspace that grows to the largest graph seen and is
// never shrunk, so after the first call of a given size Predict does no heap allocation (for a
// multilevel network: of a given structure; a new structure is coarsened again, which allocates).
// Errors: nothing in gnn throws. Input (architectures, weights, normalisers, model files, graphs)
// is checked at the boundary (Create, SetParameters, SetNormalizer, LoadModel, ValidateGraph,
// TryPredict), which returns false with what is wrong and where (key, expected, found) and leaves
// its outputs untouched. A broken precondition is a bug: an always-on check aborts with file, line
// and message (CreateRandom on an invalid config), or a debug-only assert in the hot path
// (Predict on a graph that ValidateGraph rejects). Predict on a validated graph is noexcept.
// Training runs in double through a separate pass that stores activations
// (backpropagation.h); the tests check both passes agree.
#ifndef GNN_GRAPH_NETWORK_H_
#define GNN_GRAPH_NETWORK_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gnn/graph.h"
#include "gnn/graph_hierarchy.h"
#include "gnn/graph_network_config.h"
#include "gnn/network_parameters.h"
#include "gnn/normalizer.h"

namespace gnn {

class GraphNetwork;
namespace internal {
struct PackedNetwork;
}  // namespace internal

/// Columns per GEMM chunk of the reference kernels (InferenceWorkspace::UseReferenceKernels).
inline constexpr int kChunkColumns = 256;

/// Preallocated buffers of GraphNetwork::Predict, sized on first use (grown, never shrunk). One
/// workspace per thread; it also holds the cached encoded edges. Not thread-safe.
class InferenceWorkspace {
 public:
  InferenceWorkspace() = default;

  /// Allocates for graphs of up to num_nodes / num_edges so later calls do not allocate.
  void Reserve(const GraphNetworkConfig& config, int num_nodes, int num_edges);
  /// Forgets the cached encoded edges (the next Predict encodes them again).
  void InvalidateEdgeCache() { cached_num_edges_ = -1; }
  /// For tests and benchmarks: true runs the first implementation's kernels (Eigen GEMMs over
  /// chunks, then separate bias, activation, gather and scatter passes) instead of the fused ones
  /// (the default). Both agree within float rounding; neither allocates after warm-up.
  void UseReferenceKernels(bool use) { use_reference_kernels_ = use; }

 private:
  friend class GraphNetwork;
  Eigen::MatrixXf node_inputs_;        // d_v x capacity, standardised
  Eigen::MatrixXf edge_inputs_;        // d_e x capacity, standardised
  Eigen::MatrixXf node_state_;         // 2l x capacity: [V; aggregated E'], the node MLP input
  Eigen::MatrixXf edges_;              // l x capacity
  Eigen::MatrixXf encoded_edges_;      // l x capacity (the edge cache)
  Eigen::MatrixXf projections_;        // 2 first-layer widths x capacity: [W_s V + b; W_r V]
  Eigen::VectorXf inverse_in_degree_;  // capacity
  Eigen::MatrixXf chunk_a_, chunk_b_, chunk_c_, chunk_d_;  // max width x kChunkColumns
  // Multilevel: the buffers of coarse level k in levels_[k - 1], and the graph's hierarchy.
  struct Level {
    Eigen::MatrixXf node_state;  // 2l x capacity
    Eigen::MatrixXf edges;       // l x capacity
    Eigen::VectorXf inverse_in_degree;
  };
  std::vector<Level> levels_;
  GraphHierarchyCache hierarchy_;
  GraphNetworkConfig config_;
  int node_capacity_ = -1;
  int edge_capacity_ = -1;
  int cached_num_edges_ = -1;
  uint64_t cached_network_id_ = 0;
  bool use_reference_kernels_ = false;
};

/// A graph network ready for inference: architecture, float weights, normaliser and free-form
/// metadata (what data, which command and seed produced it).
class GraphNetwork {
 public:
  /// Builds a network from its pieces (empty metadata) if they fit together (CheckConsistency:
  /// shapes, finite values, positive norms). Returns true and sets *network; otherwise returns
  /// false with the first mismatch in *error, e.g. "GraphNetwork: weights.blocks[1].node_mlp[0].
  /// weight: expected shape 32x64, found 32x63", and leaves *network untouched.
  static bool Create(const GraphNetworkConfig& config,
                     const GraphNetworkParameters<float>& parameters, const Normalizer& normalizer,
                     std::optional<GraphNetwork>* network, std::string* error);

  /// Glorot-initialised weights from `seed` and the identity normaliser, for an architecture the
  /// code chose. Precondition: config.IsValid() (an always-on check aborts with its message
  /// otherwise); check a config that comes from user input with IsValid first.
  static GraphNetwork CreateRandom(const GraphNetworkConfig& config, uint64_t seed);

  /// Returns false with the first mismatch in *error unless parameters and normalizer fit config.
  static bool CheckConsistency(const GraphNetworkConfig& config,
                               const GraphNetworkParameters<float>& parameters,
                               const Normalizer& normalizer, std::string* error);

  const GraphNetworkConfig& config() const { return config_; }
  const GraphNetworkParameters<float>& parameters() const { return parameters_; }
  const Normalizer& normalizer() const { return normalizer_; }
  const nlohmann::json& metadata() const { return metadata_; }
  nlohmann::json* mutable_metadata() { return &metadata_; }

  /// Replaces the weights / normaliser if they fit the config (the checks of Create). Otherwise
  /// returns false with "GraphNetwork::SetParameters: <key>: <problem>" (or SetNormalizer) in
  /// *error and leaves the network unchanged.
  bool SetParameters(const GraphNetworkParameters<float>& parameters, std::string* error);
  bool SetNormalizer(const Normalizer& normalizer, std::string* error);

  /// Runs the network on `graph` (one graph or a batch). Precondition: ValidateGraph(*this, graph)
  /// holds (checked only in debug builds). Resizes outputs->node to d_v_out x n and outputs->edge
  /// to d_e_out x m (no allocation when the sizes are those of the previous call). With
  /// reuse_encoded_edges the encoded edges of the previous call with this workspace are reused if
  /// it was this network with the same edge count; the caller promises the edge inputs are
  /// unchanged. Bit-identical outputs for identical inputs. No heap allocation once the workspace
  /// has seen a graph this large (multilevel: and coarsened this structure, its last one).
  void Predict(const Graph& graph, InferenceWorkspace* workspace, GraphOutputs* outputs,
               bool reuse_encoded_edges = false) const noexcept;

  /// ValidateGraph, then Predict. Returns false with the reason in *error (outputs untouched).
  bool TryPredict(const Graph& graph, InferenceWorkspace* workspace, GraphOutputs* outputs,
                  std::string* error) const;

 private:
  // Takes pieces that passed CheckConsistency.
  GraphNetwork(const GraphNetworkConfig& config, const GraphNetworkParameters<float>& parameters,
               const Normalizer& normalizer);
  void UpdateDerivedData();
  // Multilevel stage 3b: restrict, coarse blocks, prolong and up blocks over the graph's hierarchy.
  void RunHierarchy(const Graph& graph, InferenceWorkspace* workspace) const noexcept;
  // Stages 2 (encoders) and 4 (decoders) with either kernel (UseReferenceKernels).
  void Encode(const Graph& graph, InferenceWorkspace* workspace, bool reuse_encoded_edges) const
      noexcept;
  void Decode(int num_nodes, int num_edges, InferenceWorkspace* workspace,
              GraphOutputs* outputs) const noexcept;

  GraphNetworkConfig config_;
  GraphNetworkParameters<float> parameters_;
  Normalizer normalizer_;
  nlohmann::json metadata_;
  // Per block [W_s; W_r] of the edge MLP and [b; 0]: blocks, then coarse_blocks, then up_blocks.
  std::vector<Eigen::MatrixXf> projection_weights_;
  std::vector<Eigen::VectorXf> projection_biases_;
  // Every layer padded to the SIMD width for the fused kernels (gnn/src/internal/dense_kernel.h);
  // immutable, shared by copies, rebuilt with the weights.
  std::shared_ptr<const internal::PackedNetwork> packed_;
  Eigen::VectorXf node_output_norms_;                // float copies used by Predict
  Eigen::VectorXf edge_output_norms_;
  uint64_t id_ = 0;  // changes whenever weights or normaliser change (edge cache key)
};

/// True if `graph` can be fed to `network`: feature sizes, index ranges, finite features and
/// positive values of log10-scaled features. Otherwise false with what/expected/found in *error.
bool ValidateGraph(const GraphNetwork& network, const Graph& graph, std::string* error);

/// Floating-point operations of one inference on n nodes and m edges, counting every linear layer
/// as 2 * inputs * outputs per column (the concatenated-input MLP; the split first layer does the
/// same multiply-adds). Activations, biases, aggregation, restriction and the copies of
/// prolongation are not counted. A multilevel network's count depends on the graph's coarse
/// levels: pass its hierarchy (BuildGraphHierarchy with the config's max_num_levels and
/// min_coarse_nodes); without one, only the graph's own levels are counted.
int64_t CountInferenceFlops(const GraphNetworkConfig& config, int64_t num_nodes, int64_t num_edges,
                            const GraphHierarchy* hierarchy = nullptr);

}  // namespace gnn

#endif  // GNN_GRAPH_NETWORK_H_
