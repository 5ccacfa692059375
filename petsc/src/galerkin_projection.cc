// The public entry to the projection kernel of src/internal/distributed_span.h.
#include "warmstart_petsc/galerkin_projection.h"

#include "internal/distributed_span.h"

namespace warmstart::petsc {

PetscErrorCode ProjectOntoSolutions(Mat op, Vec b, const std::vector<Vec>& solutions, Vec guess,
                                    int* basis_size) {
  internal::AOrthonormalBasis basis;
  double energy = 0;
  PetscFunctionBeginUser;
  PetscCall(VecSet(guess, 0.0));
  PetscCall(internal::ProjectOntoSpan(op, b, solutions, &basis, guess, &energy));
  if (basis_size != nullptr) *basis_size = basis.size;
  basis.Clear();
  PetscFunctionReturn(0);
}

}  // namespace warmstart::petsc
