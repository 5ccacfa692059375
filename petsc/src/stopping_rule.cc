// The project's stopping rule on a PETSc KSP (see the header).
#include "warmstart_petsc/stopping_rule.h"

namespace warmstart::petsc {

PetscErrorCode UseProjectStoppingRule(KSP ksp, PetscReal relative_tolerance,
                                      PetscReal absolute_tolerance, PetscInt max_iterations) {
  PetscFunctionBeginUser;
  PetscCall(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED));
  PetscCall(KSPSetTolerances(ksp, relative_tolerance, absolute_tolerance, PETSC_DEFAULT,
                             max_iterations));
  // A fresh default test: its context starts without the initial-residual options.
  void* context = nullptr;
  PetscCall(KSPConvergedDefaultCreate(&context));
  PetscCall(KSPSetConvergenceTest(ksp, KSPConvergedDefault, context, KSPConvergedDefaultDestroy));
  PetscFunctionReturn(0);
}

PetscErrorCode CreateJacobiConjugateGradient(MPI_Comm comm, PetscReal relative_tolerance,
                                             PetscInt max_iterations, KSP* ksp) {
  PetscFunctionBeginUser;
  PetscCall(KSPCreate(comm, ksp));
  PetscCall(KSPSetType(*ksp, KSPCG));
  PC pc = nullptr;
  PetscCall(KSPGetPC(*ksp, &pc));
  PetscCall(PCSetType(pc, PCJACOBI));
  PetscCall(UseProjectStoppingRule(*ksp, relative_tolerance, 0.0, max_iterations));
  PetscFunctionReturn(0);
}

}  // namespace warmstart::petsc
