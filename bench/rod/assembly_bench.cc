// Rod assemblies against size (docs/assemblies.md): per outer iteration, the cost of assembling
// S and solving it exactly (chain solver, tree LDL^T, the block Cholesky, CHOLMOD simplicial and
// supernodal) or with Jacobi-CG from the zero guess, on chains, trees and nets, with each exact
// solver's fill and factor memory; then whole steps of RodSimulator with the default exact solver
// (and simplicial CHOLMOD on nets) and with CG and its warm starts. Prints two Markdown tables.
//
// Usage: assembly_bench [--quick]   (--quick: the small sizes only)
//        assembly_bench --memory    (memory of the exact factorisation and time per step against
//                                    size for trees and nets: direct's pick, simplicial CHOLMOD
//                                    on nets, CG+Jacobi, CG+block-Jacobi)
//        assembly_bench --nets      (the per-outer-iteration table for the nets 20x20, 51x51 and
//                                    113x113, with the METIS and nested-dissection orderings)
//        assembly_bench --block     (the block Cholesky against simplicial and supernodal CHOLMOD
//                                    on the nets 9x9, 20x20 and 51x51: time and memory of one
//                                    factorisation; then 10 steps of the 51x51 net each way)
//        assembly_bench --block-large (the same factorisation table for the 113x113 net only)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rod/assembly_generators.h"
#include "rod/block_tridiagonal_solver.h"
#include "rod/rod_kernels.h"
#include "rod/rod_simulator.h"
#include "rod/tree_ldlt_solver.h"
#include "warmstart/block_cholesky_solver.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Structure {
  std::string name;
  std::vector<rod::RodDescription> rods;
  std::vector<rod::JunctionDescription> junctions;
  bool chain = false;
  bool loop_free = true;
};

Structure Chain(int num_segments) {
  rod::RodDescription rod;  // the paper's bending rod, N segments
  rod.num_segments = num_segments;
  return {"chain", {rod}, {}, true, true};
}

Structure Tree(int depth, int segments) {
  rod::TreeOptions options;
  options.depth = depth;
  options.branching = 2;
  options.branch_angle_deg = 35;
  options.length_ratio = 0.75;
  options.segments = segments;
  options.young_modulus = 2e7;
  Structure structure{"tree(depth " + std::to_string(depth) + ")", {}, {}, false, true};
  rod::GenerateTree(options, &structure.rods, &structure.junctions);
  return structure;
}

Structure Net(int size) {
  rod::NetOptions options;
  options.rows = options.columns = size;
  options.stretch_compliance = 1e-4;
  Structure structure{"net(" + std::to_string(size) + "x" + std::to_string(size) + ")", {}, {},
                      false, false};
  rod::GenerateNet(options, &structure.rods, &structure.junctions);
  return structure;
}

// A model stepped a few times with the exact solver (a bent, moving state) and its linearised
// system at that state, assembled like the step does (blocks form, CSR kept).
struct Linearized {
  rod::RodModel model;
  rod::RodState state;
  std::vector<rod::Matrix6> jacobians_a, jacobians_b, inverse_masses;
  rod::ProjectionSystem system;
  warmstart::Vector rhs;

  void Assemble() {
    for (int j = 0; j < model.num_joints(); ++j) {
      const rod::Joint& joint = model.joints()[j];
      rod::Vector6 value;
      rod::EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                         state.positions[joint.b], state.orientations[joint.b], &value,
                         &jacobians_a[j], &jacobians_b[j]);
      rhs.segment<6>(6 * j) = -value;
      rhs.segment<3>(6 * j) += rod::Vector3(0, 1e-4, 0);  // a first-iteration-like gap
    }
    for (int s = 0; s < model.num_segments(); ++s) {
      inverse_masses[s] = rod::InverseMassMatrix(model.segments()[s], state.orientations[s]);
    }
    system.Assemble(jacobians_a, jacobians_b, inverse_masses, 0.02);
  }
};

// The structure's model under gravity (exits with the builder's message on an error).
rod::RodModel BuildModel(const Structure& structure) {
  rod::SceneEffects effects;
  effects.gravity = rod::Vector3(0, -9.81, 0);
  rod::RodModel model;
  std::string error;
  if (!rod::RodModel::Build(structure.rods, structure.junctions, effects, &model, &error)) {
    std::fprintf(stderr, "model: %s\n", error.c_str());
    std::exit(1);
  }
  return model;
}

