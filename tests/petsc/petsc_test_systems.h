// Test systems as distributed PETSc objects (rows in contiguous blocks, PETSC_DECIDE), and a CG
// solve with the project's stopping rule ||b - A x|| <= max(rtol ||b||, atol): the unpreconditioned
// residual norm and KSPConvergedDefault without KSPConvergedDefaultSetUIRNorm, which measures
// relative to ||b|| also when the guess is nonzero.
#pragma once

#include <gtest/gtest.h>
#include <petscksp.h>

#include <vector>

#include "warmstart/types.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace warmstart::petsc::testing {

#define ASSERT_PETSC(call) ASSERT_EQ((call), 0) << #call
#define EXPECT_PETSC(call) EXPECT_EQ((call), 0) << #call

inline Mat ToPetscMatrix(MPI_Comm comm, const SparseMatrix& matrix) {
  PetscInt n = static_cast<PetscInt>(matrix.rows());
  PetscInt local = PETSC_DECIDE, end = 0;
  PetscSplitOwnership(comm, &local, &n);
  MPI_Scan(&local, &end, 1, MPIU_INT, MPI_SUM, comm);
  const PetscInt first = end - local;
  Mat a = nullptr;
  MatCreate(comm, &a);
  MatSetSizes(a, local, local, n, n);
  MatSetType(a, MATAIJ);
  // Preallocation from the rows this rank owns (the diagonal and off-diagonal blocks).
  std::vector<PetscInt> diagonal(local, 0), off(local, 0);
  for (int c = 0; c < matrix.outerSize(); ++c) {
    for (SparseMatrix::InnerIterator it(matrix, c); it; ++it) {
      const PetscInt r = static_cast<PetscInt>(it.row());
      if (r < first || r >= end) continue;
      (it.col() >= first && it.col() < end ? diagonal : off)[r - first]++;
    }
  }
  MatSeqAIJSetPreallocation(a, 0, diagonal.data());
  MatMPIAIJSetPreallocation(a, 0, diagonal.data(), 0, off.data());
  for (int c = 0; c < matrix.outerSize(); ++c) {
    for (SparseMatrix::InnerIterator it(matrix, c); it; ++it) {
      const PetscInt r = static_cast<PetscInt>(it.row());
      if (r < first || r >= end) continue;
      const PetscInt col = static_cast<PetscInt>(it.col());
      const PetscScalar value = it.value();
      MatSetValues(a, 1, &r, 1, &col, &value, INSERT_VALUES);
    }
  }
  MatAssemblyBegin(a, MAT_FINAL_ASSEMBLY);
  MatAssemblyEnd(a, MAT_FINAL_ASSEMBLY);
  return a;
}

/// A Vec with the row layout of `a` holding the rows of `values` this rank owns.
inline Vec ToPetscVector(Mat a, const Vector& values) {
  Vec v = nullptr;
  MatCreateVecs(a, &v, nullptr);
  PetscInt first = 0, end = 0;
  VecGetOwnershipRange(v, &first, &end);
  PetscScalar* local = nullptr;
  VecGetArray(v, &local);
  for (PetscInt i = first; i < end; ++i) local[i - first] = values[i];
  VecRestoreArray(v, &local);
  return v;
}

/// The whole vector on every rank.
inline Vector Gather(Vec v) {
  PetscInt n = 0;
  VecGetSize(v, &n);
  VecScatter scatter = nullptr;
  Vec all = nullptr;
  VecScatterCreateToAll(v, &scatter, &all);
  VecScatterBegin(scatter, v, all, INSERT_VALUES, SCATTER_FORWARD);
  VecScatterEnd(scatter, v, all, INSERT_VALUES, SCATTER_FORWARD);
  const PetscScalar* values = nullptr;
  VecGetArrayRead(all, &values);
  Vector result(n);
  for (PetscInt i = 0; i < n; ++i) result[i] = values[i];
  VecRestoreArrayRead(all, &values);
  VecScatterDestroy(&scatter);
  VecDestroy(&all);
  return result;
}

/// Jacobi-CG with the project's stopping rule (see the file comment).
inline KSP MakeConjugateGradient(MPI_Comm comm, double relative_tolerance = 1e-8) {
  KSP ksp = nullptr;
  KSPCreate(comm, &ksp);
  KSPSetType(ksp, KSPCG);
  PC pc = nullptr;
  KSPGetPC(ksp, &pc);
  PCSetType(pc, PCJACOBI);
  KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED);
  KSPSetTolerances(ksp, relative_tolerance, 0.0, PETSC_DEFAULT, 5000);
  return ksp;
}

struct SolveRecord {
  PetscInt num_iterations = -1;
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
  double final_residual_norm = -1;  ///< ||b - A x||, recomputed
  double rhs_norm = -1;
  bool converged() const { return reason > 0; }
};

/// Solves a x = b with `ksp` (x in: ignored unless a guess writes it; out: the solution).
inline SolveRecord Solve(KSP ksp, Mat a, Vec b, Vec x) {
  SolveRecord record;
  KSPSetOperators(ksp, a, a);
  KSPSolve(ksp, b, x);
  KSPGetIterationNumber(ksp, &record.num_iterations);
  KSPGetConvergedReason(ksp, &record.reason);
  Vec r = nullptr;
  VecDuplicate(b, &r);
  MatMult(a, x, r);
  VecAYPX(r, -1.0, b);
  PetscReal norm = 0;
  VecNorm(r, NORM_2, &norm);
  record.final_residual_norm = norm;
  VecNorm(b, NORM_2, &norm);
  record.rhs_norm = norm;
  VecDestroy(&r);
  return record;
}

}  // namespace warmstart::petsc::testing
