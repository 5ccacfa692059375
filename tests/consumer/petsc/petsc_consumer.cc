// A user of the installed PETSc plugin: registers the KSPGuess type "warmstart", lets the options
// database select it (-ksp_guess_type warmstart on the command line), and solves a short
// sequence of systems with Jacobi-CG on a distributed SPD matrix. Prints one line; exits non-zero
// if the type was not selected, a solve did not converge, a recomputed residual misses the
// tolerance, or the warm solves did not take fewer iterations than the cold one.
#include <petscksp.h>

#include <cstdio>
#include <string>

#include "warmstart_petsc/stopping_rule.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace {

constexpr PetscInt kSize = 400;
constexpr int kNumSolves = 3;
constexpr PetscReal kRelativeTolerance = 1e-10;
// The recomputed residual may exceed what CG's recurrence measured by round-off.
constexpr PetscReal kResidualSlack = 1.0 + 1e-6;

// 4 on the diagonal, -1 beside it: SPD, condition number below 3, each rank assembles its rows.
PetscErrorCode CreateMatrix(Mat* matrix) {
  PetscFunctionBeginUser;
  PetscCall(MatCreateAIJ(PETSC_COMM_WORLD, PETSC_DECIDE, PETSC_DECIDE, kSize, kSize, 3, nullptr,
                         2, nullptr, matrix));
  PetscInt first = 0, end = 0;
  PetscCall(MatGetOwnershipRange(*matrix, &first, &end));
  for (PetscInt row = first; row < end; ++row) {
    PetscCall(MatSetValue(*matrix, row, row, 4.0, INSERT_VALUES));
    if (row > 0) PetscCall(MatSetValue(*matrix, row, row - 1, -1.0, INSERT_VALUES));
    if (row + 1 < kSize) PetscCall(MatSetValue(*matrix, row, row + 1, -1.0, INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(*matrix, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(*matrix, MAT_FINAL_ASSEMBLY));
  PetscFunctionReturn(0);
}

// b_k = 1 + k 1e-3 (i / n): a slowly varying sequence, as a time stepper's.
PetscErrorCode FillRightHandSide(int solve, Vec b) {
  PetscFunctionBeginUser;
  PetscInt first = 0, end = 0;
  PetscCall(VecGetOwnershipRange(b, &first, &end));
  for (PetscInt i = first; i < end; ++i) {
    const PetscScalar value = 1.0 + solve * 1e-3 * static_cast<PetscReal>(i) / kSize;
    PetscCall(VecSetValue(b, i, value, INSERT_VALUES));
  }
  PetscCall(VecAssemblyBegin(b));
  PetscCall(VecAssemblyEnd(b));
  PetscFunctionReturn(0);
}

// The sequence of solves with the selected guess `guess` (of type `guess_type`); *ok if every
// check passed.
PetscErrorCode SolveSequence(KSP ksp, KSPGuess guess, const char* guess_type, Mat matrix, Vec b,
                             Vec x, Vec residual, bool* ok) {
  PetscFunctionBeginUser;
  warmstart::petsc::GuessOptions options;
  PetscCall(warmstart::petsc::GetGuessOptions(guess, &options));

  bool all_met = true;
  PetscInt iterations[kNumSolves] = {};
  PetscReal worst_relative_residual = 0;
  for (int solve = 0; solve < kNumSolves; ++solve) {
    PetscCall(FillRightHandSide(solve, b));
    PetscCall(KSPSolve(ksp, b, x));
    KSPConvergedReason reason;
    PetscCall(KSPGetConvergedReason(ksp, &reason));
    PetscCall(KSPGetIterationNumber(ksp, &iterations[solve]));
    PetscReal b_norm = 0, residual_norm = 0;
    PetscCall(MatMult(matrix, x, residual));
    PetscCall(VecAYPX(residual, -1.0, b));  // b - A x
    PetscCall(VecNorm(residual, NORM_2, &residual_norm));
    PetscCall(VecNorm(b, NORM_2, &b_norm));
    const PetscReal relative = residual_norm / b_norm;
    if (relative > worst_relative_residual) worst_relative_residual = relative;
    if (reason <= 0 || !(relative <= kRelativeTolerance * kResidualSlack)) {
      all_met = false;
      PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                            "warmstart_petsc: FAILED: solve %d: %s after %" PetscInt_FMT
                            " iterations, relative residual %.3e\n",
                            solve, KSPConvergedReasons[reason], iterations[solve],
                            static_cast<double>(relative)));
    }
  }
  warmstart::petsc::GuessCounters counters;
  PetscCall(warmstart::petsc::GetGuessCounters(guess, &counters));
  const bool warm_paid = iterations[1] < iterations[0] && iterations[2] < iterations[0];
  int num_ranks = 1;
  PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &num_ranks));
  PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                        "warmstart_petsc: %d rank(s), KSPGuess %s (%s), %d solves of %" PetscInt_FMT
                        " rows: %" PetscInt_FMT ", %" PetscInt_FMT ", %" PetscInt_FMT
                        " iterations, %d predictions, relative residuals <= %.1e\n",
                        num_ranks, guess_type, warmstart::petsc::GuessTypeToString(options.type),
                        kNumSolves, kSize, iterations[0], iterations[1], iterations[2],
                        counters.num_predictions, static_cast<double>(worst_relative_residual)));
  if (!warm_paid) {
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "warmstart_petsc: FAILED: the warm solves did not take fewer iterations "
                          "than the cold one\n"));
  }
  if (counters.num_predictions != kNumSolves) {
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "warmstart_petsc: FAILED: %d predictions for %d solves\n",
                          counters.num_predictions, kNumSolves));
  }
  *ok = all_met && warm_paid && counters.num_predictions == kNumSolves;
  PetscFunctionReturn(0);
}