std::unique_ptr<Linearized> Linearize(const Structure& structure) {
  auto result = std::make_unique<Linearized>();
  result->model = BuildModel(structure);
  std::string error;
  rod::SimulatorOptions options;
  options.solver.type = rod::ProjectionSolverType::kDirect;
  auto simulator = rod::RodSimulator::Create(result->model, options, &error);
  result->state = rod::MakeInitialState(result->model);
  for (int step = 0; step < 3; ++step) simulator->Step(&result->state);
  const int m = result->model.num_joints();
  result->jacobians_a.assign(m, rod::Matrix6::Zero());
  result->jacobians_b.assign(m, rod::Matrix6::Zero());
  result->inverse_masses.assign(result->model.num_segments(), rod::Matrix6::Zero());
  result->rhs.resize(6 * m);
  result->system.Initialize(result->model, rod::OperatorForm::kBlocks);
  result->Assemble();
  return result;
}

// Median wall time of `run` over `repetitions` calls (after one warm-up call), s.
double Median(int repetitions, const std::function<void()>& run) {
  run();
  std::vector<double> times;
  for (int r = 0; r < repetitions; ++r) {
    const Clock::time_point start = Clock::now();
    run();
    times.push_back(SecondsSince(start));
  }
  std::sort(times.begin(), times.end());
  return times[times.size() / 2];
}

// Bytes an exact solver's factorisation holds between solves, by the solver's own
// FactorizationBytes() (tree LDL^T, the block Cholesky, CHOLMOD; each says what it counts); -1 for
// the others (CG keeps none; the chain solver does not count its own).
double FactorizationBytes(const warmstart::LinearSolver& solver) {
  if (const auto* tree = dynamic_cast<const rod::TreeLdltSolver*>(&solver)) {
    return static_cast<double>(tree->FactorizationBytes());
  }
  if (const auto* block = dynamic_cast<const warmstart::BlockCholeskySolver*>(&solver)) {
    return static_cast<double>(block->FactorizationBytes());
  }
  if (const auto* cholmod = dynamic_cast<const warmstart::CholmodSolver*>(&solver)) {
    return static_cast<double>(cholmod->FactorizationBytes());
  }
  return -1;
}

