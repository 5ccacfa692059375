// GoogleTest main for the PETSc tests: initialises PETSc (and MPI) around the tests, prints the
// results on rank 0 only, and fails on every rank if a test failed on any rank, so that
// `mpiexec -n 2` reports a failure of either rank.
#include <gtest/gtest.h>
#include <petscsys.h>

#include "warmstart_petsc/warm_start_guess.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (PetscInitialize(&argc, &argv, nullptr, nullptr) != 0) return 1;
  if (warmstart::petsc::RegisterWarmStartGuess() != 0) return 1;
  int rank = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int local = RUN_ALL_TESTS();
  int failed = 0;
  MPI_Allreduce(&local, &failed, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  if (rank != 0 && local != 0) std::fprintf(stderr, "rank %d: tests failed\n", rank);
  PetscFinalize();
  return failed;
}
