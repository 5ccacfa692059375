// The project's stopping rule on a PETSc KSP: ||b - A x|| <= max(rtol ||b||, atol), the true
// (unpreconditioned) residual relative to ||b|| whatever the initial guess, as the library's
// solvers stop (solve_summary.h).
#pragma once

#include <petscksp.h>

namespace warmstart::petsc {

/// Sets KSP_NORM_UNPRECONDITIONED, the tolerances and KSPConvergedDefault without
/// KSPConvergedDefaultSetUIRNorm / SetUMIRNorm, under which PETSc measures a nonzero guess's
/// residuals against ||b|| (not against the initial residual). The KSP type must support the
/// unpreconditioned norm with its preconditioner side (CG with a left preconditioner does).
PetscErrorCode UseProjectStoppingRule(KSP ksp, PetscReal relative_tolerance,
                                      PetscReal absolute_tolerance, PetscInt max_iterations);

/// Jacobi-preconditioned CG over `comm` with UseProjectStoppingRule: the solver of the plugin's
/// tests and measurements. The caller destroys it.
PetscErrorCode CreateJacobiConjugateGradient(MPI_Comm comm, PetscReal relative_tolerance,
                                             PetscInt max_iterations, KSP* ksp);

}  // namespace warmstart::petsc