void PerOuterIterationTable(const std::vector<Structure>& structures) {
  std::printf("| structure | segments | joints | solver | assemble (us) | solve (us) | "
              "us / segment (assemble + solve) | iterations | nnz(L) | factor memory (MB) |\n");
  std::printf("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|\n");
  const warmstart::StoppingCriteria exact{0, 1e-8, 0.0};
  const warmstart::StoppingCriteria cg_criteria{20000, 1e-6, 0.0};
  for (const Structure& structure : structures) {
    auto linearized = Linearize(structure);
    const int n = linearized->model.num_segments();
    const int repetitions = n <= 5000 ? 21 : n <= 30000 ? 5 : 3;
    const double assemble = Median(repetitions, [&] { linearized->Assemble(); });
    struct Entry {
      std::string name;
      std::unique_ptr<warmstart::LinearSolver> solver;
      warmstart::StoppingCriteria criteria;
    };
    std::vector<Entry> entries;
    if (structure.chain) {
      entries.push_back({"chain (block_tridiagonal_ldlt)",
                         std::make_unique<rod::BlockTridiagonalSolver>(), exact});
    }
    if (structure.loop_free) {
      entries.push_back({"tree_ldlt", std::make_unique<rod::TreeLdltSolver>(), exact});
    }
    // The block Cholesky is direct's pick for loops; on chains and trees it is a comparison.
    // The repetitions solve one matrix, so no factorising solver may skip the numeric
    // factorisation of a bitwise repeated matrix (each outer iteration brings a new one); the
    // symbolic analysis is kept, as in a step.
    entries.push_back({"block_cholesky",
                       std::make_unique<warmstart::BlockCholeskySolver>(
                           warmstart::BlockCholeskyOptions{.reuse_factorization = false}),
                       exact});
    warmstart::CholmodOptions simplicial, supernodal;
    simplicial.factorization = warmstart::CholmodFactorization::kSimplicial;
    supernodal.factorization = warmstart::CholmodFactorization::kSupernodal;
    simplicial.reuse_factorization = supernodal.reuse_factorization = false;
    entries.push_back({"cholmod(simplicial)", std::make_unique<warmstart::CholmodSolver>(simplicial),
                       exact});
    entries.push_back({"cholmod(supernodal)", std::make_unique<warmstart::CholmodSolver>(supernodal),
                       exact});
    if (!structure.loop_free) {
      simplicial.ordering = supernodal.ordering = warmstart::CholmodOrdering::kMetis;
      entries.push_back({"cholmod(simplicial, metis)",
                         std::make_unique<warmstart::CholmodSolver>(simplicial), exact});
      entries.push_back({"cholmod(supernodal, metis)",
                         std::make_unique<warmstart::CholmodSolver>(supernodal), exact});
      simplicial.ordering = supernodal.ordering = warmstart::CholmodOrdering::kNestedDissection;
      entries.push_back({"cholmod(simplicial, nesdis)",
                         std::make_unique<warmstart::CholmodSolver>(simplicial), exact});
      entries.push_back({"cholmod(supernodal, nesdis)",
                         std::make_unique<warmstart::CholmodSolver>(supernodal), exact});
    }
    // CG's iteration count grows with a chain's or tree's size but stays near 400 on nets, so
    // nets get CG at every size.
    if (n <= 30000 || !structure.loop_free) {
      entries.push_back({"cg(jacobi) 1e-6, zero guess",
                         std::make_unique<warmstart::ConjugateGradientSolver>(), cg_criteria});
    }
    for (Entry& entry : entries) {
      warmstart::Vector x = warmstart::Vector::Zero(linearized->rhs.size());
      warmstart::SolveSummary summary;
      const bool iterative = entry.name.rfind("cg", 0) == 0;
      const double solve = Median(iterative && n > 5000 ? 1 : repetitions, [&] {
        x.setZero();
        summary = entry.solver->Solve(linearized->system, linearized->rhs, entry.criteria, &x);
      });
      char fill[32] = "", memory[32] = "";
      if (const warmstart::FactorizationStatistics* statistics = entry.solver->factorization()) {
        std::snprintf(fill, sizeof(fill), "%.0f", statistics->factor_nonzeros);
      }
      if (const double bytes = FactorizationBytes(*entry.solver); bytes >= 0) {
        std::snprintf(memory, sizeof(memory), "%.3f", bytes / 1e6);
      }
      std::printf("| %s | %d | %d | %s | %.0f | %.0f | %.3f | %s | %s | %s |\n",
                  structure.name.c_str(), n, linearized->model.num_joints(), entry.name.c_str(),
                  1e6 * assemble, 1e6 * solve, 1e6 * (assemble + solve) / n,
                  iterative ? std::to_string(summary.num_iterations).c_str() : "-", fill, memory);
      if (!summary.IsConverged()) {
        std::printf("|  |  |  | (%s did not converge: %s) |  |  |  |  |  |  |\n",
                    entry.name.c_str(), summary.message.c_str());
      }
    }
    std::fflush(stdout);
  }
}

// num_steps steps of `simulator` from the model's initial state: wall seconds, outer and inner
// iterations and unconverged steps.
struct RunTotals {
  double seconds = 0;
  long long outer = 0, inner = 0;
  int unconverged = 0;
  // " K unconverged" after a table row, or nothing.
  std::string UnconvergedNote() const {
    return unconverged > 0 ? " " + std::to_string(unconverged) + " unconverged" : "";
  }
};

RunTotals RunSteps(const rod::RodModel& model, rod::RodSimulator* simulator, int num_steps) {
  RunTotals totals;
  rod::RodState state = rod::MakeInitialState(model);
  const Clock::time_point start = Clock::now();
  for (int step = 0; step < num_steps; ++step) {
    const rod::StepSummary summary = simulator->Step(&state);
    totals.outer += summary.num_outer_iterations;
    totals.inner += summary.num_inner_iterations;
    if (!summary.converged) ++totals.unconverged;
  }
  totals.seconds = SecondsSince(start);
  return totals;
}

