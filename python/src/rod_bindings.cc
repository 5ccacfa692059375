// The XPBD rod simulator from Python (warmstart.rod): a scene from a file or a dict, options set by
// scene key, a learned guess from a model file, stepping with the GIL released, and the state as
// read-only numpy views of the simulator's own arrays (no copies). Wired exactly as
// `rodsim simulate` wires it (load, set options, check, build, CreateStepper), so that the same
// scene steps bit for bit the same.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <pybind11/stl.h>

#include "bindings.h"
#include "rod/rod_state.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "rod/stepper.h"

namespace warmstart_python {
namespace {

// The simulator keeps model, network, stepper and state together: the stepper refers to the
// model and network, and the numpy views to the state, so none of them may move.
struct SimulatorHandle {
  rod::Scene scene;
  rod::RodModel model;
  rod::RodNetwork network;
  std::optional<warmstart::WarmStartType> combine_with;
  std::unique_ptr<rod::SceneStepper> stepper;
  rod::RodState state;
  int num_steps_taken = 0;
  std::mutex mutex;
};

std::string OptionText(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  // repr of a float is its shortest round trip; ints print as they are.
  return py::repr(value).cast<std::string>();
}

void CreateStepper(SimulatorHandle* sim) {
  rod::StepperExtras extras;
  if (sim->network.network != nullptr) extras.network = &sim->network;
  extras.combine_with = sim->combine_with;
  std::string error;
  sim->stepper = rod::CreateStepper(sim->scene, sim->model, extras, &error);
  if (sim->stepper == nullptr) throw py::value_error(sim->scene.source + ": " + error);
  // Copy-assigned from an lvalue: arrays of the same size keep their storage, so views taken
  // before a reset stay valid.
  const rod::RodState initial = rod::MakeInitialState(sim->model);
  sim->state = initial;
  sim->num_steps_taken = 0;
}

std::shared_ptr<SimulatorHandle> MakeSimulator(const py::object& scene, const py::dict& options,
                                               const py::object& model,
                                               const py::object& combine_with) {
  auto sim = std::make_shared<SimulatorHandle>();
  std::string error;
  if (py::isinstance<py::dict>(scene)) {
    const std::string text = py::module_::import("json").attr("dumps")(scene).cast<std::string>();
    if (!rod::ParseScene(nlohmann::json::parse(text), "<dict>", &sim->scene, &error)) {
      throw py::value_error(error);
    }
  } else {
    const std::string path = py::str(scene).cast<std::string>();  // str or os.PathLike
    if (!rod::LoadSceneFile(path, &sim->scene, &error)) throw py::value_error(error);
  }
  for (const auto& [key, value] : options) {
    const std::string key_text = py::str(key).cast<std::string>();
    if (!rod::SetSceneOption(key_text, OptionText(value), key_text, &sim->scene, &error)) {
      throw py::value_error(error);
    }
  }
  if (!rod::CheckSimulatorOptions(sim->scene.simulator, &error)) {
    throw py::value_error(sim->scene.source + ": " + error);
  }
  if (!rod::BuildSceneModel(sim->scene, &sim->model, &error)) {
    throw py::value_error(sim->scene.source + ": " + error);
  }
  if (!model.is_none()) {
    const std::string path = py::str(model).cast<std::string>();
    sim->network = rod::LoadRodNetwork(path, &error);
    if (sim->network.network == nullptr) throw py::value_error("model: " + error);
    if (!rod::CheckLearnedModelFits(sim->scene, sim->network, &error)) {
      throw py::value_error("model: " + path + ": " + error);
    }
  }
  if (!combine_with.is_none()) {
    const std::string name = combine_with.cast<std::string>();
    warmstart::WarmStartType type;
    if (!warmstart::ParseWarmStartType(name, &type)) {
      throw py::value_error("combine_with: '" + name +
                            "' is not one of zero, previous, extrapolation, projection");
    }
    if (model.is_none() || sim->scene.simulator.solver.type == rod::ProjectionSolverType::kCeres) {
      throw py::value_error("combine_with needs model and an XPBD projection solver");
    }
    sim->combine_with = type;
  }
  CreateStepper(sim.get());
  return sim;
}

// Steps with the GIL released. The views share the state's storage, which a step must not move
// (its sizes never change): checked, since a moved array would leave the views dangling.
std::vector<rod::StepSummary> Step(SimulatorHandle& sim, int num_steps) {
  if (num_steps < 0) throw py::value_error("num_steps = " + std::to_string(num_steps) + " must be >= 0");
  std::vector<rod::StepSummary> summaries;
  summaries.reserve(num_steps);
  py::gil_scoped_release release;
  std::lock_guard<std::mutex> lock(sim.mutex);
  const void* storage[] = {sim.state.positions.data(), sim.state.orientations.data(),
                           sim.state.velocities.data(), sim.state.angular_velocities.data(),
                           sim.state.multipliers.data()};
  for (int k = 0; k < num_steps; ++k) {
    summaries.push_back(sim.stepper->Step(&sim.state));
    ++sim.num_steps_taken;
    if (!summaries.back().finite) break;
  }
  const void* after[] = {sim.state.positions.data(), sim.state.orientations.data(),
                         sim.state.velocities.data(), sim.state.angular_velocities.data(),
                         sim.state.multipliers.data()};
  for (int i = 0; i < 5; ++i) {
    if (storage[i] != after[i]) {
      std::fprintf(stderr, "%s:%d: a rod step moved the state's storage (array %d): the numpy "
                   "views would dangle\n", __FILE__, __LINE__, i);
      std::abort();
    }
  }
  return summaries;
}

// A read-only view of `count` rows of `width` doubles at `data`, kept alive by `owner`.
py::array View(const py::object& owner, const double* data, py::ssize_t count, py::ssize_t width,
               py::ssize_t row_stride_in_bytes) {
  py::array array;
  if (width == 0) {
    array = py::array(py::dtype::of<double>(), {count}, {static_cast<py::ssize_t>(sizeof(double))},
                      data, owner);
  } else {
    array = py::array(py::dtype::of<double>(), {count, width},
                      {row_stride_in_bytes, static_cast<py::ssize_t>(sizeof(double))}, data, owner);
  }
  array.attr("setflags")(py::arg("write") = false);
  return array;
}

py::dict StageSecondsDict(const rod::StageSeconds& s) {
  py::dict d;
  d["predict"] = s.predict;
  d["detect"] = s.detect;
  d["assemble"] = s.assemble;
  d["guess"] = s.guess;
  d["solve"] = s.solve;
  d["contact_projection"] = s.contact_projection;
  d["velocity"] = s.velocity;
  d["post_stabilize"] = s.post_stabilize;
  d["measure"] = s.measure;
  d["total"] = s.Total();
  return d;
}

}  // namespace

void BindRod(py::module_& parent) {
  py::module_ module = parent.def_submodule(
      "rod", "The XPBD Cosserat rod simulator (adapters/rod): scenes, stepping, state views.");

  py::class_<rod::StepSummary>(module, "StepSummary", "What one time step did and cost.")
      .def_readonly("num_outer_iterations", &rod::StepSummary::num_outer_iterations)
      .def_readonly("num_inner_iterations", &rod::StepSummary::num_inner_iterations)
      .def_readonly("inner_iterations_per_outer", &rod::StepSummary::inner_iterations_per_outer)
      .def_readonly("rhs_norms", &rod::StepSummary::rhs_norms)
      .def_readonly("num_failed_solves", &rod::StepSummary::num_failed_solves)
      .def_readonly("num_unconverged_solves", &rod::StepSummary::num_unconverged_solves)
      .def_readonly("num_failed_local_solves", &rod::StepSummary::num_failed_local_solves)
      .def_readonly("violations", &rod::StepSummary::violations,
                    "scaled nonlinear residual at each iterate (dimensionless)")
      .def_readonly("violation", &rod::StepSummary::violation)
      .def_readonly("converged", &rod::StepSummary::converged)
      .def_readonly("has_tolerance", &rod::StepSummary::has_tolerance)
      .def_readonly("num_line_search_halvings", &rod::StepSummary::num_line_search_halvings)
      .def_readonly("num_failed_line_searches", &rod::StepSummary::num_failed_line_searches)
      .def_readonly("num_limited_corrections", &rod::StepSummary::num_limited_corrections)
      .def_readonly("max_constraint_violation", &rod::StepSummary::max_constraint_violation)
      .def_readonly("max_stretch_violation", &rod::StepSummary::max_stretch_violation, "m")
      .def_readonly("finite", &rod::StepSummary::finite)
      .def_property_readonly("seconds",
                             [](const rod::StepSummary& s) { return StageSecondsDict(s.seconds); },
                             "wall time per stage, s")
      .def("__repr__", [](const rod::StepSummary& s) {
        return "<StepSummary outer=" + std::to_string(s.num_outer_iterations) +
               " inner=" + std::to_string(s.num_inner_iterations) +
               " violation=" + std::to_string(s.violation) +
               (s.has_tolerance ? (s.converged ? " converged" : " unconverged") : "") + ">";
      });

  py::class_<SimulatorHandle, std::shared_ptr<SimulatorHandle>>(
      module, "Simulator",
      R"(A rod scene ready to step, wired as `rodsim simulate` wires it.

scene: a scene file path (docs/scenes.md) or the scene as a dict. options: {scene key: value},
e.g. {"solver.relative_tolerance": 1e-8, "warm_start.type": "projection"}, each checked by the
schema that declares it. model: a model file for the learned guess (as rodsim --model),
combine_with: a classical guess combined with it (as --combine-with). Bad input raises ValueError
with rodsim's message.)")
      .def(py::init(&MakeSimulator), py::arg("scene"), py::arg("options") = py::dict(),
           py::kw_only(), py::arg("model") = py::none(), py::arg("combine_with") = py::none())
      .def(
          "step", [](SimulatorHandle& sim) { return Step(sim, 1).front(); },
          "Advances one time step (GIL released); returns its StepSummary.")
      .def(
          "run",
          [](SimulatorHandle& sim, std::optional<int> num_steps) {
            return Step(sim, num_steps.value_or(sim.scene.num_steps));
          },
          py::arg("num_steps") = py::none(),
          "Advances num_steps steps (default: the scene's \"steps\"; stops after a non-finite "
          "state); returns their StepSummary list.")
      .def(
          "reset",
          [](SimulatorHandle& sim) {
            std::lock_guard<std::mutex> lock(sim.mutex);
            CreateStepper(&sim);
          },
          "Back to the rest pose with a fresh stepper (warm-start history forgotten). Views taken "
          "before stay valid and show the new state.")
      .def_property_readonly("num_steps_taken",
                             [](const SimulatorHandle& s) { return s.num_steps_taken; })
      .def_property_readonly("scene_steps", [](const SimulatorHandle& s) { return s.scene.num_steps; },
                             "The scene's \"steps\".")
      .def_property_readonly("time", [](const SimulatorHandle& s) { return s.state.time; }, "s")
      .def_property_readonly("time_step",
                             [](const SimulatorHandle& s) {
                               return s.scene.simulator.time_step_in_seconds;
                             },
                             "s")
      .def_property_readonly("num_segments",
                             [](const SimulatorHandle& s) { return s.model.num_segments(); })
      .def_property_readonly("num_joints",
                             [](const SimulatorHandle& s) { return s.model.num_joints(); })
      .def_property_readonly("rods",
                             [](const SimulatorHandle& s) {
                               py::list rods;
                               for (const rod::RodRange& r : s.model.rods()) {
                                 py::dict d;
                                 d["first_segment"] = r.first_segment;
                                 d["num_segments"] = r.num_segments;
                                 d["first_joint"] = r.first_joint;
                                 d["num_joints"] = r.num_joints;
                                 d["rest_length"] = r.rest_length;
                                 d["radius"] = r.radius;
                                 rods.append(d);
                               }
                               return rods;
                             },
                             "Each rod's segment and joint ranges, rest length (m), radius (m).")
      .def_property_readonly("solver_name",
                             [](const SimulatorHandle& s) { return s.stepper->SolverName(); })
      .def_property_readonly("warm_start_name",
                             [](const SimulatorHandle& s) { return s.stepper->WarmStartName(); })
      .def_property_readonly("scene",
                             [](const SimulatorHandle& s) {
                               return py::module_::import("json").attr("loads")(
                                   rod::SceneToJson(s.scene).dump());
                             },
                             "The scene as a dict with every key spelled out.")
      .def_property_readonly(
          "positions",
          [](const py::object& self) {
            auto& s = self.cast<SimulatorHandle&>();
            return View(self, s.state.positions.data()->data(), s.model.num_segments(), 3,
                        sizeof(rod::Vector3));
          },
          "Segment centres, (num_segments, 3), m: a read-only view of the simulator's state.")
      .def_property_readonly(
          "orientations",
          [](const py::object& self) {
            auto& s = self.cast<SimulatorHandle&>();
            return View(self, s.state.orientations.data()->coeffs().data(), s.model.num_segments(),
                        4, sizeof(rod::Quaternion));
          },
          "Unit quaternions body to world, (num_segments, 4) in Eigen's storage order x, y, z, w "
          "(scalar last, as scipy.spatial.transform.Rotation.from_quat): a read-only view. "
          "rodsim's trajectory files write w, x, y, z.")
      .def_property_readonly(
          "velocities",
          [](const py::object& self) {
            auto& s = self.cast<SimulatorHandle&>();
            return View(self, s.state.velocities.data()->data(), s.model.num_segments(), 3,
                        sizeof(rod::Vector3));
          },
          "(num_segments, 3), m/s: a read-only view.")
      .def_property_readonly(
          "angular_velocities",
          [](const py::object& self) {
            auto& s = self.cast<SimulatorHandle&>();
            return View(self, s.state.angular_velocities.data()->data(), s.model.num_segments(), 3,
                        sizeof(rod::Vector3));
          },
          "(num_segments, 3), rad/s, world frame: a read-only view.")
      .def_property_readonly(
          "multipliers",
          [](const py::object& self) {
            auto& s = self.cast<SimulatorHandle&>();
            return View(self, s.state.multipliers.data(), s.state.multipliers.size(), 0, 0);
          },
          "The XPBD multipliers lambda of the last step, 6 per joint (rows 0-2 stretch, 3-5 "
          "bend-twist), (6 num_joints,): a read-only view.");
}

}  // namespace warmstart_python
