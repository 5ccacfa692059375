// petsc_sequences: a sequence of linear systems solved by PETSc's CG under each initial guess,
// PETSc's own (fischer, pod) and the library's (-ksp_guess_type warmstart), over however many
// ranks mpiexec starts. The sequence is the implicit heat equation on the unit square,
// u_t = kappa Laplace u + f, backward Euler with 5-point differences on a grid x grid interior
// mesh and zero Dirichlet boundary: (I + dt kappa L) u^{n+1} = u^n + dt f(t_{n+1}), with a heat
// source circling the square once per `period`. The operator is the same every step (as in
// PETSc's own use of these guesses), the right-hand sides change. Prints one table row per guess:
// iterations, KSPSolve wall time (the guesses run inside KSPSolve, so their cost is included) and
// the ratios to the zero guess. Stopping rule: ||b - A x|| <= rtol ||b|| (unpreconditioned
// norm, KSPConvergedDefault, which measures against ||b|| also for a nonzero guess), checked
// afterwards on every solve (exit status 2 if one did not meet it).
//
// With -problem rod, the sequence is instead the rod projection systems S dlambda = b of a scene
// (-scene, default scenes/net.json: 3,040 segments joined at 400 crossings): the scene is
// stepped on rank 0 with Jacobi-CG and the assembled operator, the system of each step's first
// outer iteration is recorded, broadcast, and replayed on all ranks with a new matrix per system
// (the operator changes every step, so PETSc resets its fischer and pod guesses at every solve).
// The rod sequence also records each system's state, for the guess "learned": the rod network
// (-model, default models/net.json) per rank on its joints and their halo (rod::
// RodPetscLearnedGuess, adapters/rod/petsc), given each rank's own segments' state before each
// solve; its scatters, projection base and inference run inside KSPSolve and are timed with it.
// The rod systems are split over the ranks in whole joints (6 rows).
//
// On a shared machine the wall times vary with the load: -repeats N runs the whole list N times,
// interleaved, and reports each guess's fastest run (the iterations are the same every time).
//
//   mpiexec -n K petsc_sequences [-problem heat|rod] [-grid 160] [-steps 60] [-dt 0.01]
//                                [-scene scenes/net.json] [-rtol 1e-8] [-repeats 1]
//                                [-guesses a,b,...] [-model models/net.json]
// where each guess is zero, fischer1, fischer2, pod, or a warmstart type (previous,
// extrapolation, projection, recycled), optionally with :<history size>, e.g. projection:10, or
// (rod only, and in the rod's default list) learned.
#include <petscksp.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "rod/rod_learned_warm_start.h"
#include "rod/rod_petsc_learned_guess.h"
#include "rod/rod_state.h"
#include "rod/step_context.h"
#include "rod/scene.h"
#include "rod/scene_stepper.h"
#include "warmstart/warm_start.h"
#include "warmstart_petsc/eigen_conversion.h"
#include "warmstart_petsc/stopping_rule.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace {

struct HeatProblem {
  PetscInt grid = 160;
  PetscInt steps = 60;
  PetscInt repeats = 1;
  PetscReal dt = 0.01;
  PetscReal kappa = 1.0;
  PetscReal period = 0.6;  // s per circle of the source
  PetscReal rtol = 1e-8;
};