void StepTable(const std::vector<Structure>& structures, int num_steps) {
  std::printf("\n| structure | segments | solver | warm start | ms / step | outer / step | "
              "inner / step |\n");
  std::printf("|---|---:|---|---|---:|---:|---:|\n");
  for (const Structure& structure : structures) {
    const rod::RodModel model = BuildModel(structure);
    std::string error;
    struct Case {
      rod::ProjectionSolverType type;
      warmstart::WarmStartType warm_start;
    };
    std::vector<Case> cases = {{rod::ProjectionSolverType::kDirect, warmstart::WarmStartType::kZero}};
    if (!structure.loop_free) {  // direct's pick before the block Cholesky, for comparison
      cases.push_back({rod::ProjectionSolverType::kCholmod, warmstart::WarmStartType::kZero});
    }
    if (model.num_segments() <= 5000) {
      for (warmstart::WarmStartType w : {warmstart::WarmStartType::kZero,
                                         warmstart::WarmStartType::kPrevious,
                                         warmstart::WarmStartType::kProjection}) {
        cases.push_back({rod::ProjectionSolverType::kConjugateGradient, w});
      }
    }
    for (const Case& c : cases) {
      rod::SimulatorOptions options;
      options.solver.type = c.type;
      options.warm_start.type = c.warm_start;
      options.solver.inner.max_num_iterations = 20000;
      auto simulator = rod::RodSimulator::Create(model, options, &error);
      const RunTotals run = RunSteps(model, simulator.get(), num_steps);
      std::printf("| %s | %d | %s | %s | %.2f | %.1f | %.0f |%s\n", structure.name.c_str(),
                  model.num_segments(), simulator->SolverName().c_str(),
                  simulator->WarmStartName().c_str(), 1e3 * run.seconds / num_steps,
                  static_cast<double>(run.outer) / num_steps,
                  static_cast<double>(run.inner) / num_steps, run.UnconvergedNote().c_str());
      std::fflush(stdout);
    }
  }
}

// The factorisation of an exact projection solver type (direct or cholmod) on the structure's
// linearised system, by the solver CreateProjectionSolver gives its model (so "direct" is the
// simulator's pick): FactorizationBytes and nnz(L), -1 where the solver reports none.
struct FactorMemory {
  double bytes = -1;
  double factor_nonzeros = -1;
};

FactorMemory MeasureFactorMemory(const Linearized& linearized, rod::ProjectionSolverType type) {
  rod::ProjectionSolverOptions options;
  options.type = type;
  const std::unique_ptr<warmstart::LinearSolver> solver =
      rod::CreateProjectionSolver(options, linearized.model);
  warmstart::StoppingCriteria criteria;
  criteria.relative_tolerance = 1e-8;
  warmstart::Vector x = warmstart::Vector::Zero(linearized.system.rows());
  solver->Solve(linearized.system, linearized.rhs, criteria, &x);
  FactorMemory memory;
  memory.bytes = FactorizationBytes(*solver);
  if (const warmstart::FactorizationStatistics* statistics = solver->factorization()) {
    memory.factor_nonzeros = statistics->factor_nonzeros;
  }
  return memory;
}

void MemoryAndTimeTable(const std::vector<Structure>& structures, int num_steps) {
  std::printf("\n| structure | segments | rows of S | solver | factor memory (MB) | bytes / row | "
              "nnz(L) | ms / step | outer / step | inner / step |\n");
  std::printf("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|\n");
  for (const Structure& structure : structures) {
    const auto linearized = Linearize(structure);
    const rod::RodModel& model = linearized->model;
    std::string error;
    const int rows = 6 * model.num_joints();
    using rod::ProjectionSolverType;
    using warmstart::PreconditionerType;
    struct Case {
      ProjectionSolverType type;
      PreconditionerType preconditioner;
    };
    std::vector<Case> cases = {{ProjectionSolverType::kDirect, PreconditionerType::kNone}};
    if (!structure.loop_free) {  // direct's pick before the block Cholesky, for comparison
      cases.push_back({ProjectionSolverType::kCholmod, PreconditionerType::kNone});
    }
    cases.push_back({ProjectionSolverType::kConjugateGradient, PreconditionerType::kJacobi});
    cases.push_back({ProjectionSolverType::kConjugateGradient, PreconditionerType::kBlockJacobi});
    for (const Case& c : cases) {
      rod::SimulatorOptions options;
      options.solver.type = c.type;
      options.solver.preconditioner = c.preconditioner;
      options.solver.inner.relative_tolerance = 1e-6;
      options.solver.inner.max_num_iterations = 20000;
      auto simulator = rod::RodSimulator::Create(model, options, &error);
      const RunTotals run = RunSteps(model, simulator.get(), num_steps);
      // CG keeps no factorisation: its preconditioner holds the inverse diagonal (Jacobi: one
      // double per row) or the 6x6 blocks' factors (block-Jacobi: 36 doubles per block).
      FactorMemory memory;
      if (c.type != ProjectionSolverType::kConjugateGradient) {
        memory = MeasureFactorMemory(*linearized, c.type);
      } else {
        memory.bytes = c.preconditioner == PreconditionerType::kJacobi
                           ? 8.0 * rows
                           : 8.0 * 36.0 * model.num_joints();
      }
      char nonzeros[32] = "";
      if (memory.factor_nonzeros >= 0) {
        std::snprintf(nonzeros, sizeof(nonzeros), "%.0f", memory.factor_nonzeros);
      }
      std::printf("| %s | %d | %d | %s | %.3f | %.0f | %s | %.2f | %.1f | %.0f |%s\n",
                  structure.name.c_str(), model.num_segments(), rows,
                  simulator->SolverName().c_str(), memory.bytes / 1e6, memory.bytes / rows,
                  nonzeros, 1e3 * run.seconds / num_steps,
                  static_cast<double>(run.outer) / num_steps,
                  static_cast<double>(run.inner) / num_steps, run.UnconvergedNote().c_str());
      std::fflush(stdout);
    }
  }
}

