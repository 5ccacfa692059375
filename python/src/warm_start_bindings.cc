// Warm starts as Python objects that persist across a sequence of solves: every classical guess,
// their Galerkin combination, one warm start per outer iteration of a nonlinear solve, a Python
// callable, and the learned guess of a graph network with a Python encoding. Every guess goes
// through WarmStart::PredictGuess and so through the library's safeguard (wrong size or
// non-finite: zero; optional energy-optimal scaling).
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/stl.h>

#include "bindings.h"
#include "bridge/learned_warm_start.h"
#include "matrix_operator.h"
#include "network_handle.h"
#include "warm_start_handle.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/option_schema.h"

namespace warmstart_python {
namespace {

using warmstart::LinearOperator;
using warmstart::Vector;

// A guess returned by Python into *guess: anything numpy turns into a vector; otherwise an
// empty guess, the safeguard's wrong size (replaced by zero). Needs the GIL.
void CopyGuess(const py::object& result, Vector* guess) {
  const auto array = py::array_t<double, py::array::forcecast>::ensure(result);
  if (!array || array.ndim() != 1) {
    PyErr_Clear();
    guess->resize(0);
    return;
  }
  guess->resize(array.size());
  for (py::ssize_t i = 0; i < array.size(); ++i) (*guess)[i] = array.data()[i];
}

// A guess from Python: predict(A, b) returns the guess (anything numpy turns into a vector; None
// or a failed conversion is a wrong-size guess, which the safeguard replaces by zero). An
// exception is captured and raised after the solve.
class CallableWarmStart final : public warmstart::WarmStart {
 public:
  CallableWarmStart(py::object predict, py::object observe, py::object reset, std::string name,
                    std::shared_ptr<PendingError> pending)
      : predict_(std::move(predict)),
        observe_(std::move(observe)),
        reset_(std::move(reset)),
        name_(std::move(name)),
        pending_(std::move(pending)) {}
  ~CallableWarmStart() override {
    py::gil_scoped_acquire acquire;
    predict_ = observe_ = reset_ = py::object();
  }
  std::string Name() const override { return name_; }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override {
    py::gil_scoped_acquire acquire;
    try {
      const py::object result = predict_(PythonMatrixOf(op), ArrayFromVector(rhs));
      if (result.is_none()) {
        guess->resize(0);
        return;
      }
      CopyGuess(result, guess);
    } catch (...) {
      pending_->Capture();
      guess->resize(0);
    }
  }
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override {
    if (observe_.is_none()) return;
    py::gil_scoped_acquire acquire;
    try {
      observe_(PythonMatrixOf(op), ArrayFromVector(rhs), ArrayFromVector(solution));
    } catch (...) {
      pending_->Capture();
    }
  }
  void DoReset() override {
    if (reset_.is_none()) return;
    py::gil_scoped_acquire acquire;
    try {
      reset_();
    } catch (...) {
      pending_->Capture();
    }
  }

 private:
  py::object predict_, observe_, reset_;
  std::string name_;
  std::shared_ptr<PendingError> pending_;
};

// The adapter side of a learned guess, in Python: encode(A, b) returns (node_features (n, d_v),
// edge_features (m, d_e), senders (m,), receivers (m,)); decode(node_outputs (n, d_v_out),
// edge_outputs (m, d_e_out), A, b) returns the guess (None: the node outputs' first column).
class PythonEncoding final : public bridge::GraphEncoding {
 public:
  PythonEncoding(py::object encode, py::object decode, std::string name,
                 std::shared_ptr<PendingError> pending)
      : encode_(std::move(encode)),
        decode_(std::move(decode)),
        name_(std::move(name)),
        pending_(std::move(pending)) {}
  ~PythonEncoding() override {
    py::gil_scoped_acquire acquire;
    encode_ = decode_ = py::object();
  }
  std::string Name() const override { return name_; }
  bool Encode(const LinearOperator& op, const Vector& rhs, gnn::Graph* graph,
              std::string* error) override {
    py::gil_scoped_acquire acquire;
    try {
      const py::tuple parts = encode_(PythonMatrixOf(op), ArrayFromVector(rhs));
      if (parts.size() != 4) {
        *error = "encode must return (node_features, edge_features, senders, receivers)";
        return false;
      }
      *graph = GraphFromArrays(parts[0], parts[1], parts[2], parts[3]);
      return true;
    } catch (py::error_already_set& e) {
      *error = e.what();
      pending_->Capture();
    } catch (std::exception& e) {
      *error = e.what();
      pending_->Capture();
    }
    return false;
  }
  void Decode(const gnn::GraphOutputs& outputs, const LinearOperator& op, const Vector& rhs,
              Vector* guess) override {
    py::gil_scoped_acquire acquire;
    try {
      if (decode_.is_none()) {
        if (outputs.node.rows() >= 1 && outputs.node.cols() == guess->size()) {
          *guess = outputs.node.row(0).transpose().cast<double>();
        }
        return;
      }
      const py::object result = decode_(OutputArray(outputs.node), OutputArray(outputs.edge),
                                        PythonMatrixOf(op), ArrayFromVector(rhs));
      CopyGuess(result, guess);
    } catch (...) {
      pending_->Capture();
      guess->resize(0);
    }
  }

