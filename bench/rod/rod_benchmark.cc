// Per-stage costs of the rod simulator against N: assembling S by blocks, the direct block
// LDL^T solve, CHOLMOD, one Jacobi-CG solve, the three operator applies, and a whole step.
// The systems are those of the paper's bending rod after 10 steps (a bent, moving rod).
#include <benchmark/benchmark.h>

#include <memory>

#include "rod/block_tridiagonal_solver.h"
#include "rod/rod_kernels.h"
#include "rod/rod_simulator.h"
#include "rod/paper_scenarios.h"
#include "warmstart/cholmod_solver.h"
#include "warmstart/conjugate_gradient.h"

namespace {

// The residual check of the direct solves (1e-8 relative).
const warmstart::StoppingCriteria kDirect{0, 1e-8, 0.0};

// The bending rod of N segments, stepped 10 times with the direct solver, linearised.
struct Fixture {
  explicit Fixture(int num_segments, rod::OperatorForm form = rod::OperatorForm::kAssembled) {
    rod::RodDescription description = rod::PaperBendingRod();
    description.num_segments = num_segments;
    rod::SceneEffects effects;
    effects.gravity = rod::Vector3(0, -9.81, 0);
    std::string error;
    rod::RodModel::Build({description}, effects, &model, &error);
    rod::SimulatorOptions options;
    options.solver.type = rod::ProjectionSolverType::kDirect;
    auto simulator = rod::RodSimulator::Create(model, options, &error);
    state = rod::MakeInitialState(model);
    for (int step = 0; step < 10; ++step) simulator->Step(&state);
    for (const rod::Joint& joint : model.joints()) {
      rod::Vector6 value;
      rod::Matrix6 ja, jb;
      rod::EvaluateJoint(joint, state.positions[joint.a], state.orientations[joint.a],
                         state.positions[joint.b], state.orientations[joint.b], &value, &ja, &jb);
      jacobians_a.push_back(ja);
      jacobians_b.push_back(jb);
      values.push_back(value);
    }
    for (int s = 0; s < model.num_segments(); ++s) {
      inverse_masses.push_back(rod::InverseMassMatrix(model.segments()[s], state.orientations[s]));
    }
    system.Initialize(model, form);
    system.Assemble(jacobians_a, jacobians_b, inverse_masses, 0.02);
    rhs.resize(model.num_constraint_rows());
    for (int j = 0; j < model.num_joints(); ++j) {
      rhs.segment<6>(6 * j) = -values[j];
      rhs.segment<3>(6 * j) += rod::Vector3(0, 1e-3, 0);  // a first-iteration-like gap
    }
  }
  rod::RodModel model;
  rod::RodState state;
  std::vector<rod::Matrix6> jacobians_a, jacobians_b, inverse_masses;
  std::vector<rod::Vector6> values;
  rod::ProjectionSystem system;
  warmstart::Vector rhs;
};

void BM_AssembleByBlocks(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  for (auto _ : bench) {
    fixture.system.Assemble(fixture.jacobians_a, fixture.jacobians_b,
                            fixture.inverse_masses, 0.02);
    benchmark::ClobberMemory();
  }
}

void BM_LinearizeJointsAndMasses(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  for (auto _ : bench) {
    for (int j = 0; j < fixture.model.num_joints(); ++j) {
      const rod::Joint& joint = fixture.model.joints()[j];
      rod::EvaluateJoint(joint, fixture.state.positions[joint.a], fixture.state.orientations[joint.a],
                         fixture.state.positions[joint.b], fixture.state.orientations[joint.b],
                         &fixture.values[j], &fixture.jacobians_a[j], &fixture.jacobians_b[j]);
    }
    for (int s = 0; s < fixture.model.num_segments(); ++s) {
      fixture.inverse_masses[s] =
          rod::InverseMassMatrix(fixture.model.segments()[s], fixture.state.orientations[s]);
    }
    benchmark::ClobberMemory();
  }
}

void BM_DirectBlockLdlt(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  rod::BlockTridiagonalSolver solver;
  warmstart::Vector x = warmstart::Vector::Zero(fixture.rhs.size());
  for (auto _ : bench) {
    solver.Solve(fixture.system, fixture.rhs, kDirect, &x);
    benchmark::DoNotOptimize(x.data());
  }
}

void BM_DirectFactorizeAndSolveOnly(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  rod::BlockTridiagonalSolver solver;
  warmstart::Vector x = warmstart::Vector::Zero(fixture.rhs.size());
  for (auto _ : bench) {
    solver.Factorize(fixture.system.diagonal_blocks(), fixture.system.upper_blocks());
    solver.SolveFactorized(fixture.rhs, &x);
    benchmark::DoNotOptimize(x.data());
  }
}

void BM_CholmodSimplicial(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  warmstart::CholmodSolver solver;
  warmstart::Vector x = warmstart::Vector::Zero(fixture.rhs.size());
  for (auto _ : bench) {
    solver.Solve(fixture.system, fixture.rhs, kDirect, &x);
    benchmark::DoNotOptimize(x.data());
  }
}

void BM_JacobiConjugateGradient1e6(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  warmstart::ConjugateGradientSolver solver;
  warmstart::Vector x;
  int iterations = 0;
  for (auto _ : bench) {
    x.setZero(fixture.rhs.size());
    iterations = solver.Solve(fixture.system, fixture.rhs, {100000, 1e-6, 0.0}, &x).num_iterations;
    benchmark::DoNotOptimize(x.data());
  }
  bench.counters["iterations"] = iterations;
}

template <rod::OperatorForm kForm>
void BM_Apply(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)), kForm);
  warmstart::Vector y(fixture.rhs.size());
  for (auto _ : bench) {
    fixture.system.Apply(fixture.rhs, y);
    benchmark::DoNotOptimize(y.data());
  }
}

void BM_StepDirect(benchmark::State& bench) {
  Fixture fixture(static_cast<int>(bench.range(0)));
  rod::SimulatorOptions options;
  options.solver.type = rod::ProjectionSolverType::kDirect;
  std::string error;
  auto simulator = rod::RodSimulator::Create(fixture.model, options, &error);
  rod::RodState state = fixture.state;
  for (auto _ : bench) {
    simulator->Step(&state);
    benchmark::ClobberMemory();
  }
}

#define ROD_SIZES Arg(10)->Arg(30)->Arg(100)->Arg(300)->Arg(1000)->Unit(benchmark::kMicrosecond)
BENCHMARK(BM_LinearizeJointsAndMasses)->ROD_SIZES;
BENCHMARK(BM_AssembleByBlocks)->ROD_SIZES;
BENCHMARK(BM_DirectBlockLdlt)->ROD_SIZES;
BENCHMARK(BM_DirectFactorizeAndSolveOnly)->ROD_SIZES;
BENCHMARK(BM_CholmodSimplicial)->ROD_SIZES;
BENCHMARK(BM_JacobiConjugateGradient1e6)->ROD_SIZES;
BENCHMARK(BM_Apply<rod::OperatorForm::kAssembled>)->ROD_SIZES;
BENCHMARK(BM_Apply<rod::OperatorForm::kBlocks>)->ROD_SIZES;
BENCHMARK(BM_Apply<rod::OperatorForm::kMatrixFree>)->ROD_SIZES;
BENCHMARK(BM_StepDirect)->ROD_SIZES;

}  // namespace

BENCHMARK_MAIN();
