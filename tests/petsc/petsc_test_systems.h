// Test systems as distributed PETSc objects (rows in contiguous blocks, PETSC_DECIDE), and a CG
// solve with the project's stopping rule ||b - A x|| <= max(rtol ||b||, atol)
// (warmstart_petsc/stopping_rule.h).
#pragma once

#include <gtest/gtest.h>
#include <petscksp.h>

#include "warmstart/types.h"
#include "warmstart_petsc/eigen_conversion.h"
#include "warmstart_petsc/stopping_rule.h"
#include "warmstart_petsc/warm_start_guess.h"

namespace warmstart::petsc::testing {

#define ASSERT_PETSC(call) ASSERT_EQ((call), 0) << #call
#define EXPECT_PETSC(call) EXPECT_EQ((call), 0) << #call

// The plugin's conversions (warmstart_petsc/eigen_conversion.h), as expressions for brevity.
inline Mat ToPetscMatrix(MPI_Comm comm, const SparseMatrix& matrix) {
  Mat a = nullptr;
  EXPECT_EQ(CreateDistributedMatrix(comm, matrix, &a), 0);
  return a;
}
inline Vec ToPetscVector(Mat a, const Vector& values) {
  Vec v = nullptr;
  EXPECT_EQ(CreateDistributedVector(a, values, &v), 0);
  return v;
}
inline Vector Gather(Vec v) {
  Vector result;
  EXPECT_EQ(GatherOnEveryRank(v, &result), 0);
  return result;
}

/// A distributed system a x = b with a solution vector x of its layout, destroyed with the object.
struct DistributedSystem {
  Mat a = nullptr;
  Vec b = nullptr, x = nullptr;
  DistributedSystem(MPI_Comm comm, const SparseMatrix& matrix, const Vector& rhs)
      : a(ToPetscMatrix(comm, matrix)), b(ToPetscVector(a, rhs)) {
    VecDuplicate(b, &x);
  }
  DistributedSystem(const DistributedSystem&) = delete;
  DistributedSystem& operator=(const DistributedSystem&) = delete;
  ~DistributedSystem() {
    VecDestroy(&x);
    VecDestroy(&b);
    MatDestroy(&a);
  }
};

/// Jacobi-CG with the project's stopping rule (warmstart_petsc/stopping_rule.h).
inline KSP MakeConjugateGradient(MPI_Comm comm, double relative_tolerance = 1e-8) {
  KSP ksp = nullptr;
  EXPECT_EQ(CreateJacobiConjugateGradient(comm, relative_tolerance, 5000, &ksp), 0);
  return ksp;
}

struct SolveRecord {
  PetscInt num_iterations = -1;
  KSPConvergedReason reason = KSP_CONVERGED_ITERATING;
  double final_residual_norm = -1;  ///< ||b - A x||, recomputed
  double rhs_norm = -1;
  bool converged() const { return reason > 0; }
};

/// The KSP of a test, destroyed with the object.
struct OwnedKsp {
  KSP ksp = nullptr;
  explicit OwnedKsp(KSP k) : ksp(k) {}
  OwnedKsp(const OwnedKsp&) = delete;
  OwnedKsp& operator=(const OwnedKsp&) = delete;
  ~OwnedKsp() { KSPDestroy(&ksp); }
  operator KSP() const { return ksp; }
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
inline SolveRecord Solve(KSP ksp, DistributedSystem& system) {
  return Solve(ksp, system.a, system.b, system.x);
}

}  // namespace warmstart::petsc::testing
