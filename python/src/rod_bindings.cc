// The XPBD rod simulator from Python (warmstart.rod): a scene from a file or a dict, options set by
// scene key, a learned guess from a model file, stepping with the GIL released, and the state as
// read-only numpy views of the simulator's own arrays (no copies). Wired exactly as
// `rodsim simulate` wires it (load, set options, check, build, CreateStepper), so that the same
// scene steps bit for bit the same; the steps are recorded by rodsim's SceneRunRecorder, so the
// run's summary and trajectory JSON are those rodsim writes.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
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
#include "rod/scene_run.h"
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
  int frame_every = 0;  // keep every k-th step's frame (rodsim's --frame-every); 0: no frames
  std::optional<rod::SceneRunRecorder> recorder;  // the run since construction or reset
  int last_frame_step = 0;  // num_steps_taken when the recorder last kept a frame
  std::mutex mutex;
};

std::string OptionText(const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  // repr of a float is its shortest round trip; ints print as they are.
  return py::repr(value).cast<std::string>();
}

// A scene built in Python as the JSON document ParseScene reads: dicts with str keys, lists and
// tuples, str, bool, int, float, None, and numpy scalars and arrays (as their .tolist()). Python
// ints and floats become JSON integers and floats, as the file's `0` and `0.0` do, so a dict equal
// to a file's json.load parses to the same scene. ValueError naming the key path for anything
// JSON cannot hold (NaN, inf, another type, a non-str key).
nlohmann::json JsonFromPython(const py::handle& value, const std::string& source,
                              const std::string& path) {
  const auto fail = [&](const std::string& problem) {
    return py::value_error(source + ": " + (path.empty() ? "<root>" : path) + ": " + problem);
  };
  if (value.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
  if (py::isinstance<py::int_>(value)) {
    try {
      return value.cast<long long>();
    } catch (const py::cast_error&) {
      throw fail("integer " + py::repr(value).cast<std::string>() + " out of range");
    }
  }
  if (py::isinstance<py::float_>(value)) {
    const double number = value.cast<double>();
    if (!std::isfinite(number)) {
      throw fail(py::repr(value).cast<std::string>() + " is not a JSON number (NaN and inf "
                 "cannot be scene values)");
    }
    return number;
  }
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::dict>(value)) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& [key, item] : py::reinterpret_borrow<py::dict>(value)) {
      if (!py::isinstance<py::str>(key)) {
        throw fail("key " + py::repr(key).cast<std::string>() + " is not a str");
      }
      const std::string name = key.cast<std::string>();
      object[name] = JsonFromPython(item, source, path.empty() ? name : path + "." + name);
    }
    return object;
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    nlohmann::json array = nlohmann::json::array();
    const py::sequence items = py::reinterpret_borrow<py::sequence>(value);
    for (size_t i = 0; i < items.size(); ++i) {
      array.push_back(JsonFromPython(items[i], source, path + "[" + std::to_string(i) + "]"));
    }
    return array;
  }
  // numpy scalars and arrays (numpy.float64, an array of positions): their Python values.
  if (py::isinstance<py::array>(value) || py::hasattr(value, "dtype")) {
    return JsonFromPython(value.attr("tolist")(), source, path);
  }
  throw fail("a " + py::str(py::type::of(value).attr("__name__")).cast<std::string>() +
             " is not a scene value (expected dict, list, str, bool, int, float or None)");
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
  sim->recorder.emplace(*sim->stepper, sim->state, sim->frame_every > 0);
  sim->last_frame_step = 0;
}