PetscErrorCode Run(bool* ok) {
  PetscFunctionBeginUser;
  *ok = false;
  PetscCall(warmstart::petsc::RegisterWarmStartGuess());
  Mat matrix;
  PetscCall(CreateMatrix(&matrix));
  Vec b, x, residual;
  PetscCall(MatCreateVecs(matrix, &x, &b));
  PetscCall(VecDuplicate(b, &residual));

  KSP ksp;
  PetscCall(KSPCreate(PETSC_COMM_WORLD, &ksp));
  PetscCall(KSPSetOperators(ksp, matrix, matrix));
  PetscCall(KSPSetType(ksp, KSPCG));
  PC pc;
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, PCJACOBI));
  PetscCall(warmstart::petsc::UseProjectStoppingRule(ksp, kRelativeTolerance, 0.0, 1000));
  PetscCall(KSPSetFromOptions(ksp));  // -ksp_guess_type warmstart [-ksp_guess_warmstart_type ...]

  KSPGuess guess;
  PetscCall(KSPGetGuess(ksp, &guess));
  const char* guess_type = nullptr;
  PetscCall(PetscObjectGetType(reinterpret_cast<PetscObject>(guess), &guess_type));
  if (guess_type != nullptr && std::string(guess_type) == warmstart::petsc::kGuessTypeName) {
    PetscCall(SolveSequence(ksp, guess, guess_type, matrix, b, x, residual, ok));
  } else {
    PetscCall(PetscPrintf(PETSC_COMM_WORLD,
                          "warmstart_petsc: FAILED: the KSP's guess type is %s, not %s (run "
                          "with -ksp_guess_type warmstart)\n",
                          guess_type ? guess_type : "(none)", warmstart::petsc::kGuessTypeName));
  }

  PetscCall(KSPDestroy(&ksp));
  PetscCall(VecDestroy(&residual));
  PetscCall(VecDestroy(&x));
  PetscCall(VecDestroy(&b));
  PetscCall(MatDestroy(&matrix));
  PetscFunctionReturn(0);
}

}  // namespace

int main(int argc, char** argv) {
  if (PetscInitialize(&argc, &argv, nullptr, nullptr) != 0) return 1;
  bool ok = false;
  const PetscErrorCode error = Run(&ok);
  if (PetscFinalize() != 0) return 1;
  return error == 0 && ok ? 0 : 1;
}
