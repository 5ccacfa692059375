// The solvers (conjugate gradient with every preconditioner, deflated CG with its recycled space,
// Gauss-Seidel / SOR, CHOLMOD) and
// their summary as Python classes. Options are checked at construction with the library's own
// IsValid messages; every solve checks its inputs through LinearSolver::Solve's checks before the
// warm start or the solver is touched, and releases the GIL while it runs.
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <pybind11/stl.h>

#include "bindings.h"
#include "matrix_operator.h"
#include "warm_start_handle.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/deflated_conjugate_gradient.h"
#include "warmstart/gauss_seidel.h"
#include "warmstart/option_schema.h"
#include "warmstart/preconditioner.h"
#include "warmstart/solve_with_warm_start.h"

namespace warmstart_python {
namespace {

using warmstart::LinearOperator;
using warmstart::SolveSummary;
using warmstart::StoppingCriteria;
using warmstart::Vector;

// A solver object as Python holds it: one solve at a time (the library's solvers keep their
// workspace between solves).
struct SolverHandle {
  std::unique_ptr<warmstart::LinearSolver> solver;
  std::mutex mutex;
};
struct ConjugateGradientHandle : SolverHandle {};
struct DeflatedConjugateGradientHandle : SolverHandle {
  warmstart::DeflatedConjugateGradientSolver& deflated() {
    return static_cast<warmstart::DeflatedConjugateGradientSolver&>(*solver);
  }
};
struct GaussSeidelHandle : SolverHandle {};
struct CholmodHandle : SolverHandle {};
struct BlockCholeskyHandle : SolverHandle {};

// LinearSolver::Solve's input checks without the solve: the same requirements and name as the
// real solver, a DoSolve that does nothing. Its summary is invalid_input with the library's
// message exactly when the real solve would reject the input, so the binding can raise before
// the warm start predicts anything.
class InputCheck final : public warmstart::LinearSolver {
 public:
  explicit InputCheck(const warmstart::LinearSolver& solver)
      : name_(solver.Name()), requirements_(solver.requirements()) {}
  std::string Name() const override { return name_; }
  warmstart::SolverRequirements requirements() const override { return requirements_; }

 protected:
  void DoSolve(const LinearOperator&, const Vector&, const StoppingCriteria&,
               const warmstart::Bounds*, Vector*, SolveSummary* summary) override {
    summary->SetTermination(warmstart::TerminationType::kConverged, "inputs checked", 0);
  }

