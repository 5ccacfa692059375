// The bridge between a graph network and the warm-start interface: a WarmStart whose guess is the
// decoded prediction of a gnn::GraphNetwork on a graph built by the adapter.
//
// Design note. The bridge knows neither rods nor any other physics: an adapter supplies a
// GraphEncoding (its current state -> network input graph; network outputs -> guess for the
// solver's unknown, in the solver's units and ordering). The learned guess then goes through the
// same safeguard as every other guess (WarmStart::PredictGuess: wrong size or non-finite -> zero,
// optional energy-optimal scaling), so a bad network costs iterations, never correctness. Encoding
// failures (a state the network cannot take, a graph the model does not fit) fall back to the zero
// guess and are counted, never thrown. The time of each stage (encode, inference, decode) is kept,
// so every reported speed-up can count it.
#pragma once

#include <memory>
#include <string>

#include "gnn/graph.h"
#include "gnn/graph_network.h"
#include "warmstart/warm_start.h"

namespace bridge {

/// What an adapter implements to use a network as a warm start.
class GraphEncoding {
 public:
  virtual ~GraphEncoding() = default;
  /// Short name, e.g. "rod".
  virtual std::string Name() const = 0;
  /// Writes the network's input graph for the system A x = b about to be solved (from the
  /// adapter's own state, from `op` and `rhs`, or both). Returns false with the reason in *error
  /// if it cannot be encoded (the guess is then zero).
  virtual bool Encode(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      gnn::Graph* graph, std::string* error) = 0;
  /// Writes the guess for the unknown of `op` from the network outputs. `guess` arrives zeroed
  /// with op.rows() entries.
  virtual void Decode(const gnn::GraphOutputs& outputs, const warmstart::LinearOperator& op,
                      const warmstart::Vector& rhs, warmstart::Vector* guess) = 0;
  /// Receives every usable solution with its system (e.g. for encodings that predict a
  /// correction to a guess formed from earlier solutions).
  virtual void Observe(const warmstart::LinearOperator& /*op*/, const warmstart::Vector& /*rhs*/,
                       const warmstart::Vector& /*solution*/) {}
  virtual void Reset() {}
  /// True while the edge inputs equal those of the previous Encode: the network may then reuse
  /// its encoded edges (the paper's cached edge encoding).
  virtual bool EdgeInputsUnchanged() const { return false; }
};

/// Cumulative cost and outcome of the learned guesses.
struct LearnedWarmStartStatistics {
  int num_inferences = 0;
  int num_encoding_failures = 0;  ///< Encode or ValidateGraph failed: zero guess used.
  double encode_seconds = 0;
  double inference_seconds = 0;
  double decode_seconds = 0;
  std::string last_error;  ///< Why the last failure happened.
};

class LearnedWarmStart final : public warmstart::WarmStart {
 public:
  /// `network` is shared (one model may serve several warm starts); so is `encoding`, which the
  /// adapter usually keeps a handle on to feed it its state.
  LearnedWarmStart(std::shared_ptr<const gnn::GraphNetwork> network,
                   std::shared_ptr<GraphEncoding> encoding);

  std::string Name() const override { return "learned(" + encoding_->Name() + ")"; }
  const LearnedWarmStartStatistics& statistics() const { return statistics_; }
  const gnn::GraphNetwork& network() const { return *network_; }
  /// The outputs of the last successful inference (physical units), e.g. for an end-to-end mode
  /// that uses the prediction without solving.
  const gnn::GraphOutputs& last_outputs() const { return outputs_; }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                      warmstart::Vector* guess) override;
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override;
  void DoReset() override;

 private:
  std::shared_ptr<const gnn::GraphNetwork> network_;
  std::shared_ptr<GraphEncoding> encoding_;
  gnn::InferenceWorkspace workspace_;
  gnn::Graph graph_;
  gnn::GraphOutputs outputs_;
  LearnedWarmStartStatistics statistics_;
};

/// The feature sizes an encoding produces and consumes.
struct EncodingShape {
  int node_inputs = 0;
  int edge_inputs = 0;
  int node_outputs = 0;
  int edge_outputs = 0;
};

/// Loads a model file and checks that it fits `shape`. Returns nullptr with a message naming the
/// file and the mismatch (or the model file's own error) in *error.
std::shared_ptr<const gnn::GraphNetwork> LoadNetworkFor(const std::string& path,
                                                        const EncodingShape& shape,
                                                        std::string* error);

/// True if `network` fits `shape`; otherwise false with what differs in *error.
bool NetworkFitsShape(const gnn::GraphNetwork& network, const EncodingShape& shape,
                      std::string* error);

}  // namespace bridge
