// The double-precision training pass: a forward pass that stores every layer's output, and the
// hand-written backward pass through decoders, GN-blocks (aggregation, residuals, gathers) and
// encoders. Checked against finite differences in tests/gnn/backpropagation_test.cc.
#ifndef GNN_BACKPROPAGATION_H_
#define GNN_BACKPROPAGATION_H_

#include <Eigen/Core>
#include <vector>

#include "gnn/graph.h"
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

/// Everything the backward pass needs from the forward pass of one graph.
struct ForwardPass {
  MlpActivations node_encoder;
  MlpActivations edge_encoder;
  std::vector<MlpActivations> block_edge_mlps;  ///< values[0] = [E; V_sender; V_receiver]
  std::vector<MlpActivations> block_node_mlps;  ///< values[0] = [V; aggregated E']
  MlpActivations node_decoder;
  MlpActivations edge_decoder;
  GrowingMatrix nodes;                ///< Latent nodes between blocks (l x n).
  GrowingMatrix edges;                ///< Latent edges between blocks (l x m).
  Eigen::VectorXd inverse_in_degree;  ///< Used by mean aggregation.
  GraphValues outputs;                ///< Physical outputs (tanh output times norms).
};

/// Buffers of the backward pass.
struct BackwardBuffers {
  GrowingMatrix node_gradient, edge_gradient;                  // d/d latent V, E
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
