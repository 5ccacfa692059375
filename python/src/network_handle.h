// A loaded graph network as Python holds it, and the conversions between numpy arrays (one row
// per node or edge, as Python code writes features) and gnn::Graph (one column per node or edge).
#pragma once

#include <memory>
#include <mutex>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "gnn/graph.h"
#include "gnn/graph_network.h"

namespace warmstart_python {

namespace py = pybind11;

struct NetworkHandle {
  std::shared_ptr<const gnn::GraphNetwork> network;
  gnn::InferenceWorkspace workspace;  // for predict(); one call at a time (mutex)
  std::mutex mutex;
};

/// The graph of float arrays node_features (n, d_v), edge_features (m, d_e) and int arrays
/// senders, receivers (m,). TypeError / ValueError naming the argument for wrong shapes; indices
/// and finiteness are checked by gnn::ValidateGraph where the graph is used.
gnn::Graph GraphFromArrays(const py::handle& node_features, const py::handle& edge_features,
                           const py::handle& senders, const py::handle& receivers);

/// Network outputs (d x count, float) as a new float32 array of shape (count, d).
py::array_t<float> OutputArray(const Eigen::MatrixXf& outputs);

}  // namespace warmstart_python
