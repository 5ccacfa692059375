// The graph network of gnn/ from Python: load a model file (the project's JSON format), read its
// architecture, run inference on numpy graphs, and coarsen a graph as the multilevel network does
// (warmstart.pytorch feeds those levels to torch). The same network serves LearnedWarmStart.
#include <optional>
#include <string>

#include <pybind11/stl.h>

#include "bindings.h"
#include "gnn/activation.h"
#include "gnn/graph_hierarchy.h"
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


template <typename Integer>
py::array_t<int64_t> IndexArray(const std::vector<Integer>& values) {
  py::array_t<int64_t> array(static_cast<py::ssize_t>(values.size()));
  auto view = array.mutable_unchecked<1>();
  for (size_t k = 0; k < values.size(); ++k) view(k) = values[k];
  return array;
}

// The levels of gnn::BuildGraphHierarchy as dicts of int64 arrays (graph_hierarchy.h names them).
py::list BuildHierarchy(int num_nodes, const py::object& senders_array,
                        const py::object& receivers_array, int max_num_levels,
                        int min_coarse_nodes) {
  if (num_nodes < 0) {
    throw py::value_error("num_nodes = " + std::to_string(num_nodes) + " must be >= 0");
  }
  if (max_num_levels < 0 || max_num_levels > gnn::kMaxNumLevels) {
    throw py::value_error("max_num_levels = " + std::to_string(max_num_levels) +
                          " outside the allowed range [0, " + std::to_string(gnn::kMaxNumLevels) +
                          "]");
  }
  if (min_coarse_nodes < 1) {
    throw py::value_error("min_coarse_nodes = " + std::to_string(min_coarse_nodes) +
                          " must be >= 1");
  }
  const std::vector<int> senders = Indices(senders_array, "senders");
  const std::vector<int> receivers = Indices(receivers_array, "receivers");
  if (senders.size() != receivers.size()) {
    throw py::value_error("senders and receivers: " + std::to_string(senders.size()) + " and " +
                          std::to_string(receivers.size()) + " entries, expected one per edge");
  }
  for (const auto* indices : {&senders, &receivers}) {
    for (size_t j = 0; j < indices->size(); ++j) {
      if ((*indices)[j] >= num_nodes) {
        throw py::value_error(std::string(indices == &senders ? "senders" : "receivers") + "[" +
                              std::to_string(j) + "] = " + std::to_string((*indices)[j]) +
                              " is not a node of a graph of " + std::to_string(num_nodes) +
                              " nodes");
      }
    }
  }
  gnn::GraphHierarchy hierarchy;
  {
    py::gil_scoped_release release;
    gnn::BuildGraphHierarchy(num_nodes, senders, receivers, {max_num_levels, min_coarse_nodes},
                             &hierarchy);
  }
  py::list levels;
  for (const gnn::CoarseLevel& level : hierarchy.levels) {
    py::dict d;
    d["num_nodes"] = level.num_nodes;
    d["parent"] = IndexArray(level.parent);
    d["num_children"] = IndexArray(level.num_children);
    d["senders"] = IndexArray(level.senders);
    d["receivers"] = IndexArray(level.receivers);
    d["edge_pair"] = IndexArray(level.edge_pair);
    d["pair_size"] = IndexArray(level.pair_size);
    d["pair_weight"] = IndexArray(level.pair_weight);
    levels.append(d);
  }
  return levels;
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
                               config["hidden_activation"] =
                                   std::string(gnn::ActivationName(c.hidden_activation));
                               config["latent_activation"] =
                                   std::string(gnn::ActivationName(c.latent_activation));
                               config["output_activation"] =
                                   std::string(gnn::ActivationName(c.output_activation));
                               config["aggregation"] =
                                   std::string(gnn::AggregationName(c.aggregation));
                               config["residual"] = c.residual;
                               config["max_num_levels"] = c.max_num_levels;
                               config["min_coarse_nodes"] = c.min_coarse_nodes;
                               config["num_level_blocks"] = c.num_level_blocks;
                               return config;
                             },
                             "The architecture (the model file's \"architecture\" keys; "
                             "max_num_levels 0 is the single-level network).")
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

  module.def("build_graph_hierarchy", &BuildHierarchy, py::arg("num_nodes"), py::arg("senders"),
             py::arg("receivers"), py::arg("max_num_levels"), py::arg("min_coarse_nodes") = 4,
             R"(The coarse levels of the multilevel network for a graph of num_nodes nodes and edges
senders[j] -> receivers[j] (gnn::BuildGraphHierarchy: greedy heavy-edge matching, docs/gnn.md).
Returns a list, levels[0] coarsening the graph and levels[k] levels[k - 1], of dicts of int64
arrays: num_nodes (int), parent (per finer node), num_children (per coarse node, 1 or 2), senders
and receivers (coarse edges in pairs: 2u goes a -> b, 2u + 1 b -> a), edge_pair (per finer edge
its pair, -1 inside a coarse node), pair_size (finer edges per pair), pair_weight (original edges
per pair). ValueError naming the argument for indices out of range or options out of range.)");
}

}  // namespace warmstart_python