PetscErrorCode AssembleOperator(const HeatProblem& p, Mat* a) {
  const PetscInt n = p.grid * p.grid;
  const PetscReal h = 1.0 / (p.grid + 1);
  const PetscReal c = p.dt * p.kappa / (h * h);
  PetscFunctionBeginUser;
  PetscCall(MatCreateAIJ(PETSC_COMM_WORLD, PETSC_DECIDE, PETSC_DECIDE, n, n, 5, nullptr, 2, nullptr, a));
  PetscInt first = 0, end = 0;
  PetscCall(MatGetOwnershipRange(*a, &first, &end));
  for (PetscInt row = first; row < end; ++row) {
    const PetscInt i = row % p.grid, j = row / p.grid;
    PetscInt cols[5];
    PetscScalar values[5];
    int k = 0;
    cols[k] = row, values[k++] = 1.0 + 4.0 * c;
    if (i > 0) cols[k] = row - 1, values[k++] = -c;
    if (i < p.grid - 1) cols[k] = row + 1, values[k++] = -c;
    if (j > 0) cols[k] = row - p.grid, values[k++] = -c;
    if (j < p.grid - 1) cols[k] = row + p.grid, values[k++] = -c;
    PetscCall(MatSetValues(*a, 1, &row, k, cols, values, INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(*a, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(*a, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(0);
}

// b = u + dt f(t): a Gaussian source of width 0.05 circling the centre at radius 0.25.
PetscErrorCode AssembleRhs(const HeatProblem& p, Vec u, PetscReal t, Vec b) {
  const PetscReal h = 1.0 / (p.grid + 1);
  const PetscReal angle = 2.0 * PETSC_PI * t / p.period;
  const PetscReal cx = 0.5 + 0.25 * std::cos(angle), cy = 0.5 + 0.25 * std::sin(angle);
  PetscInt first = 0, end = 0;
  PetscFunctionBeginUser;
  PetscCall(VecGetOwnershipRange(b, &first, &end));
  const PetscScalar* uu = nullptr;
  PetscScalar* bb = nullptr;
  PetscCall(VecGetArrayRead(u, &uu));
  PetscCall(VecGetArray(b, &bb));
  for (PetscInt row = first; row < end; ++row) {
    const PetscReal x = (row % p.grid + 1) * h, y = (row / p.grid + 1) * h;
    const PetscReal r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
    bb[row - first] = uu[row - first] + p.dt * 100.0 * std::exp(-r2 / (2 * 0.05 * 0.05));
  }
  PetscCall(VecRestoreArray(b, &bb));
  PetscCall(VecRestoreArrayRead(u, &uu));
  PetscFunctionReturn(0);
}

// Records the system of each step's first outer iteration and guesses zero (the scene's own
// solve is only the means of getting the sequence).
class RecordingWarmStart final : public warmstart::WarmStart {
 public:
  std::vector<warmstart::SparseMatrix> matrices;
  std::vector<warmstart::Vector> rhs;
  std::vector<rod::RodState> states;  // of each system (positions and orientations)
  std::string Name() const override { return "recording"; }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator& op, const warmstart::Vector& b,
                      warmstart::Vector* guess) override {
    const rod::RodStepContext* context = rod::RodContextOf(op);
    if (outer_iteration_ == 0 && op.sparse_matrix() != nullptr && context != nullptr &&
        context->state != nullptr) {
      matrices.push_back(*op.sparse_matrix());
      rhs.push_back(b);
      states.push_back(*context->state);
    }
    guess->setZero(op.rows());
  }
  void DoBeginOuterIteration(int outer_iteration) override { outer_iteration_ = outer_iteration; }
  bool DoHasInformedGuess(int) const override { return false; }

 private:
  int outer_iteration_ = 0;
};

// Steps the scene on rank 0 and gives every rank the recorded systems and states; every rank
// builds the scene's model (the learned guess needs it on every rank).
PetscErrorCode RecordRodSequence(const std::string& path, PetscInt steps, rod::RodModel* model,
                                 std::vector<warmstart::SparseMatrix>* matrices,
                                 std::vector<warmstart::Vector>* rhs,
                                 std::vector<rod::RodState>* states) {
  PetscMPIInt rank = 0;
  PetscFunctionBeginUser;
  PetscCallMPI(MPI_Comm_rank(PETSC_COMM_WORLD, &rank));
  int ok = 1;
  std::string error;
  RecordingWarmStart recorder;
  rod::Scene scene;
  ok = rod::LoadSceneFile(path, &scene, &error) &&
       rod::SetSceneOption("solver.type", "cg", "-problem rod", &scene, &error) &&
       rod::SetSceneOption("solver.operator", "assembled", "-problem rod", &scene, &error) &&
       // The distributed learned guess has no contact rows (RodPetscLearnedGuess refuses them):
       // the contacts of a scene that couples them are recorded as separate passes instead, so
       // every recorded system has the joints' rows only.
       rod::SetSceneOption("solver.contact_projection", "alternating", "-problem rod", &scene,
                           &error) &&
       rod::BuildSceneModel(scene, model, &error);
  if (rank == 0 && ok) {
    std::unique_ptr<rod::SceneStepper> stepper;
    stepper = rod::CreateStepper(scene, *model, {}, &error);
    ok = ok && stepper != nullptr && stepper->xpbd() != nullptr;
    if (ok) {
      stepper->xpbd()->set_warm_start(&recorder);
      rod::RodState state = rod::MakeInitialState(*model);
      for (PetscInt step = 0; step < steps; ++step) stepper->Step(&state);
    }
  }
  int all_ok = 0;
  PetscCallMPI(MPI_Allreduce(&ok, &all_ok, 1, MPI_INT, MPI_MIN, PETSC_COMM_WORLD));
  PetscCheck(all_ok, PETSC_COMM_WORLD, PETSC_ERR_USER, "-scene %s: %s", path.c_str(),
             !ok ? error.c_str() : "see rank 0");
  long long count = static_cast<long long>(recorder.matrices.size());
  PetscCallMPI(MPI_Bcast(&count, 1, MPI_LONG_LONG, 0, PETSC_COMM_WORLD));
  matrices->resize(count);
  rhs->resize(count);
  states->resize(count);
  for (long long k = 0; k < count; ++k) {
    warmstart::SparseMatrix& a = (*matrices)[k];
    warmstart::Vector& b = (*rhs)[k];
    long long sizes[2] = {0, 0};  // rows, non-zeros
    if (rank == 0) {
      a = std::move(recorder.matrices[k]);
      a.makeCompressed();
      b = std::move(recorder.rhs[k]);
      sizes[0] = a.rows();
      sizes[1] = a.nonZeros();
    }
    PetscCallMPI(MPI_Bcast(sizes, 2, MPI_LONG_LONG, 0, PETSC_COMM_WORLD));
    if (rank != 0) {
      a.resize(sizes[0], sizes[0]);
      a.resizeNonZeros(sizes[1]);
      b.resize(sizes[0]);
    }
    PetscCallMPI(MPI_Bcast(a.outerIndexPtr(), static_cast<int>(sizes[0] + 1), MPI_INT, 0, PETSC_COMM_WORLD));
    PetscCallMPI(MPI_Bcast(a.innerIndexPtr(), static_cast<int>(sizes[1]), MPI_INT, 0, PETSC_COMM_WORLD));
    PetscCallMPI(MPI_Bcast(a.valuePtr(), static_cast<int>(sizes[1]), MPI_DOUBLE, 0, PETSC_COMM_WORLD));
    PetscCallMPI(MPI_Bcast(b.data(), static_cast<int>(sizes[0]), MPI_DOUBLE, 0, PETSC_COMM_WORLD));
    // The state, 7 numbers per segment (every rank keeps its own segments' part when it uses it).
    const int num_segments = model->num_segments();
    std::vector<double> packed(7 * static_cast<size_t>(num_segments));
    rod::RodState& state = (*states)[k];
    if (rank == 0) {
      state = std::move(recorder.states[k]);
      for (int i = 0; i < num_segments; ++i) {
        const rod::Quaternion& q = state.orientations[i];
        const rod::Vector3& x = state.positions[i];
        double* out = packed.data() + 7 * i;
        out[0] = x.x(), out[1] = x.y(), out[2] = x.z(), out[3] = q.w(), out[4] = q.x(),
        out[5] = q.y(), out[6] = q.z();
      }
    }
    PetscCallMPI(MPI_Bcast(packed.data(), 7 * num_segments, MPI_DOUBLE, 0, PETSC_COMM_WORLD));
    if (rank != 0) {
      state.positions.resize(num_segments);
      state.orientations.resize(num_segments);
      for (int i = 0; i < num_segments; ++i) {
        const double* in = packed.data() + 7 * i;
        state.positions[i] = rod::Vector3(in[0], in[1], in[2]);
        state.orientations[i] = rod::Quaternion(in[3], in[4], in[5], in[6]);
      }
    }
  }
  PetscFunctionReturn(0);
}

// One system of the sequence being solved: the operator and the right-hand side of step `step`
// (1-based), given the last solution `u` (the heat equation needs it).
struct Sequence {
  HeatProblem heat;
  Mat heat_operator = nullptr;                  // heat: the one operator
  std::vector<warmstart::SparseMatrix> matrices;  // rod: the recorded systems
  std::vector<warmstart::Vector> rhs;
  std::vector<rod::RodState> states;               // rod: each system's state
  rod::RodModel model;                             // rod: the scene's model, on every rank
  rod::RodNetwork network;                         // rod: the learned guess's model file
  PetscInt num_systems() const { return matrices.empty() ? heat.steps : (PetscInt)matrices.size(); }
};

struct RunResult {
  PetscInt iterations = 0;
  double seconds = 0;
  double guess_seconds = -1;  // the warmstart guess's own share, -1 for the others
  rod::RodPetscGuessStatistics learned;  // learned: rank 0's costs and subgraph
  int violations = 0;         // solves whose true residual exceeds rtol ||b|| (1 + 1e-6)
  int unconverged = 0;
};

// Selects a guess through the options database, as a user would on the command line.
PetscErrorCode RunGuess(const Sequence& sequence, const std::string& spec, int index,
                        RunResult* result) {
  const HeatProblem& p = sequence.heat;
  const std::string prefix = "g" + std::to_string(index) + "_";
  std::string name = spec, history;
  if (const size_t colon = spec.find(':'); colon != std::string::npos) {
    name = spec.substr(0, colon);
    history = spec.substr(colon + 1);
  }
  auto set = [&](const std::string& key, const std::string& value) {
    return PetscOptionsSetValue(nullptr, ("-" + prefix + key).c_str(), value.c_str());
  };
  PetscFunctionBeginUser;
  if (name == "fischer1" || name == "fischer2") {
    PetscCall(set("ksp_guess_type", "fischer"));
    PetscCall(set("ksp_guess_fischer_model", std::string(name == "fischer1" ? "1" : "2") + "," +
                                                 (history.empty() ? "10" : history)));
  } else if (name == "pod") {
    PetscCall(set("ksp_guess_type", "pod"));
    if (!history.empty()) PetscCall(set("ksp_guess_pod_size", history));
  } else if (name == "learned") {
    PetscCheck(!sequence.matrices.empty(), PETSC_COMM_WORLD, PETSC_ERR_ARG_OUTOFRANGE,
               "-guesses: learned needs -problem rod (the rod network predicts rod systems)");
    PetscCall(set("ksp_guess_type", "warmstart"));
    PetscCall(set("ksp_guess_warmstart_type", "learned"));
  } else if (name != "zero") {
    PetscCall(set("ksp_guess_type", "warmstart"));
    PetscCall(set("ksp_guess_warmstart_type", name));
    if (!history.empty()) PetscCall(set("ksp_guess_warmstart_history_size", history));
  }
  KSP ksp = nullptr;
  PetscCall(warmstart::petsc::CreateJacobiConjugateGradient(PETSC_COMM_WORLD, p.rtol, 10000, &ksp));
  PetscCall(KSPSetOptionsPrefix(ksp, prefix.c_str()));
  PetscCall(KSPSetFromOptions(ksp));
  std::unique_ptr<rod::RodPetscLearnedGuess> learned;
  if (name == "learned") {
    std::string error;
    learned = rod::RodPetscLearnedGuess::Create(PETSC_COMM_WORLD, sequence.network, sequence.model,
                                                {}, &error);
    PetscCheck(learned != nullptr, PETSC_COMM_WORLD, PETSC_ERR_ARG_WRONG, "-model: %s",
               error.c_str());
    KSPGuess guess = nullptr;
    PetscCall(KSPGetGuess(ksp, &guess));
    PetscCall(learned->Attach(guess));
  }
  const bool heat = sequence.matrices.empty();
  Mat a = sequence.heat_operator;
  Vec u = nullptr, b = nullptr, r = nullptr;
  if (heat) {
    PetscCall(MatCreateVecs(a, &u, &b));
    PetscCall(VecDuplicate(b, &r));
    PetscCall(VecSet(u, 0.0));
  }
  PetscInt previous_size = -1;
  for (PetscInt step = 1; step <= sequence.num_systems(); ++step) {
    if (heat) {
      PetscCall(AssembleRhs(p, u, step * p.dt, b));
    } else {
      // A new matrix per system, as a simulation assembles them (outside the timed region).
      PetscCall(VecDestroy(&u));
      PetscCall(VecDestroy(&b));
      PetscCall(VecDestroy(&r));
      if (step > 1) PetscCall(MatDestroy(&a));
      const warmstart::SparseMatrix& matrix = sequence.matrices[step - 1];
      if (previous_size != -1 && previous_size != matrix.rows()) PetscCall(KSPReset(ksp));
      previous_size = matrix.rows();
      PetscCall(warmstart::petsc::CreateDistributedMatrix(PETSC_COMM_WORLD, matrix, &a, 6));
      PetscCall(warmstart::petsc::CreateDistributedVector(a, sequence.rhs[step - 1], &b));
      PetscCall(VecDuplicate(b, &u));
      PetscCall(VecDuplicate(b, &r));
    }
    PetscCall(KSPSetOperators(ksp, a, a));
    if (learned != nullptr) {
      // The rank's own segments' state, as a distributed simulation would hold it.
      std::string error;
      PetscCheck(learned->SetOwnedStateFrom(sequence.states[step - 1], &error), PETSC_COMM_SELF,
                 PETSC_ERR_PLIB, "%s", error.c_str());
    }
    PetscCall(MPI_Barrier(PETSC_COMM_WORLD));
    const double start = MPI_Wtime();
    PetscCall(KSPSolve(ksp, b, u));  // u in: the last step's solution, ignored by zero guesses
    PetscCall(MPI_Barrier(PETSC_COMM_WORLD));
    result->seconds += MPI_Wtime() - start;
    PetscInt iterations = 0;
    KSPConvergedReason reason;
    PetscCall(KSPGetIterationNumber(ksp, &iterations));
    PetscCall(KSPGetConvergedReason(ksp, &reason));
    result->iterations += iterations;
    if (reason <= 0) ++result->unconverged;
    PetscReal residual = 0, rhs = 0;
    PetscCall(MatMult(a, u, r));
    PetscCall(VecAYPX(r, -1.0, b));
    PetscCall(VecNorm(r, NORM_2, &residual));
    PetscCall(VecNorm(b, NORM_2, &rhs));
    if (residual > p.rtol * rhs * (1 + 1e-6)) ++result->violations;
  }
  if (!heat) PetscCall(MatDestroy(&a));
  KSPGuess guess = nullptr;
  PetscCall(KSPGetGuess(ksp, &guess));
  PetscBool is_warmstart = PETSC_FALSE;
  PetscCall(PetscObjectTypeCompare((PetscObject)guess, warmstart::petsc::kGuessTypeName, &is_warmstart));
  if (is_warmstart) {
    warmstart::petsc::GuessCounters counters;
    PetscCall(warmstart::petsc::GetGuessCounters(guess, &counters));
    result->guess_seconds = counters.guess_seconds;
  }
  if (learned != nullptr) {
    const rod::RodPetscGuessStatistics& statistics = learned->statistics();
    PetscCheck(statistics.num_failures == 0, PETSC_COMM_SELF, PETSC_ERR_PLIB,
               "learned: %d of %d guesses failed (last error: %s)", statistics.num_failures,
               statistics.num_failures + statistics.num_inferences, statistics.last_error.c_str());
    result->learned = statistics;
    learned.reset();  // before the KSP (and PetscFinalize)
  }
  PetscCall(VecDestroy(&u));
  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&r));
  PetscCall(KSPDestroy(&ksp));
  PetscFunctionReturn(0);
}

}  // namespace

int main(int argc, char** argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr,
                            "petsc_sequences: the heat equation's implicit steps under each guess\n"));
  PetscCall(warmstart::petsc::RegisterWarmStartGuess());
  HeatProblem p;
  char guesses[1024] = "zero,fischer1,fischer2,pod,previous,extrapolation,projection,projection:10,recycled";
  PetscBool guesses_given = PETSC_FALSE;
  PetscCall(PetscOptionsGetInt(nullptr, nullptr, "-grid", &p.grid, nullptr));
  PetscCall(PetscOptionsGetInt(nullptr, nullptr, "-steps", &p.steps, nullptr));
  PetscCall(PetscOptionsGetReal(nullptr, nullptr, "-dt", &p.dt, nullptr));
  PetscCall(PetscOptionsGetReal(nullptr, nullptr, "-rtol", &p.rtol, nullptr));
  PetscCall(PetscOptionsGetInt(nullptr, nullptr, "-repeats", &p.repeats, nullptr));
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-guesses", guesses, sizeof(guesses), &guesses_given));
  char problem[16] = "heat", scene[PETSC_MAX_PATH_LEN] = "scenes/net.json";
  char model_file[PETSC_MAX_PATH_LEN] = "models/net.json";
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-problem", problem, sizeof(problem), nullptr));
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-scene", scene, sizeof(scene), nullptr));
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-model", model_file, sizeof(model_file), nullptr));
  PetscCheck(p.grid >= 2 && p.steps >= 1 && p.dt > 0 && p.rtol > 0 && p.repeats >= 1,
             PETSC_COMM_WORLD, PETSC_ERR_ARG_OUTOFRANGE,
             "-grid >= 2, -steps >= 1, -dt > 0, -rtol > 0 and -repeats >= 1 are needed");
  PetscMPIInt size = 1;
  PetscCall(MPI_Comm_size(PETSC_COMM_WORLD, &size));
  Sequence sequence;
  sequence.heat = p;
  if (std::string(problem) == "heat") {
    PetscCall(AssembleOperator(p, &sequence.heat_operator));
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "heat equation, %d x %d grid (%d unknowns), %d steps of dt %g, Jacobi-CG "
                          "to rtol %g relative to ||b||, %d rank(s)\n\n",
                          (int)p.grid, (int)p.grid, (int)(p.grid * p.grid), (int)p.steps,
                          (double)p.dt, (double)p.rtol, (int)size));
  } else {
    PetscCheck(std::string(problem) == "rod", PETSC_COMM_WORLD, PETSC_ERR_ARG_OUTOFRANGE,
               "-problem: value \"%s\" is not allowed (allowed: heat, rod)", problem);
    PetscCall(RecordRodSequence(scene, p.steps, &sequence.model, &sequence.matrices, &sequence.rhs,
                                &sequence.states));
    if (!guesses_given) std::strcat(guesses, ",learned");
    PetscCheck(!sequence.matrices.empty(), PETSC_COMM_WORLD, PETSC_ERR_USER,
               "-scene %s: no projection system was recorded", scene);
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "rod projection systems of %s: %d steps (first outer iteration), %d rows "
                          "and %d non-zeros in the first, Jacobi-CG to rtol %g relative to ||b||, "
                          "%d rank(s)\n\n",
                          scene, (int)sequence.matrices.size(), (int)sequence.matrices[0].rows(),
                          (int)sequence.matrices[0].nonZeros(), (double)p.rtol, (int)size));
  }
  PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                        "| guess | iterations | KSPSolve s | of which guess s | iterations vs zero | "
                        "time vs zero | unconverged | residual above tolerance |\n"
                        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n"));
  std::stringstream list(guesses);
  std::vector<std::string> specs;
  for (std::string spec; std::getline(list, spec, ',');) specs.push_back(spec);
  for (const std::string& spec : specs) {
    if (spec != "learned") continue;
    std::string error;
    sequence.network = rod::LoadRodNetwork(model_file, &error);
    PetscCheck(sequence.network.network != nullptr, PETSC_COMM_WORLD, PETSC_ERR_FILE_OPEN,
               "-model: %s", error.c_str());
  }
  std::vector<RunResult> results(specs.size());
  bool all_met = true;
  for (PetscInt repeat = 0; repeat < p.repeats; ++repeat) {
    for (size_t k = 0; k < specs.size(); ++k) {
      RunResult result;
      PetscCall(RunGuess(sequence, specs[k], static_cast<int>(k), &result));
      all_met = all_met && result.unconverged == 0 && result.violations == 0;
      PetscCheck(repeat == 0 || result.iterations == results[k].iterations, PETSC_COMM_WORLD,
                 PETSC_ERR_PLIB, "%s: %d iterations in run %d, %d in the first", specs[k].c_str(),
                 (int)result.iterations, (int)repeat + 1, (int)results[k].iterations);
      if (repeat == 0 || result.seconds < results[k].seconds) results[k] = result;
    }
  }
  const RunResult* zero = nullptr;
  for (size_t k = 0; k < specs.size(); ++k) {
    if (specs[k] == "zero") zero = &results[k];
  }
  for (size_t k = 0; k < specs.size(); ++k) {
    const RunResult& result = results[k];
    char guess_time[32] = "-";
    if (result.guess_seconds >= 0) std::snprintf(guess_time, sizeof(guess_time), "%.3f", result.guess_seconds);
    char ratios[64] = "- | -";
    if (zero != nullptr) {
      std::snprintf(ratios, sizeof(ratios), "%.3f | %.3f",
                    (double)result.iterations / (double)zero->iterations, result.seconds / zero->seconds);
    }
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "| %s | %d | %.3f | %s | %s | %d | %d |\n", specs[k].c_str(),
                          (int)result.iterations, result.seconds, guess_time, ratios,
                          result.unconverged, result.violations));
  }
  for (size_t k = 0; k < specs.size(); ++k) {
    const rod::RodPetscGuessStatistics& learned = results[k].learned;
    if (specs[k] != "learned") continue;
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "\nlearned (%s): of the guess's time on rank 0, %.3f s inference, %.3f s "
                          "encoding, %.3f s exchange and projection base; rank 0's subgraph: %d "
                          "segments and %d joints for its %d joints\n",
                          model_file, learned.inference_seconds, learned.encode_seconds,
                          learned.exchange_seconds, learned.num_subgraph_segments,
                          learned.num_subgraph_joints, learned.num_own_joints));
  }
  PetscCall(MatDestroy(&sequence.heat_operator));
  PetscCall(PetscFinalize());
  return all_met ? 0 : 2;  // 2: a solve did not meet the stopping rule
}
