// `rodsim generate` into numpy arrays (warmstart.rod.generate, load_dataset): the learned guess's
// training samples, one dict of arrays per sample, one row per node or edge as the network's
// Python side (warmstart.pytorch) takes them.
#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/stl.h>

#include "bindings.h"
#include "network_handle.h"
#include "rod/rod_dataset.h"

namespace warmstart_python {
namespace {

py::array_t<float> Rows(const Eigen::MatrixXf& columns) { return OutputArray(columns); }

py::array_t<float> Rows(const Eigen::MatrixXd& columns) {
  return OutputArray(columns.cast<float>());
}

py::array_t<int64_t> Indices(const std::vector<int>& indices) {
  py::array_t<int64_t> array(static_cast<py::ssize_t>(indices.size()));
  for (size_t k = 0; k < indices.size(); ++k) array.mutable_data()[k] = indices[k];
  return array;
}

// Blocks as a (count, 6, 6) float64 array, each block row-major as numpy reads it.
py::array_t<double> Blocks(const std::vector<rod::Matrix6>& blocks) {
  py::array_t<double> array({static_cast<py::ssize_t>(blocks.size()), py::ssize_t{6},
                             py::ssize_t{6}});
  double* data = array.mutable_data();
  for (size_t b = 0; b < blocks.size(); ++b) {
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) data[36 * b + 6 * i + j] = blocks[b](i, j);
    }
  }
  return array;
}

py::dict ToPython(const rod::RodDataset& dataset) {
  py::list samples;
  for (size_t k = 0; k < dataset.samples.size(); ++k) {
    const gnn::Sample& sample = dataset.samples[k];
    py::dict d;
    d["node_features"] = Rows(sample.graph.node_features);
    d["edge_features"] = Rows(sample.graph.edge_features);
    d["senders"] = Indices(sample.graph.senders);
    d["receivers"] = Indices(sample.graph.receivers);
    d["node_targets"] = Rows(sample.targets.node);
    d["edge_targets"] = Rows(sample.targets.edge);
    if (!dataset.systems.empty()) {
      d["system_diagonal"] = Blocks(dataset.systems[k].diagonal);
      d["system_upper"] = Blocks(dataset.systems[k].upper);
    }
    samples.append(d);
  }
  py::dict result;
  result["samples"] = samples;
  result["metadata"] =
      py::module_::import("json").attr("loads")(dataset.metadata.dump());
  result["encoding"] = py::module_::import("json").attr("loads")(dataset.encoding.ToJson().dump());
  return result;
}

}  // namespace

void BindDataset(py::module_& module) {
  module.def(
      "generate",
      [](const std::string& scenario, int num_trajectories, int num_steps, uint64_t seed,
         const py::object& encoding, int num_threads, bool system_blocks,
         const std::vector<double>& cg_tolerances) {
        rod::DatasetOptions options;
        options.record_system_blocks = system_blocks;
        options.cg_tolerances = cg_tolerances;
        if (!rod::ParseScenario(scenario, &options.scenario)) {
          throw py::value_error("scenario: '" + scenario + "' is not one of bending_rod, helix");
        }
        options.num_trajectories = num_trajectories;
        options.num_steps = num_steps;
        options.seed = seed;
        options.num_threads = num_threads;
        std::string error;
        if (!encoding.is_none()) {
          const std::string text =
              py::module_::import("json").attr("dumps")(encoding).cast<std::string>();
          if (!rod::RodEncoding::FromJson(nlohmann::json::parse(text), &options.encoding, &error)) {
            throw py::value_error("encoding: " + error);
          }
        }
        rod::RodDataset dataset;
        bool ok;
        {
          py::gil_scoped_release release;
          ok = rod::GenerateDataset(options, &dataset, &error);
        }
        if (!ok) throw py::value_error(error);
        return ToPython(dataset);
      },
      py::arg("scenario") = "bending_rod", py::kw_only(), py::arg("num_trajectories") = 16,
      py::arg("num_steps") = 50, py::arg("seed") = 1, py::arg("encoding") = py::none(),
      py::arg("num_threads") = 2, py::arg("system_blocks") = false,
      py::arg("cg_tolerances") = std::vector<double>(),
      R"(Simulates Table-1 trajectories of a scenario (bending_rod or helix), as `rodsim generate`,
into {"samples": [...], "metadata": {...}, "encoding": {...}}: each sample a dict of
node_features (n, 14), edge_features (m, 5, 11 or 17), senders, receivers (m,), node_targets
(n, 6) and edge_targets (m, 6), float32 except the indices. encoding: the model file's
"rod_encoding" ({"positions": ..., "target": ..., "residual_input": ...}; None: the paper's).
system_blocks (--system-blocks): each sample also keeps its projection matrix S as
system_diagonal (m, 6, 6) and system_upper (m - 1, 6, 6), float64 (S_{j, j+1} =
system_upper[j]). cg_tolerances (--cg-tolerances): empty drives every trajectory by the direct
solver; else trajectory t by Jacobi-CG at relative tolerance cg_tolerances[t % len], each in
(0, 1). GIL released.)");
  module.def(
      "load_dataset",
      [](const std::string& path) {
        rod::RodDataset dataset;
        std::string error;
        bool ok;
        {
          py::gil_scoped_release release;
          ok = rod::LoadDataset(path, &dataset, &error);
        }
        if (!ok) throw py::value_error(error);
        return ToPython(dataset);
      },
      py::arg("path"), "A data set file written by `rodsim generate`, as generate() returns it.");
}

}  // namespace warmstart_python
