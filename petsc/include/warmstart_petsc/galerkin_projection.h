// The projection guess's kernel on distributed vectors, for guesses built on top of it (e.g. a
// learned guess that predicts a correction to the projection guess, adapters/rod/petsc).
#pragma once

#include <petscmat.h>

#include <vector>

namespace warmstart::petsc {

/// Writes into `guess` (the layout of `op`) the A-orthogonal projection of A^-1 b onto
/// span(solutions): the "projection" type's guess over those solutions, with the same
/// A-orthonormalisation (one MatMult per solution, classical Gram-Schmidt twice, directions
/// dropped by kProjectionDependenceThreshold). With no usable solution `guess` is zero.
/// `basis_size` (may be null) receives the number of directions kept. Collective.
PetscErrorCode ProjectOntoSolutions(Mat op, Vec b, const std::vector<Vec>& solutions, Vec guess,
                                    int* basis_size);

}  // namespace warmstart::petsc