// Per numeric factorisation on the net's linearised system: the block Cholesky against simplicial
// and supernodal CHOLMOD, each re-factorising at every solve (reuse_factorization off), with the
// solvers' own factorisation clocks (median over the repetitions), the whole solve call (factor,
// solve, residual check), the analysis, nnz(L) and the bytes of the factor; the solutions are
// compared with simplicial CHOLMOD's. Then whole steps of the 51x51 net (the shipped
// net_large.json's net) with the block Cholesky and with simplicial CHOLMOD.
void BlockCholeskyTable(const std::vector<Structure>& nets, int num_steps) {
  std::printf("| structure | segments | rows of S | solver | analysis (ms) | factorisation (ms) | "
              "solve call (ms) | factorisation / block_cholesky's | nnz(L) | factor memory (MB) | "
              "|x - x_simplicial| / |x_simplicial| |\n");
  std::printf("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
  const warmstart::StoppingCriteria exact{0, 1e-8, 0.0};
  for (const Structure& structure : nets) {
    auto linearized = Linearize(structure);
    const int n = linearized->model.num_segments();
    const int repetitions = n <= 5000 ? 21 : 7;
    struct Entry {
      std::string name;
      std::unique_ptr<warmstart::LinearSolver> solver;
    };
    std::vector<Entry> entries;
    entries.push_back({"block_cholesky", std::make_unique<warmstart::BlockCholeskySolver>(
                                             warmstart::BlockCholeskyOptions{
                                                 .reuse_factorization = false})});
    for (auto factorization : {warmstart::CholmodFactorization::kSimplicial,
                               warmstart::CholmodFactorization::kSupernodal}) {
      warmstart::CholmodOptions options;
      options.factorization = factorization;
      options.reuse_factorization = false;
      auto solver = std::make_unique<warmstart::CholmodSolver>(options);
      const std::string name = solver->Name();
      entries.push_back({name, std::move(solver)});
    }
    struct Row {
      double analysis_ms, factorization_ms, call_ms, nonzeros, bytes;
      warmstart::Vector x;
      std::string failure;
    };
    std::vector<Row> rows;
    for (Entry& entry : entries) {
      const warmstart::FactorizationStatistics& counters = *entry.solver->factorization();
      auto factorization_seconds = [&] { return counters.factorization_seconds; };
      warmstart::Vector x = warmstart::Vector::Zero(linearized->rhs.size());
      warmstart::SolveSummary summary;
      std::vector<double> factorizations, calls;
      for (int r = 0; r <= repetitions; ++r) {  // r = 0 also analyses: not counted
        const double before = factorization_seconds();
        const Clock::time_point start = Clock::now();
        summary = entry.solver->Solve(linearized->system, linearized->rhs, exact, &x);
        const double call = SecondsSince(start);
        if (r > 0) {
          factorizations.push_back(factorization_seconds() - before);
          calls.push_back(call);
        }
      }
      std::sort(factorizations.begin(), factorizations.end());
      std::sort(calls.begin(), calls.end());
      Row row;
      row.analysis_ms = 1e3 * counters.analysis_seconds;
      row.factorization_ms = 1e3 * factorizations[factorizations.size() / 2];
      row.call_ms = 1e3 * calls[calls.size() / 2];
      row.nonzeros = counters.factor_nonzeros;
      row.bytes = FactorizationBytes(*entry.solver);
      row.x = x;
      if (!summary.IsConverged()) row.failure = summary.message;
      rows.push_back(std::move(row));
    }
    const warmstart::Vector& simplicial = rows[1].x;
    for (size_t e = 0; e < entries.size(); ++e) {
      const Row& row = rows[e];
      std::printf("| %s | %d | %d | %s | %.1f | %.2f | %.2f | %.2f | %.0f | %.1f | %.1e |\n",
                  structure.name.c_str(), n, linearized->system.rows(), entries[e].name.c_str(),
                  row.analysis_ms, row.factorization_ms, row.call_ms,
                  row.factorization_ms / rows[0].factorization_ms, row.nonzeros, row.bytes / 1e6,
                  (row.x - simplicial).norm() / simplicial.norm());
      if (!row.failure.empty()) {
        std::printf("|  |  |  | (%s did not converge: %s) |  |  |  |  |  |  |  |\n",
                    entries[e].name.c_str(), row.failure.c_str());
      }
    }
    std::fflush(stdout);
  }
  if (num_steps == 0) return;
  std::printf("\n| structure | segments | solver | ms / step | outer / step | factorisations | "
              "factorisation ms (mean) |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|\n");
  const Structure& largest = nets.back();
  const rod::RodModel model = BuildModel(largest);
  for (rod::ProjectionSolverType type :
       {rod::ProjectionSolverType::kDirect, rod::ProjectionSolverType::kCholmod}) {
    rod::SimulatorOptions options;
    options.solver.type = type;
    std::string error;
    auto simulator = rod::RodSimulator::Create(model, options, &error);
    const RunTotals run = RunSteps(model, simulator.get(), num_steps);
    rod::FactorizationStatistics statistics;
    simulator->Factorization(&statistics);
    std::printf("| %s | %d | %s | %.1f | %.1f | %d | %.1f |%s\n", largest.name.c_str(),
                model.num_segments(), simulator->SolverName().c_str(),
                1e3 * run.seconds / num_steps, static_cast<double>(run.outer) / num_steps,
                statistics.num_numeric_factorizations,
                statistics.num_numeric_factorizations > 0
                    ? 1e3 * statistics.factorization_seconds / statistics.num_numeric_factorizations
                    : 0.0,
                run.UnconvergedNote().c_str());
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  if (argc > 1 && std::strcmp(argv[1], "--memory") == 0) {
    // Trees of about 100, 1,000 and 10,000 segments, nets of about 500, 3,000 and 20,000.
    MemoryAndTimeTable({Tree(3, 7), Tree(5, 16), Tree(9, 10), Net(9), Net(20), Net(51)}, 10);
    return 0;
  }
  if (argc > 1 && std::strcmp(argv[1], "--block") == 0) {
    BlockCholeskyTable({Net(9), Net(20), Net(51)}, 10);
    return 0;
  }
  if (argc > 1 && std::strcmp(argv[1], "--block-large") == 0) {
    BlockCholeskyTable({Net(113)}, 0);  // 101,248 segments, 683,000 rows: no steps
    return 0;
  }
  if (argc > 1 && std::strcmp(argv[1], "--nets") == 0) {
    PerOuterIterationTable({Net(20), Net(51), Net(113)});
    return 0;
  }
  std::vector<Structure> structures = {Chain(1000), Tree(5, 16), Net(20)};
  if (!quick) {
    structures = {Chain(1000), Chain(10000), Chain(100000), Tree(5, 16), Tree(9, 10),
                  Tree(12, 12), Net(10), Net(20), Net(51), Net(113)};
  }
  PerOuterIterationTable(structures);
  std::vector<Structure> stepped = {Chain(1000), Tree(5, 16), Net(20)};
  if (!quick) stepped = {Chain(1000), Tree(5, 16), Tree(9, 10), Net(10), Net(20), Net(51)};
  StepTable(stepped, quick ? 5 : 20);
  return 0;
}
