// Eigen systems as distributed PETSc objects (see the header).
#include "warmstart_petsc/eigen_conversion.h"

#include <vector>

namespace warmstart::petsc {

PetscErrorCode CreateDistributedMatrix(MPI_Comm comm, const SparseMatrix& matrix, Mat* result,
                                       PetscInt block_size) {
  PetscFunctionBeginUser;
  PetscCheck(matrix.rows() == matrix.cols(), comm, PETSC_ERR_ARG_SIZ,
             "CreateDistributedMatrix: the matrix is %d x %d, not square", (int)matrix.rows(),
             (int)matrix.cols());
  PetscCheck(block_size >= 1 && matrix.rows() % block_size == 0, comm, PETSC_ERR_ARG_SIZ,
             "CreateDistributedMatrix: block_size %d does not divide the %d rows", (int)block_size,
             (int)matrix.rows());
  PetscInt n = static_cast<PetscInt>(matrix.rows());
  PetscInt local = PETSC_DECIDE, end = 0;
  PetscCall(PetscSplitOwnershipBlock(comm, block_size, &local, &n));
  PetscCallMPI(MPI_Scan(&local, &end, 1, MPIU_INT, MPI_SUM, comm));
  const PetscInt first = end - local;
  Mat a = nullptr;
  PetscCall(MatCreate(comm, &a));
  PetscCall(MatSetSizes(a, local, local, n, n));
  PetscCall(MatSetType(a, MATAIJ));
  // Entries of this rank's rows in its diagonal block (columns it owns) and elsewhere.
  std::vector<PetscInt> in_diagonal_block(local, 0), elsewhere(local, 0);
  for (int c = 0; c < matrix.outerSize(); ++c) {
    for (SparseMatrix::InnerIterator it(matrix, c); it; ++it) {
      const PetscInt r = static_cast<PetscInt>(it.row());
      if (r < first || r >= end) continue;
      (it.col() >= first && it.col() < end ? in_diagonal_block : elsewhere)[r - first]++;
    }
  }
  PetscCall(MatSeqAIJSetPreallocation(a, 0, in_diagonal_block.data()));
  PetscCall(MatMPIAIJSetPreallocation(a, 0, in_diagonal_block.data(), 0, elsewhere.data()));
  for (int c = 0; c < matrix.outerSize(); ++c) {
    for (SparseMatrix::InnerIterator it(matrix, c); it; ++it) {
      const PetscInt r = static_cast<PetscInt>(it.row());
      if (r < first || r >= end) continue;
      const PetscInt column = static_cast<PetscInt>(it.col());
      const PetscScalar value = it.value();
      PetscCall(MatSetValues(a, 1, &r, 1, &column, &value, INSERT_VALUES));
    }
  }
  PetscCall(MatAssemblyBegin(a, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(a, MAT_FINAL_ASSEMBLY));
  *result = a;
  PetscFunctionReturn(0);
}

PetscErrorCode CreateDistributedVector(Mat matrix, const Vector& values, Vec* result) {
  PetscFunctionBeginUser;
  Vec v = nullptr;
  PetscCall(MatCreateVecs(matrix, &v, nullptr));
  PetscInt first = 0, end = 0, n = 0;
  PetscCall(VecGetSize(v, &n));
  PetscCheck(n == values.size(), PetscObjectComm((PetscObject)matrix), PETSC_ERR_ARG_SIZ,
             "CreateDistributedVector: %d values for a matrix of %d rows", (int)values.size(), (int)n);
  PetscCall(VecGetOwnershipRange(v, &first, &end));
  PetscScalar* local = nullptr;
  PetscCall(VecGetArray(v, &local));
  for (PetscInt i = first; i < end; ++i) local[i - first] = values[i];
  PetscCall(VecRestoreArray(v, &local));
  *result = v;
  PetscFunctionReturn(0);
}

PetscErrorCode GatherOnEveryRank(Vec v, Vector* result) {
  PetscFunctionBeginUser;
  PetscInt n = 0;
  PetscCall(VecGetSize(v, &n));
  VecScatter scatter = nullptr;
  Vec all = nullptr;
  PetscCall(VecScatterCreateToAll(v, &scatter, &all));
  PetscCall(VecScatterBegin(scatter, v, all, INSERT_VALUES, SCATTER_FORWARD));
  PetscCall(VecScatterEnd(scatter, v, all, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar* values = nullptr;
  PetscCall(VecGetArrayRead(all, &values));
  result->resize(n);
  for (PetscInt i = 0; i < n; ++i) (*result)[i] = PetscRealPart(values[i]);
  PetscCall(VecRestoreArrayRead(all, &values));
  PetscCall(VecScatterDestroy(&scatter));
  PetscCall(VecDestroy(&all));
  PetscFunctionReturn(0);
}

}  // namespace warmstart::petsc