 private:
  std::string name_;
  warmstart::SolverRequirements requirements_;
};

void ThrowIfInvalid(const SolveSummary& summary) {
  if (summary.termination_type == warmstart::TerminationType::kInvalidInput) {
    throw py::value_error(summary.message);
  }
}

// A preconditioner's name, or ValueError with the allowed names (as the C++ option parsers).
warmstart::PreconditionerType ParsePreconditioner(const std::string& name) {
  warmstart::PreconditionerType type;
  if (!warmstart::ParsePreconditionerType(name, &type)) {
    throw py::value_error(warmstart::NotAllowedMessage(
        "preconditioner", name,
        warmstart::EnumNames(warmstart::AllPreconditionerTypes(),
                             &warmstart::PreconditionerTypeToString)));
  }
  return type;
}

template <typename Options>
void CheckOptions(const Options& options) {
  std::string error;
  if (!options.IsValid(&error)) throw py::value_error(error);
}

py::tuple Solve(SolverHandle& handle, const py::object& matrix, const py::object& rhs,
                const py::object& initial_guess, const std::shared_ptr<WarmStartHandle>& warm_start,
                double relative_tolerance, double absolute_tolerance, int max_num_iterations,
                const std::string& structure, const py::object& lower, const py::object& upper) {
  const std::shared_ptr<const MatrixOperator> op = ToOperator(matrix, structure);
  const Vector b = VectorFromArray(rhs, "b");
  Vector x;
  if (!initial_guess.is_none()) {
    if (warm_start != nullptr) {
      throw py::value_error("give either x0 or warm_start, not both (the warm start forms x0)");
    }
    x = VectorFromArray(initial_guess, "x0");
  }
  std::optional<warmstart::Bounds> bounds;
  if (!lower.is_none() || !upper.is_none()) {
    bounds.emplace();
    if (!lower.is_none()) bounds->lower = VectorFromArray(lower, "lower");
    if (!upper.is_none()) bounds->upper = VectorFromArray(upper, "upper");
  }
  StoppingCriteria criteria;
  criteria.relative_tolerance = relative_tolerance;
  criteria.absolute_tolerance = absolute_tolerance;
  criteria.max_num_iterations = max_num_iterations;

  SolveSummary summary;
  {
    py::gil_scoped_release release;
    std::unique_lock<std::mutex> solver_lock(handle.mutex, std::defer_lock);
    std::unique_lock<std::mutex> warm_start_lock;
    if (warm_start != nullptr) {
      warm_start_lock = std::unique_lock<std::mutex>(warm_start->mutex, std::defer_lock);
      std::lock(solver_lock, warm_start_lock);
    } else {
      solver_lock.lock();
    }
    Vector checked = x;
    InputCheck check(*handle.solver);
    summary = check.Solve(*op, b, criteria, &checked, bounds ? &*bounds : nullptr);
    if (summary.termination_type != warmstart::TerminationType::kInvalidInput) {
      summary = warm_start != nullptr
                    ? warmstart::SolveWithWarmStart(*handle.solver, *warm_start->warm_start, *op, b,
                                                    criteria, &x, bounds ? &*bounds : nullptr)
                    : handle.solver->Solve(*op, b, criteria, &x, bounds ? &*bounds : nullptr);
    }
  }
  if (warm_start != nullptr) warm_start->RethrowPending();
  ThrowIfInvalid(summary);
  return py::make_tuple(ArrayFromVector(x), summary);
}

template <typename Handle, typename Class>
void DefineSolve(Class& cls) {
  cls.def(
      "solve",
      [](Handle& self, const py::object& matrix, const py::object& rhs, const py::object& x0,
         const std::shared_ptr<WarmStartHandle>& warm_start, double relative_tolerance,
         double absolute_tolerance, int max_num_iterations, const std::string& structure,
         const py::object& lower, const py::object& upper) {
        return Solve(self, matrix, rhs, x0, warm_start, relative_tolerance, absolute_tolerance,
                     max_num_iterations, structure, lower, upper);
      },
      py::arg("A"), py::arg("b"), py::arg("x0") = py::none(), py::kw_only(),
      py::arg("warm_start") = nullptr, py::arg("relative_tolerance") = 1e-6,
      py::arg("absolute_tolerance") = 0.0, py::arg("max_num_iterations") = 1000,
      py::arg("structure") = "", py::arg("lower") = py::none(), py::arg("upper") = py::none(),
      R"(Solves A x = b; returns (x, SolveSummary).

A: a scipy.sparse matrix (any format, float64; copied) or a warmstart.Matrix. b, x0: 1-D float64
arrays. x0 is the initial guess (None: zero) unless warm_start forms it. The stopping rule is
||b - A x|| <= max(relative_tolerance ||b||, absolute_tolerance). structure: "spd" (default; the
matrix must be symmetric) or "general" (Gauss-Seidel only). lower, upper: box bounds (point
Gauss-Seidel only). Bad input raises ValueError or TypeError with the library's message and
changes nothing; numerical outcomes (not converged, breakdown) are in the summary, never raised.
The GIL is released during the solve.)");
}

std::string FactorizationName(warmstart::CholmodFactorization f) {
  switch (f) {
    case warmstart::CholmodFactorization::kAutomatic: return "automatic";
    case warmstart::CholmodFactorization::kSimplicial: return "simplicial";
    case warmstart::CholmodFactorization::kSupernodal: return "supernodal";
  }
  return "unknown";
}

// The counters of a factorising solver (warmstart::FactorizationStatistics) as read-only
// properties: Cholmod and BlockCholesky.
template <typename Class>
void DefineFactorizationCounters(Class& solver_class) {
  using Handle = typename Class::type;
  solver_class
      .def_property_readonly("num_symbolic_analyses", [](Handle& s) {
        return s.solver->factorization()->num_symbolic_analyses;
      })
      .def_property_readonly("num_numeric_factorizations", [](Handle& s) {
        return s.solver->factorization()->num_numeric_factorizations;
      })
      .def_property_readonly("num_reused_factorizations", [](Handle& s) {
        return s.solver->factorization()->num_reused_factorizations;
      });
}

}  // namespace

void BindSolvers(py::module_& module) {
  py::class_<SolveSummary>(module, "SolveSummary",
                           "How a solve ended and what it cost; fields not computed are -1.")
      .def_property_readonly("termination",
                             [](const SolveSummary& s) {
                               return warmstart::TerminationTypeToString(s.termination_type);
                             },
                             "converged, max_iterations, numerical_failure or invalid_input")
      .def_property_readonly("converged", &SolveSummary::IsConverged)
      .def_property_readonly("usable", &SolveSummary::IsSolutionUsable,
                             "converged or out of budget: x is a finite approximation")
      .def_readonly("message", &SolveSummary::message)
      .def_readonly("solver", &SolveSummary::solver)
      .def_readonly("num_iterations", &SolveSummary::num_iterations)
      .def_readonly("rhs_norm", &SolveSummary::rhs_norm)
      .def_readonly("tolerance", &SolveSummary::tolerance,
                    "the absolute threshold max(rtol ||b||, atol)")
      .def_readonly("initial_residual_norm", &SolveSummary::initial_residual_norm)
      .def_readonly("final_residual_norm", &SolveSummary::final_residual_norm,
                    "||b - A x|| recomputed from x")
      .def_readonly("time_in_seconds", &SolveSummary::time_in_seconds, "the solve, guess excluded")
      .def_property_readonly("residual_history",
                             [](const SolveSummary& s) {
                               return py::array_t<double>(
                                   static_cast<py::ssize_t>(s.residual_history.size()),
                                   s.residual_history.data());
                             })
      .def_readonly("warm_start", &SolveSummary::warm_start)
      .def_property_readonly("guess_status",
                             [](const SolveSummary& s) {
                               return warmstart::GuessStatusToString(s.guess_status);
                             })
      .def_readonly("guess_scale", &SolveSummary::guess_scale)
      .def_readonly("guess_time_in_seconds", &SolveSummary::guess_time_in_seconds)
      .def_readonly("recycled_dimension", &SolveSummary::recycled_dimension,
                    "DeflatedConjugateGradient: directions deflated in this solve (0: plain CG); "
                    "-1 for the other solvers")
      .def_readonly("deflated_initial_residual_norm", &SolveSummary::deflated_initial_residual_norm,
                    "DeflatedConjugateGradient: ||b - A x0|| after the Galerkin start")
      .def_readonly("recycled_space_note", &SolveSummary::recycled_space_note,
                    "DeflatedConjugateGradient: why the space was reduced or dropped, if it was")
      .def_readonly("recycled_space_seconds", &SolveSummary::recycled_space_seconds,
                    "DeflatedConjugateGradient: the part of time_in_seconds the space cost")
      .def("brief_report", &SolveSummary::BriefReport)
      .def("__repr__", [](const SolveSummary& s) { return "<SolveSummary " + s.BriefReport() + ">"; });

  py::class_<SolverHandle, std::shared_ptr<SolverHandle>> solver(
      module, "Solver", "A linear solver; keeps its workspace between solves.");
  solver.def_property_readonly("name", [](SolverHandle& s) { return s.solver->Name(); })
      .def_property_readonly("uses_initial_guess",
                             [](SolverHandle& s) { return s.solver->requirements().uses_initial_guess; })
      .def("__repr__", [](SolverHandle& s) { return "<warmstart.Solver " + s.solver->Name() + ">"; });
  DefineSolve<SolverHandle>(solver);

  py::class_<ConjugateGradientHandle, SolverHandle, std::shared_ptr<ConjugateGradientHandle>>(
      module, "ConjugateGradient",
      "Preconditioned conjugate gradient (SPD). preconditioner: none, jacobi, block_jacobi, "
      "incomplete_cholesky; block_size for block_jacobi.")
      .def(py::init([](const std::string& preconditioner, int block_size,
                       bool record_residual_history) {
             warmstart::ConjugateGradientOptions options;
             options.preconditioner = ParsePreconditioner(preconditioner);
             options.block_size = block_size;
             options.record_residual_history = record_residual_history;
             CheckOptions(options);
             auto handle = std::make_shared<ConjugateGradientHandle>();
             handle->solver = std::make_unique<warmstart::ConjugateGradientSolver>(options);
             return handle;
           }),
           py::kw_only(), py::arg("preconditioner") = "jacobi", py::arg("block_size") = 6,
           py::arg("record_residual_history") = false);

  py::class_<DeflatedConjugateGradientHandle, SolverHandle,
             std::shared_ptr<DeflatedConjugateGradientHandle>>(
      module, "DeflatedConjugateGradient",
      "Deflated preconditioned CG with a recycled Krylov space (SPD): the k approximate low "
      "eigenvectors harvested from each solve deflate the next, so one object should solve the "
      "whole sequence. preconditioner and block_size as ConjugateGradient; recycled_dimension k; "
      "harvest_num_directions, max_condition_number, max_rate_ratio as in docs/warmstart.md "
      "(\"Recycled Krylov spaces\"). A system of another size drops the space.")
      .def(py::init([](const std::string& preconditioner, int block_size, int recycled_dimension,
                       int harvest_num_directions, double max_condition_number,
                       double max_rate_ratio, bool record_residual_history) {
             warmstart::DeflatedConjugateGradientOptions options;
             options.preconditioner = ParsePreconditioner(preconditioner);
             options.block_size = block_size;
             options.recycled_dimension = recycled_dimension;
             options.harvest_num_directions = harvest_num_directions;
             options.max_condition_number = max_condition_number;
             options.max_rate_ratio = max_rate_ratio;
             options.record_residual_history = record_residual_history;
             CheckOptions(options);
             auto handle = std::make_shared<DeflatedConjugateGradientHandle>();
             handle->solver = std::make_unique<warmstart::DeflatedConjugateGradientSolver>(options);
             return handle;
           }),
           py::kw_only(), py::arg("preconditioner") = "jacobi", py::arg("block_size") = 6,
           py::arg("recycled_dimension") = 8, py::arg("harvest_num_directions") = 64,
           py::arg("max_condition_number") = 1e8, py::arg("max_rate_ratio") = 1.0,
           py::arg("record_residual_history") = false)
      .def_property_readonly(
          "recycled_dimension",
          [](DeflatedConjugateGradientHandle& s) {
            std::lock_guard<std::mutex> lock(s.mutex);
            return s.deflated().recycled_dimension();
          },
          "directions kept now (0 before the first solve and after a drop)")
      .def_property_readonly(
          "recycled_space",
          [](DeflatedConjugateGradientHandle& s) {
            std::lock_guard<std::mutex> lock(s.mutex);
            const warmstart::Matrix& w = s.deflated().recycled_space();
            // A copy (n x k, C order): the solver replaces its space at every solve.
            py::array_t<double> array({static_cast<py::ssize_t>(w.rows()),
                                       static_cast<py::ssize_t>(w.cols())});
            auto view = array.mutable_unchecked<2>();
            for (py::ssize_t i = 0; i < w.rows(); ++i) {
              for (py::ssize_t j = 0; j < w.cols(); ++j) view(i, j) = w(i, j);
            }
            return array;
          },
          "a copy of the kept directions W (n x recycled_dimension)")
      .def(
          "reset_recycled_space",
          [](DeflatedConjugateGradientHandle& s) {
            std::lock_guard<std::mutex> lock(s.mutex);
            s.deflated().ResetRecycledSpace();
          },
          "forgets the space and the plain-iteration reference rate (a new problem)");

  py::class_<GaussSeidelHandle, SolverHandle, std::shared_ptr<GaussSeidelHandle>>(
      module, "GaussSeidel",
      "Point or block Gauss-Seidel, SOR (relaxation != 1), forward or symmetric sweeps; any "
      "structure; bounds with point sweeps. One sweep counts as one iteration.")
      .def(py::init([](int block_size, double relaxation, const std::string& sweep,
                       int residual_check_interval, bool record_residual_history) {
             warmstart::GaussSeidelOptions options;
             options.block_size = block_size;
             options.relaxation = relaxation;
             if (sweep == "forward") {
               options.sweep = warmstart::SweepType::kForward;
             } else if (sweep == "symmetric") {
               options.sweep = warmstart::SweepType::kSymmetric;
             } else {
               throw py::value_error(
                   warmstart::NotAllowedMessage("sweep", sweep, {"forward", "symmetric"}));
             }
             options.residual_check_interval = residual_check_interval;
             options.record_residual_history = record_residual_history;
             CheckOptions(options);
             auto handle = std::make_shared<GaussSeidelHandle>();
             handle->solver = std::make_unique<warmstart::GaussSeidelSolver>(options);
             return handle;
           }),
           py::kw_only(), py::arg("block_size") = 1, py::arg("relaxation") = 1.0,
           py::arg("sweep") = "forward", py::arg("residual_check_interval") = 1,
           py::arg("record_residual_history") = false);

  py::class_<CholmodHandle, SolverHandle, std::shared_ptr<CholmodHandle>> cholmod(
      module, "Cholmod",
      "CHOLMOD's sparse Cholesky, the direct reference (SPD; ignores the guess). factorization: "
      "simplicial, supernodal, automatic.");
  cholmod.def(py::init([](const std::string& factorization, bool reuse_symbolic_analysis) {
             warmstart::CholmodOptions options;
             bool known = false;
             for (auto f : {warmstart::CholmodFactorization::kSimplicial,
                            warmstart::CholmodFactorization::kSupernodal,
                            warmstart::CholmodFactorization::kAutomatic}) {
               if (factorization == FactorizationName(f)) {
                 options.factorization = f;
                 known = true;
               }
             }
             if (!known) {
               throw py::value_error(warmstart::NotAllowedMessage(
                   "factorization", factorization, {"simplicial", "supernodal", "automatic"}));
             }
             options.reuse_symbolic_analysis = reuse_symbolic_analysis;
             auto handle = std::make_shared<CholmodHandle>();
             handle->solver = std::make_unique<warmstart::CholmodSolver>(options);
             return handle;
           }),
              py::kw_only(), py::arg("factorization") = "simplicial",
              py::arg("reuse_symbolic_analysis") = true);
  DefineFactorizationCounters(cholmod);

  py::class_<BlockCholeskyHandle, SolverHandle, std::shared_ptr<BlockCholeskyHandle>>
      block_cholesky(module, "BlockCholesky",
      "Sparse Cholesky with dense 6x6 block kernels, the exact solver rod assemblies with loops get "
      "(SPD; ignores the guess). A matrix from Python has no layout: its unknowns are cut into "
      "blocks of block_size rows (1..6).");
  block_cholesky.def(py::init([](int block_size, int max_num_refinements, bool reuse_symbolic_analysis) {
             warmstart::BlockCholeskyOptions options;
             options.block_size = block_size;
             options.max_num_refinements = max_num_refinements;
             options.reuse_symbolic_analysis = reuse_symbolic_analysis;
             std::string error;
             if (!options.IsValid(&error)) throw py::value_error(error);
             auto handle = std::make_shared<BlockCholeskyHandle>();
             handle->solver = std::make_unique<warmstart::BlockCholeskySolver>(options);
             return handle;
           }),
                     py::kw_only(), py::arg("block_size") = 6,
                     py::arg("max_num_refinements") = 2, py::arg("reuse_symbolic_analysis") = true);
  DefineFactorizationCounters(block_cholesky);
  block_cholesky.def_property_readonly(
      "factor_nonzeros",
      [](BlockCholeskyHandle& s) { return s.solver->factorization()->factor_nonzeros; },
      "scalar entries of L (lower triangle with the diagonal, padding excluded); -1 before the "
      "first solve");

  module.def("preconditioners", [] {
    return warmstart::EnumNames(warmstart::AllPreconditionerTypes(),
                                &warmstart::PreconditionerTypeToString);
  }, "The preconditioner names ConjugateGradient accepts.");
}

}  // namespace warmstart_python
