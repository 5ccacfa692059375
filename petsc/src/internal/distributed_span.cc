// Distributed A-orthonormalisation, Galerkin projection and Rayleigh-Ritz (see the header).
#include "internal/distributed_span.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "warmstart/classical_warm_starts.h"  // kProjectionDependenceThreshold

namespace warmstart::petsc::internal {
namespace {

// Directions of span[U, D] whose share of Z'Z (after scaling each to unit norm) is below this
// fraction of the largest eigenvalue are numerically dependent and left out of the Ritz step: the
// recorded CG steps of a solve that converges fast are nearly parallel to the basis.
constexpr double kRitzDependence = 1e-12;

PetscErrorCode EnsureColumns(Vec like, int count, std::vector<Vec>* columns) {
  PetscFunctionBeginUser;
  while (static_cast<int>(columns->size()) < count) {
    Vec v = nullptr;
    PetscCall(VecDuplicate(like, &v));
    columns->push_back(v);
  }
  PetscFunctionReturn(0);
}

}  // namespace

void AOrthonormalBasis::Clear() {
  for (Vec& v : u) VecDestroy(&v);
  for (Vec& v : au) VecDestroy(&v);
  u.clear();
  au.clear();
  size = 0;
}

PetscErrorCode ProjectOntoSpan(Mat op, Vec b, const std::vector<Vec>& directions,
                               AOrthonormalBasis* basis, Vec guess, double* energy) {
  PetscFunctionBeginUser;
  basis->size = 0;
  *energy = 0;
  if (directions.empty()) PetscFunctionReturn(0);
  PetscCall(EnsureColumns(b, static_cast<int>(directions.size()), &basis->u));
  PetscCall(EnsureColumns(b, static_cast<int>(directions.size()), &basis->au));
  std::vector<PetscScalar> coefficients(directions.size());
  int m = 0;
  for (Vec direction : directions) {
    Vec u = basis->u[m], au = basis->au[m];
    PetscCall(VecCopy(direction, u));
    PetscCall(MatMult(op, u, au));
    PetscScalar original = 0;
    PetscCall(VecDot(au, u, &original));
    if (!(PetscRealPart(original) > 0.0) || !std::isfinite(PetscRealPart(original))) continue;
    // Classical Gram-Schmidt in the A inner product, twice ("twice is enough"): one reduction
    // per pass instead of one per basis vector.
    for (int pass = 0; pass < 2 && m > 0; ++pass) {
      PetscCall(VecMDot(au, m, basis->u.data(), coefficients.data()));  // u_j' A u
      for (int j = 0; j < m; ++j) coefficients[j] = -coefficients[j];
      PetscCall(VecMAXPY(u, m, coefficients.data(), basis->u.data()));
      PetscCall(VecMAXPY(au, m, coefficients.data(), basis->au.data()));
    }
    PetscScalar remaining = 0;
    PetscCall(VecDot(au, u, &remaining));
    if (!(PetscRealPart(remaining) >
          kProjectionDependenceThreshold * PetscRealPart(original))) {
      continue;
    }
    const PetscScalar inverse_norm = 1.0 / std::sqrt(PetscRealPart(remaining));
    PetscCall(VecScale(u, inverse_norm));
    PetscCall(VecScale(au, inverse_norm));
    ++m;
  }
  basis->size = m;
  if (m == 0) PetscFunctionReturn(0);
  // x0 = sum_j u_j (u_j' A x*) = sum_j u_j (u_j' b).
  PetscCall(VecMDot(b, m, basis->u.data(), coefficients.data()));
  PetscCall(VecSet(guess, 0.0));
  PetscCall(VecMAXPY(guess, m, coefficients.data(), basis->u.data()));
  double sum = 0;
  for (int j = 0; j < m; ++j) sum += PetscRealPart(coefficients[j]) * PetscRealPart(coefficients[j]);
  *energy = sum;
  PetscFunctionReturn(0);
}

PetscErrorCode HarvestRitzVectors(Mat op, const AOrthonormalBasis& basis,
                                  const std::vector<Vec>& directions, int max_dimension,
                                  std::vector<Vec>* ritz) {
  PetscFunctionBeginUser;
  const int m = basis.size;
  const int l = static_cast<int>(directions.size());
  const int c = m + l;
  if (c == 0) PetscFunctionReturn(0);  // nothing new: keep the space
  std::vector<Vec> z(basis.u.begin(), basis.u.begin() + m), az(basis.au.begin(), basis.au.begin() + m);
  std::vector<Vec> applied(l, nullptr);
  for (int j = 0; j < l; ++j) {
    PetscCall(VecDuplicate(directions[j], &applied[j]));
    PetscCall(MatMult(op, directions[j], applied[j]));
    z.push_back(directions[j]);
    az.push_back(applied[j]);
  }
  Eigen::MatrixXd stiffness(c, c), gram(c, c);
  std::vector<PetscScalar> column(c);
  for (int j = 0; j < c; ++j) {
    PetscCall(VecMDot(az[j], c, z.data(), column.data()));  // z_i' A z_j
    for (int i = 0; i < c; ++i) stiffness(i, j) = PetscRealPart(column[i]);
    PetscCall(VecMDot(z[j], c, z.data(), column.data()));  // z_i' z_j
    for (int i = 0; i < c; ++i) gram(i, j) = PetscRealPart(column[i]);
  }
  for (Vec& v : applied) PetscCall(VecDestroy(&v));
  stiffness = 0.5 * (stiffness + stiffness.transpose()).eval();
  gram = 0.5 * (gram + gram.transpose()).eval();
  // Unit columns, then the independent part of Z'Z whitened: C = S Q Lambda^-1/2.
  Eigen::VectorXd unit(c);
  for (int i = 0; i < c; ++i) unit[i] = gram(i, i) > 0 ? 1.0 / std::sqrt(gram(i, i)) : 0.0;
  const Eigen::MatrixXd scaled_gram = unit.asDiagonal() * gram * unit.asDiagonal();
  const Eigen::MatrixXd scaled_stiffness = unit.asDiagonal() * stiffness * unit.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> gram_eigen(scaled_gram);
  std::vector<Eigen::VectorXd> combinations;
  if (gram_eigen.info() == Eigen::Success && gram_eigen.eigenvalues().allFinite() &&
      gram_eigen.eigenvalues()[c - 1] > 0.0 && scaled_stiffness.allFinite()) {
    const Eigen::VectorXd& values = gram_eigen.eigenvalues();
    int first = 0;
    while (first < c && !(values[first] > kRitzDependence * values[c - 1])) ++first;
    const int rank = c - first;
    const Eigen::MatrixXd whiten = gram_eigen.eigenvectors().rightCols(rank) *
                                   values.tail(rank).cwiseSqrt().cwiseInverse().asDiagonal();
    const Eigen::MatrixXd reduced = whiten.transpose() * scaled_stiffness * whiten;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> pencil(0.5 * (reduced + reduced.transpose()));
    if (pencil.info() == Eigen::Success) {
      const int kept = std::min(max_dimension, rank);
      const Eigen::MatrixXd transform =
          unit.asDiagonal() * whiten * pencil.eigenvectors().leftCols(kept);  // ascending values
      if (transform.allFinite()) {
        for (int k = 0; k < kept; ++k) combinations.push_back(transform.col(k));
      }
    }
  }
  // The new W never aliases Z (U holds copies), so the old W's storage is reused.
  const int kept = static_cast<int>(combinations.size());
  if (kept > 0) PetscCall(EnsureColumns(z.front(), kept, ritz));
  while (static_cast<int>(ritz->size()) > kept) {
    PetscCall(VecDestroy(&ritz->back()));
    ritz->pop_back();
  }
  std::vector<PetscScalar> weights(c);
  for (int k = 0; k < kept; ++k) {
    for (int i = 0; i < c; ++i) weights[i] = combinations[k][i];
    PetscCall(VecSet((*ritz)[k], 0.0));
    PetscCall(VecMAXPY((*ritz)[k], c, weights.data(), z.data()));
    PetscCall(VecNormalize((*ritz)[k], nullptr));
  }
  PetscFunctionReturn(0);
}

}  // namespace warmstart::petsc::internal