std::shared_ptr<SimulatorHandle> MakeSimulator(const py::object& scene, const py::dict& options,
                                               const py::object& model,
                                               const py::object& combine_with,
                                               const py::object& source_name,
                                               std::optional<int> frame_every) {
  auto sim = std::make_shared<SimulatorHandle>();
  if (frame_every.has_value()) {
    sim->frame_every = *frame_every;
    if (sim->frame_every < 1) {
      throw py::value_error("frame_every = " + std::to_string(sim->frame_every) +
                            " must be >= 1 (or None: no trajectory frames)");
    }
  }
  std::string error;
  if (py::isinstance<py::dict>(scene)) {
    const std::string source = source_name.is_none() ? "<dict>" : source_name.cast<std::string>();
    if (!rod::ParseScene(JsonFromPython(scene, source, ""), source, &sim->scene, &error)) {
      throw py::value_error(error);
    }
  } else {
    if (!source_name.is_none()) throw py::value_error("source: only for a scene given as a dict");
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
  const auto start = std::chrono::steady_clock::now();
  const void* storage[] = {sim.state.positions.data(), sim.state.orientations.data(),
                           sim.state.velocities.data(), sim.state.angular_velocities.data(),
                           sim.state.multipliers.data()};
  for (int k = 0; k < num_steps; ++k) {
    summaries.push_back(sim.stepper->Step(&sim.state));
    const rod::StepSummary& summary = summaries.back();
    ++sim.num_steps_taken;
    // RunScene's rule: every k-th step and a non-finite state; the last step is added when the
    // trajectory is written (Trajectory below).
    const bool frame = sim.frame_every > 0 &&
                       (!summary.finite || sim.num_steps_taken % sim.frame_every == 0);
    sim.recorder->AddStep(summary, *sim.stepper, sim.state, frame);
    if (frame) sim.last_frame_step = sim.num_steps_taken;
    if (!summary.finite) break;
  }
  sim.recorder->run().total_seconds +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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

py::object PythonFromJson(const nlohmann::json& json) {
  return py::module_::import("json").attr("loads")(json.dump());
}

// The summary JSON of the run so far. Called with the GIL released: the simulator's lock is only
// ever taken without it (Step holds the lock while it waits for the GIL back).
nlohmann::json Summary(SimulatorHandle& sim) {
  std::lock_guard<std::mutex> lock(sim.mutex);
  return rod::SceneRunSummaryJson(sim.scene, *sim.stepper, sim.recorder->run(), "");
}

// The trajectory JSON of the run so far, ending with the current state as rodsim's ends with its
// last step (added for the call, so that stepping on keeps the frame_every rule). GIL released.
nlohmann::json Trajectory(SimulatorHandle& sim) {
  std::lock_guard<std::mutex> lock(sim.mutex);
  if (sim.frame_every == 0) {
    throw py::value_error("trajectory: no frames were kept: create the Simulator with "
                          "frame_every=k (rodsim's --frame-every)");
  }
  rod::SceneRun& run = sim.recorder->run();
  const bool add_last = sim.last_frame_step != sim.num_steps_taken;
  if (add_last) sim.recorder->AddFrame(*sim.stepper, sim.state);
  nlohmann::json trajectory = rod::SceneRunTrajectoryJson(sim.scene, sim.model, run);
  if (add_last) run.frames.pop_back();
  return trajectory;
}

// Writes `content` to `path` as rodsim writes its outputs (through a temporary file, renamed).
void WriteText(const std::string& path, const std::string& content) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary);
    out << content;
    if (!out) throw py::value_error(path + ": cannot write the file");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    std::remove(temporary.c_str());
    throw py::value_error(path + ": cannot write the file");
  }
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
      .def_readonly("num_best_iterate_endings", &rod::StepSummary::num_best_iterate_endings)
      .def_readonly("num_multiplier_warm_starts", &rod::StepSummary::num_multiplier_warm_starts,
                    "solver.multiplier_warm_start: started from the previous step's lambda")
      .def_readonly("num_rejected_multiplier_warm_starts",
                    &rod::StepSummary::num_rejected_multiplier_warm_starts,
                    "warm starts undone by the merit safeguard")
      .def_readonly("num_multiplier_warm_start_retries",
                    &rod::StepSummary::num_multiplier_warm_start_retries,
                    "warm-started steps that did not converge, redone from the cold start")
      .def_readonly("num_missed_contact_endings", &rod::StepSummary::num_missed_contact_endings,
                    "converged projections ending with an overlap of a non-candidate contact")
      .def_readonly("num_substeps", &rod::StepSummary::num_substeps,
                    "the substeps the step ran with (more than the scene's when split)")
      .def_readonly("num_abandoned_attempts", &rod::StepSummary::num_abandoned_attempts,
                    "max_substeps: unconverged attempts run again with more substeps")
      .def_readonly("num_stalled_projections", &rod::StepSummary::num_stalled_projections,
                    "max_substeps: projections of those attempts stopped early, stalled")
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

scene: a scene file path (docs/scenes.md) or the scene as a dict with the file's keys (built in
code or json.load-ed; numpy values allowed), read by the same parser with the same messages, which
name `source` (default "<dict>") where they would name the file. options: {scene key: value},
e.g. {"solver.relative_tolerance": 1e-8, "warm_start.type": "projection"}, each checked by the
schema that declares it. model: a model file for the learned guess (as rodsim --model),
combine_with: a classical guess combined with it (as --combine-with). frame_every: keep every k-th
step's state for trajectory() (as --frame-every; None keeps none). Every step is recorded for
summary(). Bad input raises ValueError with rodsim's message.)")
      .def(py::init(&MakeSimulator), py::arg("scene"), py::arg("options") = py::dict(),
           py::kw_only(), py::arg("model") = py::none(), py::arg("combine_with") = py::none(),
           py::arg("source") = py::none(), py::arg("frame_every") = py::none())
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
            py::gil_scoped_release release;  // the lock is only taken without the GIL
            std::lock_guard<std::mutex> lock(sim.mutex);
            CreateStepper(&sim);
          },
          "Back to the rest pose with a fresh stepper (warm-start history forgotten) and a new "
          "run for summary() and trajectory(). Views taken before stay valid and show the new "
          "state.")
      .def(
          "summary",
          [](SimulatorHandle& sim) {
            nlohmann::json summary;
            {
              py::gil_scoped_release release;
              summary = Summary(sim);
            }
            return PythonFromJson(summary);
          },
          "The run since construction or reset() as a dict: the summary JSON of `rodsim simulate "
          "--summary` (docs/rod_simulator.md), from the same writer; seconds.total is the wall "
          "time spent in step() and run().")
      .def(
          "write_summary",
          [](SimulatorHandle& sim, const py::object& path) {
            const std::string file = py::str(path).cast<std::string>();
            py::gil_scoped_release release;
            WriteText(file, Summary(sim).dump(2) + "\n");
          },
          py::arg("path"), "Writes summary() as `rodsim simulate --summary` writes it.")
      .def(
          "trajectory",
          [](SimulatorHandle& sim) {
            nlohmann::json trajectory;
            {
              py::gil_scoped_release release;
              trajectory = Trajectory(sim);
            }
            return PythonFromJson(trajectory);
          },
          "The kept frames and the current state as a dict: the trajectory JSON of `rodsim "
          "simulate --trajectory` (docs/rod_simulator.md). Needs frame_every.")
      .def(
          "write_trajectory",
          [](SimulatorHandle& sim, const py::object& path) {
            const std::string file = py::str(path).cast<std::string>();
            py::gil_scoped_release release;
            WriteText(file, Trajectory(sim).dump() + "\n");
          },
          py::arg("path"),
          "Writes trajectory() as `rodsim simulate --trajectory` writes it, for `rodsim view`.")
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
