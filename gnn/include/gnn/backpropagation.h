// The double-precision training pass: a forward pass that stores every layer's output, and the
// hand-written backward pass through decoders, GN-blocks (aggregation, residuals, gathers),
// the multilevel network's prolongations and restrictions, and encoders. Checked against finite
// differences in tests/gnn/backpropagation_test.cc.
#ifndef GNN_BACKPROPAGATION_H_
#define GNN_BACKPROPAGATION_H_

#include <Eigen/Core>
#include <vector>

#include "gnn/graph.h"
#include "gnn/graph_hierarchy.h"
#include "gnn/graph_network_config.h"
#include "gnn/loss.h"
#include "gnn/network_parameters.h"
#include "gnn/normalizer.h"

namespace gnn {

/// A rows x cols matrix view into storage that only grows: reusing it for samples of different
/// sizes allocates only when a sample is larger than every one before (the training pass would
/// otherwise return and re-request its memory from the system for every sample, which also
/// serialises threads on page faults).
class GrowingMatrix {
 public:
  using Map = Eigen::Map<Eigen::MatrixXd>;
  using ConstMap = Eigen::Map<const Eigen::MatrixXd>;
  /// Sets the shape (contents undefined) and returns the view.
  Map Resize(Eigen::Index rows, Eigen::Index cols) {
    if (storage_.size() < rows * cols) storage_.resize(rows * cols);
    rows_ = rows;
    cols_ = cols;
    return view();
  }
  Map view() { return Map(storage_.data(), rows_, cols_); }
  ConstMap view() const { return ConstMap(storage_.data(), rows_, cols_); }
  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }

 private:
  Eigen::VectorXd storage_;
  Eigen::Index rows_ = 0;
  Eigen::Index cols_ = 0;
};

/// The stored outputs of one MLP: values[0] is its input, values[i + 1] the output of layer i.
struct MlpActivations {
  std::vector<GrowingMatrix> values;
};

/// The stored state of one level: the graph (levels[0]) or coarse level k (levels[k]).
struct LevelPass {
  GrowingMatrix nodes;                ///< Latent nodes (l x n), updated in place by the blocks.
  GrowingMatrix edges;                ///< Latent edges (l x m), updated in place.
  Eigen::VectorXd inverse_in_degree;  ///< Used by mean aggregation.
  /// Blocks before going down: `blocks` on the graph, `coarse_blocks` on a coarse level.
  std::vector<MlpActivations> down_edge_mlps;  ///< values[0] = [E; V_sender; V_receiver]
  std::vector<MlpActivations> down_node_mlps;  ///< values[0] = [V; aggregated E']
  MlpActivations prolongation;                 ///< values[0] = [V; V of the parent]
  std::vector<MlpActivations> up_edge_mlps;    ///< `up_blocks` after prolongation
  std::vector<MlpActivations> up_node_mlps;
};

/// Everything the backward pass needs from the forward pass of one graph.
struct ForwardPass {
  MlpActivations node_encoder;
  MlpActivations edge_encoder;
  /// levels[0] is the graph; levels[1..depth] the coarse levels of a multilevel network.
  std::vector<LevelPass> levels;
  MlpActivations node_decoder;
  MlpActivations edge_decoder;
  GraphHierarchyCache hierarchy;  ///< The graph's coarse levels (multilevel), cached by structure.
  GraphValues outputs;            ///< Physical outputs (tanh output times norms).
};

/// Buffers of the backward pass.
struct BackwardBuffers {
  std::vector<GrowingMatrix> node_gradients, edge_gradients;   // d/d latent V, E per level
  GrowingMatrix updated_node_gradient, updated_edge_gradient;  // d/d V', E'
  GrowingMatrix node_input_gradient, edge_input_gradient;      // d/d MLP inputs
  GrowingMatrix decoder_gradient;                              // d/d tanh outputs
  GrowingMatrix scratch_a, scratch_b;                          // inner layers
};

/// Buffers one thread reuses across samples.
struct TrainingWorkspace {
  ForwardPass pass;
  BackwardBuffers backward;
  GraphValues output_gradient;
};

/// Runs the network in double on `graph` (which must pass ValidateGraphStructure), storing the
/// activations in *pass. `config`, `parameters` and `normalizer` must be consistent.
void RunForwardPass(const GraphNetworkConfig& config,
                    const GraphNetworkParameters<double>& parameters, const Normalizer& normalizer,
                    const Graph& graph, ForwardPass* pass);

/// Adds d loss / d parameters to *gradient (same shapes as parameters) given
/// output_gradient = d loss / d pass.outputs.
void RunBackwardPass(const GraphNetworkConfig& config,
                     const GraphNetworkParameters<double>& parameters, const Normalizer& normalizer,
                     const Graph& graph, const ForwardPass& pass,
                     const GraphValues& output_gradient, GraphNetworkParameters<double>* gradient,
                     BackwardBuffers* buffers);

/// Forward pass, loss and (if gradient is not null) backward pass for one sample; the gradient is
/// ADDED to *gradient. Returns the loss value. The context's norm pointers are set to the
/// normaliser's; sample_index and from_validation_set are passed on as given. `workspace` holds
/// the buffers (one per thread); no allocation once it has seen the largest sample.
double EvaluateLossAndGradient(const GraphNetworkConfig& config,
                               const GraphNetworkParameters<double>& parameters,
                               const Normalizer& normalizer, const Graph& graph,
                               const GraphValues& target, const Loss& loss, LossContext context,
                               GraphNetworkParameters<double>* gradient,
                               TrainingWorkspace* workspace);

/// The same with temporary buffers (convenient for tests; allocates).
double EvaluateLossAndGradient(const GraphNetworkConfig& config,
                               const GraphNetworkParameters<double>& parameters,
                               const Normalizer& normalizer, const Graph& graph,
                               const GraphValues& target, const Loss& loss, LossContext context,
                               GraphNetworkParameters<double>* gradient);

}  // namespace gnn

#endif  // GNN_BACKPROPAGATION_H_