 private:
  py::object encode_, decode_;
  std::string name_;
  std::shared_ptr<PendingError> pending_;
};

// A slot of an OuterIterationWarmStart that is a warm start Python also holds: the composite owns
// its slots, so it owns this forwarder, which shares the Python object's warm start. The slot's
// own safeguard and counters apply (the composite's safeguard then sees a finite guess).
class SharedSlot final : public warmstart::WarmStart {
 public:
  explicit SharedSlot(std::shared_ptr<warmstart::WarmStart> slot) : slot_(std::move(slot)) {}
  std::string Name() const override { return slot_->Name(); }

 protected:
  void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) override {
    slot_->PredictGuess(op, rhs, guess);
  }
  void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                         const Vector& solution) override {
    slot_->ObserveSolution(op, rhs, solution);
  }
  void DoReset() override { slot_->Reset(); }
  bool DoHasInformedGuess(int size) const override { return slot_->HasInformedGuess(size); }
  void DoBeginOuterIteration(int outer_iteration) override {
    slot_->BeginOuterIteration(outer_iteration);
  }

 private:
  std::shared_ptr<warmstart::WarmStart> slot_;
};

std::shared_ptr<WarmStartHandle> Wrap(std::shared_ptr<warmstart::WarmStart> warm_start,
                                      bool energy_optimal_scaling) {
  auto handle = std::make_shared<WarmStartHandle>();
  warm_start->set_safeguard_options({.energy_optimal_scaling = energy_optimal_scaling});
  handle->warm_start = std::move(warm_start);
  return handle;
}

}  // namespace

