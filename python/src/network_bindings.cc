// The graph network of gnn/ from Python: load a model file (the project's JSON format), read its
// architecture, run inference on numpy graphs. The same network serves LearnedWarmStart.
#include <optional>
#include <string>

#include <pybind11/stl.h>

#include "bindings.h"
#include "gnn/activation.h"
#include "gnn/model_file.h"
#include "network_handle.h"

namespace warmstart_python {
namespace {

Eigen::MatrixXf FeatureColumns(const py::handle& features, const char* what) {
  const auto array = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(features);
  if (!array) throw py::type_error(std::string(what) + ": expected a float array");
  if (array.ndim() != 2) {
    throw py::value_error(std::string(what) + ": expected a 2-D array (one row per " +
                          (what[0] == 'n' ? "node" : "edge") + "), got " +
                          std::to_string(array.ndim()) + " dimensions");
  }
  const auto rows = array.shape(0), cols = array.shape(1);
  Eigen::MatrixXf columns(cols, rows);
  for (py::ssize_t i = 0; i < rows; ++i) {
    for (py::ssize_t k = 0; k < cols; ++k) columns(k, i) = array.at(i, k);
  }
  return columns;
}

std::vector<int> Indices(const py::handle& indices, const char* what) {
  const py::array array = py::array::ensure(indices);
  if (!array || !(array.dtype().kind() == 'i' || array.dtype().kind() == 'u')) {
    throw py::type_error(std::string(what) + ": expected an integer array");
  }
  if (array.ndim() != 1) throw py::value_error(std::string(what) + ": expected a 1-D array");
  const auto wide = py::array_t<long long, py::array::forcecast>::ensure(array);
  std::vector<int> result(wide.size());
  for (py::ssize_t k = 0; k < wide.size(); ++k) {
    const long long v = wide.data()[k];
    if (v < 0 || v > 2147483647LL) {
      throw py::value_error(std::string(what) + "[" + std::to_string(k) + "] = " +
                            std::to_string(v) + " is not a node index");
    }
    result[k] = static_cast<int>(v);
  }
  return result;
}

}  // namespace

gnn::Graph GraphFromArrays(const py::handle& node_features, const py::handle& edge_features,
                           const py::handle& senders, const py::handle& receivers) {
  gnn::Graph graph;
  graph.node_features = FeatureColumns(node_features, "node_features");
  graph.edge_features = FeatureColumns(edge_features, "edge_features");
  graph.senders = Indices(senders, "senders");
  graph.receivers = Indices(receivers, "receivers");
  return graph;
}

py::array_t<float> OutputArray(const Eigen::MatrixXf& outputs) {
  py::array_t<float> array({static_cast<py::ssize_t>(outputs.cols()),
                            static_cast<py::ssize_t>(outputs.rows())});
  auto view = array.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < outputs.cols(); ++i) {
    for (Eigen::Index k = 0; k < outputs.rows(); ++k) view(i, k) = outputs(k, i);
  }
  return array;
}

void BindNetwork(py::module_& module) {
  py::class_<NetworkHandle, std::shared_ptr<NetworkHandle>>(
      module, "GraphNetwork",
      "A graph network of gnn/ (encode-process-decode) loaded from a JSON model file.")
      .def_static(
          "load",
          [](const std::string& path) {
            std::optional<gnn::GraphNetwork> network;
            std::string error;
            bool loaded;
            {
              py::gil_scoped_release release;
              loaded = gnn::LoadModel(path, &network, &error);
            }
            if (!loaded) throw py::value_error(error);
            auto handle = std::make_shared<NetworkHandle>();
            handle->network = std::make_shared<const gnn::GraphNetwork>(std::move(*network));
            return handle;
          },
          py::arg("path"), "Loads a model file; ValueError with the file's problem otherwise.")
      .def_property_readonly("config",
                             [](const NetworkHandle& h) {
                               const gnn::GraphNetworkConfig& c = h.network->config();
                               py::dict config;
                               config["node_input_size"] = c.node_input_size;
                               config["edge_input_size"] = c.edge_input_size;
                               config["node_output_size"] = c.node_output_size;
                               config["edge_output_size"] = c.edge_output_size;
                               config["latent_size"] = c.latent_size;
                               config["hidden_width"] = c.hidden_width;
                               config["num_mlp_layers"] = c.num_mlp_layers;
                               config["num_blocks"] = c.num_blocks;
                               config["residual"] = c.residual;
                               return config;
                             },
                             "The architecture's sizes.")
      .def_property_readonly("metadata",
                             [](const NetworkHandle& h) {
                               return py::module_::import("json").attr("loads")(
                                   h.network->metadata().dump());
                             })
      .def(
          "predict",
          [](NetworkHandle& h, const py::object& node_features, const py::object& edge_features,
             const py::object& senders, const py::object& receivers) {
            const gnn::Graph graph =
                GraphFromArrays(node_features, edge_features, senders, receivers);
            gnn::GraphOutputs outputs;
            std::string error;
            bool ok;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(h.mutex);
              ok = h.network->TryPredict(graph, &h.workspace, &outputs, &error);
            }
            if (!ok) throw py::value_error(error);
            return py::make_tuple(OutputArray(outputs.node), OutputArray(outputs.edge));
          },
          py::arg("node_features"), py::arg("edge_features"), py::arg("senders"),
          py::arg("receivers"),
          R"(Runs the network on one graph: node_features (n, d_v), edge_features (m, d_e), edge j
from senders[j] to receivers[j]. Returns (node_outputs (n, d_v_out), edge_outputs (m, d_e_out)) as
float32 in physical units. ValueError (the library's message) for a graph the network does not
fit.)");
}

}  // namespace warmstart_python
