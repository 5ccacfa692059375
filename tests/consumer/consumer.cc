// A user of the installed libraries: a conjugate gradient solve warm-started from the previous
// solution, then a few steps of a shipped rod scene. Eigen objects cross the library boundary in
// both directions (the guess and the rod state are allocated inside the libraries and freed
// here), which crashes if this file is compiled with other instruction-set flags than the
// libraries. Prints one line per part; exits non-zero if a check fails.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "rod/rod_model.h"
#include "rod/rod_state.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/conjugate_gradient.h"
#include "warmstart/linear_operator.h"
#include "warmstart/solve_with_warm_start.h"

namespace {

// 4 on the diagonal, -1 beside it: SPD with condition number below 3, so CG converges in tens of
// iterations whatever the size.
warmstart::SparseMatrix DiagonallyDominantMatrix(int size) {
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < size; ++i) {
    entries.emplace_back(i, i, 4.0);
    if (i > 0) entries.emplace_back(i, i - 1, -1.0);
    if (i + 1 < size) entries.emplace_back(i, i + 1, -1.0);
  }
  warmstart::SparseMatrix matrix(size, size);
  matrix.setFromTriplets(entries.begin(), entries.end());
  return matrix;
}

// A cold solve, then a slightly changed right-hand side started from the previous solution: the
// warm solve must converge in fewer iterations, and both residuals must meet the tolerance.
bool SolveWithAndWithoutWarmStart() {
  constexpr int kSize = 200;
  const warmstart::SparseMatrix matrix = DiagonallyDominantMatrix(kSize);
  const warmstart::SparseMatrixOperator op(matrix);
  warmstart::StoppingCriteria criteria;
  criteria.relative_tolerance = 1e-8;
  warmstart::ConjugateGradientSolver solver;
  warmstart::PreviousSolutionWarmStart warm_start;

  warmstart::Vector rhs = warmstart::Vector::Ones(kSize);
  warmstart::Vector x;  // sized by the library: its allocation is freed here
  const warmstart::SolveSummary cold =
      warmstart::SolveWithWarmStart(solver, warm_start, op, rhs, criteria, &x);
  const double cold_residual = (rhs - matrix * x).norm() / rhs.norm();

  rhs += 1e-4 * warmstart::Vector::LinSpaced(kSize, 0.0, 1.0);
  const warmstart::SolveSummary warm =
      warmstart::SolveWithWarmStart(solver, warm_start, op, rhs, criteria, &x);
  const double warm_residual = (rhs - matrix * x).norm() / rhs.norm();

  std::printf("warmstart: %s, %d iterations cold, %d warm from %s, relative residuals %.1e %.1e\n",
              solver.Name().c_str(), cold.num_iterations, warm.num_iterations,
              warm_start.Name().c_str(), cold_residual, warm_residual);
  const bool ok = cold.IsConverged() && warm.IsConverged() && cold_residual <= 1e-8 &&
                  warm_residual <= 1e-8 && warm.num_iterations < cold.num_iterations;
  if (!ok) std::printf("warmstart: FAILED: %s | %s\n", cold.BriefReport().c_str(),
                       warm.BriefReport().c_str());
  return ok;
}

// A few steps of the scene: every step finite with converged solves, and the free end lower
// (along gravity) than at the start.
bool StepTheScene(const std::string& path) {
  constexpr int kNumSteps = 5;
  rod::Scene scene;
  rod::RodModel model;
  std::string error;
  if (!rod::LoadSceneFile(path, &scene, &error) ||
      !rod::RodModel::Build(scene.rods, scene.effects, &model, &error)) {
    std::printf("rod: FAILED: %s\n", error.c_str());
    return false;
  }
  const std::unique_ptr<rod::SceneStepper> stepper =
      rod::CreateStepper(scene, model, rod::StepperExtras{}, &error);
  if (stepper == nullptr) {
    std::printf("rod: FAILED: %s\n", error.c_str());
    return false;
  }
  rod::RodState state = rod::MakeInitialState(model);
  const rod::Vector3 start = state.positions.back();
  int num_inner_iterations = 0;
  bool ok = true;
  for (int step = 0; step < kNumSteps; ++step) {
    const rod::StepSummary summary = stepper->Step(&state);
    num_inner_iterations += summary.num_inner_iterations;
    ok = ok && summary.finite && summary.num_failed_solves == 0 &&
         summary.num_unconverged_solves == 0;
  }
  const double fall = (state.positions.back() - start).dot(scene.effects.gravity.normalized());
  std::printf("rod: %d segments, %d steps with %s, %d inner iterations, free end fell %.6f m\n",
              model.num_segments(), kNumSteps, stepper->SolverName().c_str(),
              num_inner_iterations, fall);
  ok = ok && rod::IsFinite(state) && std::isfinite(fall) && fall > 0;
  if (!ok) std::printf("rod: FAILED: a step did not converge, or the rod did not fall\n");
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer <scene.json>\n");
    return 2;
  }
  const bool solved = SolveWithAndWithoutWarmStart();
  const bool stepped = StepTheScene(argv[1]);
  return solved && stepped ? 0 : 1;
}
