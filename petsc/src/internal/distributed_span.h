// Galerkin projections and Rayleigh-Ritz steps over a few distributed vectors: the kernels of the
// projection and recycled guesses, with PETSc's MatMult, VecMDot and VecMAXPY (each reduction is
// one MPI_Allreduce; the small dense problems are solved redundantly, identically on every rank).
#pragma once

#include <petscmat.h>

#include <vector>

namespace warmstart::petsc::internal {

/// An A-orthonormal basis U (U'AU = I) and A U, for the operator it was built with.
struct AOrthonormalBasis {
  std::vector<Vec> u, au;  // allocated columns; the first `size` are the basis
  int size = 0;
  void Clear();
};

/// Writes into `guess` the A-orthogonal projection of A^-1 b onto span(directions): the
/// directions are A-orthonormalised with `op` (one MatMult each; classical Gram-Schmidt twice,
/// with VecMDot), dropping those whose A-norm falls below kProjectionDependenceThreshold of its
/// original value (or that are not finite or have non-positive energy), then
/// guess = sum_j u_j (u_j' b). `energy` receives guess'A guess = guess'b = sum_j (u_j'b)^2.
/// `basis` keeps U and A U for a later HarvestRitzVectors. With no usable direction the basis is
/// empty, `guess` untouched and `energy` 0.
PetscErrorCode ProjectOntoSpan(Mat op, Vec b, const std::vector<Vec>& directions,
                               AOrthonormalBasis* basis, Vec guess, double* energy);

/// Replaces `ritz` by the (at most) `max_dimension` Ritz vectors of `op` with the lowest Ritz
/// values over span[basis U, directions] (the pencil Z'AZ, Z'Z; one MatMult per direction,
/// A U known), each normalised to unit 2-norm. Directions that are numerically dependent are left
/// out; if nothing independent remains, `ritz` is emptied.
PetscErrorCode HarvestRitzVectors(Mat op, const AOrthonormalBasis& basis,
                                  const std::vector<Vec>& directions, int max_dimension,
                                  std::vector<Vec>* ritz);

}  // namespace warmstart::petsc::internal
