// A PETSc program that knows nothing of this library (it includes no header of it and links only
// PETSc): the KSPGuess type "warmstart" reaches it only through -dll_append. Three solves of a
// slowly varying sequence with -ksp_guess_type from the command line; exits non-zero if the
// guess is not of the type asked for (-expected_guess_type), a solve does not converge, or (with
// -expect_savings) the warm solves do not take fewer iterations than the cold one.
#include <petscksp.h>

#include <cstring>

int main(int argc, char** argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr, "dynamic_plugin_host: -dll_append test\n"));
  constexpr PetscInt kSize = 400;
  Mat a = nullptr;
  PetscCall(MatCreateAIJ(PETSC_COMM_WORLD, PETSC_DECIDE, PETSC_DECIDE, kSize, kSize, 3, nullptr, 2,
                         nullptr, &a));
  PetscInt first = 0, end = 0;
  PetscCall(MatGetOwnershipRange(a, &first, &end));
  for (PetscInt row = first; row < end; ++row) {
    PetscCall(MatSetValue(a, row, row, 4.0, INSERT_VALUES));
    if (row > 0) PetscCall(MatSetValue(a, row, row - 1, -1.0, INSERT_VALUES));
    if (row + 1 < kSize) PetscCall(MatSetValue(a, row, row + 1, -1.0, INSERT_VALUES));
  }
  PetscCall(MatAssemblyBegin(a, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(a, MAT_FINAL_ASSEMBLY));
  Vec b = nullptr, x = nullptr;
  PetscCall(MatCreateVecs(a, &x, &b));
  KSP ksp = nullptr;
  PetscCall(KSPCreate(PETSC_COMM_WORLD, &ksp));
  PetscCall(KSPSetType(ksp, KSPCG));
  PetscCall(KSPSetTolerances(ksp, 1e-10, PETSC_DEFAULT, PETSC_DEFAULT, 1000));
  PC pc = nullptr;
  PetscCall(KSPGetPC(ksp, &pc));
  PetscCall(PCSetType(pc, PCJACOBI));  // ILU, the default on one rank, solves it in one step
  PetscCall(KSPSetOperators(ksp, a, a));
  PetscCall(KSPSetFromOptions(ksp));
  KSPGuess guess = nullptr;
  PetscCall(KSPGetGuess(ksp, &guess));
  char expected[64] = "warmstart";
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-expected_guess_type", expected,
                                  sizeof(expected), nullptr));
  PetscBool expect_savings = PETSC_FALSE;
  PetscCall(PetscOptionsGetBool(nullptr, nullptr, "-expect_savings", &expect_savings, nullptr));
  const char* type = nullptr;
  PetscCall(PetscObjectGetType(reinterpret_cast<PetscObject>(guess), &type));
  int failures = 0;
  if (type == nullptr || std::strcmp(type, expected) != 0) {
    PetscCall(PetscPrintf(PETSC_COMM_WORLD, "dynamic_plugin_host: FAILED: the guess is %s, not %s\n",
                          type != nullptr ? type : "(none)", expected));
    ++failures;
  }
  PetscInt iterations[3] = {};
  for (int solve = 0; solve < 3; ++solve) {
    for (PetscInt i = first; i < end; ++i) {
      PetscCall(VecSetValue(b, i, 1.0 + solve * 1e-3 * static_cast<PetscReal>(i) / kSize, INSERT_VALUES));
    }
    PetscCall(VecAssemblyBegin(b));
    PetscCall(VecAssemblyEnd(b));
    PetscCall(KSPSolve(ksp, b, x));
    KSPConvergedReason reason;
    PetscCall(KSPGetConvergedReason(ksp, &reason));
    PetscCall(KSPGetIterationNumber(ksp, &iterations[solve]));
    if (reason <= 0) ++failures;
  }
  if (expect_savings && !(iterations[1] < iterations[0] && iterations[2] < iterations[0])) ++failures;
  PetscCall(PetscPrintf(PETSC_COMM_WORLD, "dynamic_plugin_host: guess %s, %d, %d, %d iterations%s\n",
                        type != nullptr ? type : "(none)", (int)iterations[0], (int)iterations[1],
                        (int)iterations[2], failures == 0 ? "" : " (FAILED)"));
  PetscCall(VecDestroy(&b));
  PetscCall(VecDestroy(&x));
  PetscCall(MatDestroy(&a));
  PetscCall(KSPDestroy(&ksp));
  PetscCall(PetscFinalize());
  return failures == 0 ? 0 : 1;
}
