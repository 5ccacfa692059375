// Eigen systems (the library's SparseMatrix and Vector) as distributed PETSc objects, for tests,
// measurements and users who assemble with Eigen: every rank holds the whole system and keeps
// its contiguous block of rows (PETSc's default split, PetscSplitOwnership).
#pragma once

#include <petscmat.h>

#include "warmstart/types.h"

namespace warmstart::petsc {

/// An AIJ matrix over `comm` (MPIAIJ on several ranks, SeqAIJ on one) with this rank's rows of
/// `matrix` (square), preallocated exactly. With `block_size` > 1 the split gives every rank whole
/// blocks of that many rows (PetscSplitOwnershipBlock; e.g. 6 for the rod systems' joints); it
/// must divide the rows. The caller destroys it.
PetscErrorCode CreateDistributedMatrix(MPI_Comm comm, const SparseMatrix& matrix, Mat* result,
                                       PetscInt block_size = 1);
/// A Vec with the row layout of `matrix` holding this rank's rows of `values` (of the matrix's
/// global size).
PetscErrorCode CreateDistributedVector(Mat matrix, const Vector& values, Vec* result);
/// The whole of `v` on every rank (collective).
PetscErrorCode GatherOnEveryRank(Vec v, Vector* result);

}  // namespace warmstart::petsc