void BindWarmStarts(py::module_& module) {
  py::class_<WarmStartHandle, std::shared_ptr<WarmStartHandle>>(
      module, "WarmStart",
      "A guess for a sequence of solves (pass it as solve(..., warm_start=w)); keeps its history "
      "between solves. Every guess passes the safeguard: wrong size or NaN/inf becomes zero, and "
      "with energy_optimal_scaling the guess is scaled by (x0'b)/(x0'Ax0).")
      .def_property_readonly("name", [](WarmStartHandle& w) { return w.warm_start->Name(); })
      .def_property(
          "energy_optimal_scaling",
          [](WarmStartHandle& w) { return w.warm_start->safeguard_options().energy_optimal_scaling; },
          [](WarmStartHandle& w, bool on) {
            std::lock_guard<std::mutex> lock(w.mutex);
            w.warm_start->set_safeguard_options({.energy_optimal_scaling = on});
          })
      .def_property_readonly("num_predictions",
                             [](WarmStartHandle& w) { return w.warm_start->num_predictions(); })
      .def_property_readonly("num_rejected_guesses",
                             [](WarmStartHandle& w) { return w.warm_start->num_rejected_guesses(); })
      .def_property_readonly("num_scaled_guesses",
                             [](WarmStartHandle& w) { return w.warm_start->num_scaled_guesses(); })
      .def_property_readonly(
          "num_ignored_observations",
          [](WarmStartHandle& w) { return w.warm_start->num_ignored_observations(); })
      .def(
          "predict",
          [](WarmStartHandle& w, const py::object& matrix, const py::object& rhs,
             const std::string& structure) {
            const auto op = ToOperator(matrix, structure);
            const Vector b = VectorFromArray(rhs, "b");
            if (b.size() != op->rows()) {
              throw py::value_error("rhs has " + std::to_string(b.size()) +
                                    " entries, operator has " + std::to_string(op->rows()) +
                                    " rows");
            }
            Vector guess;
            warmstart::GuessReport report;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(w.mutex);
              report = w.warm_start->PredictGuess(*op, b, &guess);
            }
            w.RethrowPending();
            return py::make_tuple(ArrayFromVector(guess),
                                  warmstart::GuessStatusToString(report.status));
          },
          py::arg("A"), py::arg("b"), py::kw_only(), py::arg("structure") = "",
          "The safeguarded guess for A x = b and what the safeguard did: (guess, status).")
      .def(
          "observe",
          [](WarmStartHandle& w, const py::object& matrix, const py::object& rhs,
             const py::object& solution, const std::string& structure) {
            const auto op = ToOperator(matrix, structure);
            const Vector b = VectorFromArray(rhs, "b");
            const Vector x = VectorFromArray(solution, "x");
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(w.mutex);
              w.warm_start->ObserveSolution(*op, b, x);
            }
            w.RethrowPending();
          },
          py::arg("A"), py::arg("b"), py::arg("x"), py::kw_only(), py::arg("structure") = "",
          "Tells the warm start the solution of A x = b (solve does this itself).")
      .def("reset",
           [](WarmStartHandle& w) {
             {
               py::gil_scoped_release release;
               std::lock_guard<std::mutex> lock(w.mutex);
               w.warm_start->Reset();
             }
             w.RethrowPending();
           },
           "Forgets the history.")
      .def(
          "begin_outer_iteration",
          [](WarmStartHandle& w, int outer_iteration) {
            if (outer_iteration < 0) {
              throw py::value_error("outer_iteration = " + std::to_string(outer_iteration) +
                                    " must be >= 0");
            }
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(w.mutex);
            w.warm_start->BeginOuterIteration(outer_iteration);
          },
          py::arg("outer_iteration"),
          "Says which outer iteration of a nonlinear solve the next solves are for (0: the first "
          "system of a step), as the library's outer loop does before each solve. "
          "OuterIterationWarmStart picks its slot by it; other warm starts ignore it.")
      .def(
          "has_informed_guess",
          [](WarmStartHandle& w, int size) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(w.mutex);
            return w.warm_start->HasInformedGuess(size);
          },
          py::arg("size"),
          "Whether a guess for `size` unknowns would come from history or a model rather than "
          "the zero fallback.")
      .def_property_readonly(
          "slots",
          [](WarmStartHandle& w) {
            if (dynamic_cast<warmstart::OuterIterationWarmStart*>(w.warm_start.get()) == nullptr) {
              throw py::attribute_error("slots: only an OuterIterationWarmStart has slots");
            }
            return w.members;
          },
          "An OuterIterationWarmStart's slots (the objects it was given), slot k serving outer "
          "iteration k and the last every later one.")
      .def_property_readonly(
          "current_slot",
          [](WarmStartHandle& w) {
            const auto* outer =
                dynamic_cast<warmstart::OuterIterationWarmStart*>(w.warm_start.get());
            if (outer == nullptr) {
              throw py::attribute_error("current_slot: only an OuterIterationWarmStart has slots");
            }
            return outer->current_slot();
          },
          "The slot begin_outer_iteration selected (OuterIterationWarmStart).")
      .def("__repr__",
           [](WarmStartHandle& w) { return "<warmstart.WarmStart " + w.warm_start->Name() + ">"; });

  module.def(
      "ClassicalWarmStart",
      [](const std::string& type, int extrapolation_order, int projection_num_vectors,
         bool energy_optimal_scaling) {
        warmstart::ClassicalWarmStartOptions options;
        if (!warmstart::ParseWarmStartType(type, &options.type)) {
          throw py::value_error(warmstart::NotAllowedMessage(
              "type", type,
              warmstart::EnumNames(warmstart::AllWarmStartTypes(),
                                   &warmstart::WarmStartTypeToString)));
        }
        options.extrapolation_order = extrapolation_order;
        options.projection_num_vectors = projection_num_vectors;
        options.safeguard.energy_optimal_scaling = energy_optimal_scaling;
        std::string error;
        std::shared_ptr<warmstart::WarmStart> warm_start =
            warmstart::CreateClassicalWarmStart(options, &error);
        if (warm_start == nullptr) throw py::value_error(error);
        return Wrap(std::move(warm_start), energy_optimal_scaling);
      },
      py::arg("type") = "zero", py::kw_only(), py::arg("extrapolation_order") = 1,
      py::arg("projection_num_vectors") = 4, py::arg("energy_optimal_scaling") = false,
      R"(A classical guess: zero, previous, extrapolation (extrapolation_order 1 or 2) or
projection (Fischer's projection onto the last projection_num_vectors solutions, 1 to 64).
Options are checked with the library's messages.)");

  module.def("warm_start_types", [] {
    return warmstart::EnumNames(warmstart::AllWarmStartTypes(), &warmstart::WarmStartTypeToString);
  }, "The classical guess names ClassicalWarmStart accepts.");

  module.def(
      "GalerkinCombination",
      [](const std::vector<std::shared_ptr<WarmStartHandle>>& members, bool energy_optimal_scaling) {
        if (members.empty()) throw py::value_error("GalerkinCombination needs at least one member");
        std::vector<warmstart::WarmStart*> pointers;
        for (const auto& member : members) {
          if (member == nullptr) throw py::value_error("GalerkinCombination: a member is None");
          pointers.push_back(member->warm_start.get());
        }
        auto handle = Wrap(std::make_shared<warmstart::GalerkinCombinationWarmStart>(pointers),
                           energy_optimal_scaling);
        handle->members = members;
        return handle;
      },
      py::arg("members"), py::kw_only(), py::arg("energy_optimal_scaling") = false,
      "The best guess in the A-norm within the span of the members' guesses (never worse than "
      "any member). The members are shared, not copied: do not solve with them elsewhere at the "
      "same time.");

  module.def(
      "OuterIterationWarmStart",
      [](const std::vector<std::shared_ptr<WarmStartHandle>>& slots, bool energy_optimal_scaling) {
        if (slots.empty()) throw py::value_error("OuterIterationWarmStart needs at least one slot");
        std::vector<std::unique_ptr<warmstart::WarmStart>> forwarders;
        for (size_t k = 0; k < slots.size(); ++k) {
          if (slots[k] == nullptr) {
            throw py::value_error("OuterIterationWarmStart: slot " + std::to_string(k) +
                                  " is None");
          }
          for (size_t j = 0; j < k; ++j) {
            if (slots[j] == slots[k]) {
              throw py::value_error("OuterIterationWarmStart: slots " + std::to_string(j) +
                                    " and " + std::to_string(k) +
                                    " are the same object (each slot keeps its own history; "
                                    "create one warm start per slot)");
            }
          }
          forwarders.push_back(std::make_unique<SharedSlot>(slots[k]->warm_start));
        }
        auto handle = Wrap(std::make_shared<warmstart::OuterIterationWarmStart>(
                               std::move(forwarders)),
                           energy_optimal_scaling);
        handle->members = slots;
        return handle;
      },
      py::arg("slots"), py::kw_only(), py::arg("energy_optimal_scaling") = false,
      R"(One warm start per outer iteration of a nonlinear solve
(warmstart::OuterIterationWarmStart): slot k serves outer iteration k and the last slot every later one, selected by
begin_outer_iteration(k) before each solve, so that "previous" in slot k is the last step's
solution of the same outer iteration. Each slot observes only the solutions of the systems it
predicted for. The slots are shared, not copied: do not solve with them elsewhere at the same time.
E.g. OuterIterationWarmStart([ClassicalWarmStart("previous") for _ in range(4)]).)");

  module.def(
      "CallableWarmStart",
      [](py::object predict, py::object observe, py::object reset, const std::string& name,
         bool energy_optimal_scaling) {
        if (!PyCallable_Check(predict.ptr())) throw py::type_error("predict must be callable");
        auto pending = std::make_shared<PendingError>();
        auto handle = Wrap(std::make_shared<CallableWarmStart>(std::move(predict), std::move(observe),
                                                               std::move(reset), name, pending),
                           energy_optimal_scaling);
        handle->pending = pending;
        return handle;
      },
      py::arg("predict"), py::kw_only(), py::arg("observe") = py::none(),
      py::arg("reset") = py::none(), py::arg("name") = "python",
      py::arg("energy_optimal_scaling") = false,
      R"(A guess from Python: predict(A, b) -> x0 (A as given to solve, b a float64 copy).
The guess passes the same safeguard as every guess: a wrong size, None or NaN/inf gives the zero
guess (summary.guess_status says so). observe(A, b, x) receives each usable solution, reset()
the reset. An exception raised by a callback is raised again when the solve returns.)");

  module.def(
      "LearnedWarmStart",
      [](const std::shared_ptr<NetworkHandle>& network, py::object encode, py::object decode,
         const std::string& name, bool energy_optimal_scaling) {
        if (network == nullptr) throw py::value_error("LearnedWarmStart needs a GraphNetwork");
        if (!PyCallable_Check(encode.ptr())) throw py::type_error("encode must be callable");
        auto pending = std::make_shared<PendingError>();
        auto encoding =
            std::make_shared<PythonEncoding>(std::move(encode), std::move(decode), name, pending);
        auto handle = Wrap(std::make_shared<bridge::LearnedWarmStart>(network->network, encoding),
                           energy_optimal_scaling);
        handle->pending = pending;
        return handle;
      },
      py::arg("network"), py::arg("encode"), py::arg("decode") = py::none(), py::kw_only(),
      py::arg("name") = "python", py::arg("energy_optimal_scaling") = false,
      R"(The guess of a graph network (a model file, GraphNetwork.load) through the bridge: the
network runs in C++ on the graph encode(A, b) returns, (node_features (n, d_v), edge_features
(m, d_e), senders (m,), receivers (m,)); decode(node_outputs, edge_outputs, A, b) turns the outputs
into the guess (default: the first node output per node). A graph the network does not fit gives
the zero guess (counted, as in C++); the guess passes the safeguard.)");
}

}  // namespace warmstart_python
