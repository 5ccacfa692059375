// The recycled space's safeguard, projections and harmonic Rayleigh-Ritz refresh (see the header).
#include "internal/recycled_space.h"

#include <Eigen/Eigenvalues>  // also GeneralizedSelfAdjointEigenSolver
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace warmstart::internal {
namespace {

// Directions of [W, P] whose M-norm is below this fraction of the largest (eigenvalues of Z'MZ)
// are numerically in the span of the others and are left out of the Rayleigh-Ritz step.
constexpr double kHarvestDependence = 1e-12;

}  // namespace

void RecycledSpace::Drop(const std::string& why, std::string* note) {
  if (!note->empty()) *note += "; ";
  *note += "recycled space dropped: " + why;
  directions_.resize(0, 0);
  applied_directions_.resize(0, 0);
}

int RecycledSpace::Prepare(const LinearOperator& op, std::string* note) {
  note->clear();
  num_recorded_ = 0;
  recording_ = true;
  const int n = op.rows();
  const int l = settings_.num_harvested_directions;
  if (recorded_.rows() != n || recorded_.cols() != l) {
    recorded_.resize(n, l);
    betas_.resize(l);
    rhos_.resize(l);
    curvatures_.resize(l);
  }
  if (directions_.cols() == 0) return 0;
  if (directions_.rows() != n) {
    std::ostringstream out;
    out << "it has " << directions_.rows() << " rows, the system " << n;
    Drop(out.str(), note);
    reference_rate_ = -1;  // a new problem: the plain rate is measured again
    return 0;
  }
  if (!directions_.allFinite()) {
    Drop("its directions are not finite", note);
    return 0;
  }
  const int m = dimension();
  applied_directions_.resize(n, m);
  for (int j = 0; j < m; ++j) op.Apply(directions_.col(j), applied_directions_.col(j));
  if (!applied_directions_.allFinite()) {
    Drop("A W is not finite", note);
    return 0;
  }
  Matrix gram = directions_.transpose() * applied_directions_;
  gram = 0.5 * (gram + gram.transpose()).eval();
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(gram);
  if (eigen.info() != Eigen::Success || !eigen.eigenvalues().allFinite()) {
    Drop("W'AW has no eigen-decomposition", note);
    return 0;
  }
  const Vector& values = eigen.eigenvalues();  // ascending
  const double largest = values[m - 1];
  if (!(largest > 0.0)) {
    Drop("W'AW is not positive definite (largest eigenvalue " + std::to_string(largest) + ")",
         note);
    return 0;
  }
  // A clearly negative eigenvalue means A is not positive definite on span W: deflating with it
  // would hide that from CG, so the space goes and the plain iteration reports the breakdown.
  if (values[0] < -settings_.max_condition_number * std::numeric_limits<double>::epsilon() *
                      largest * m) {
    Drop("W'AW is indefinite (smallest eigenvalue " + std::to_string(values[0]) +
             "): the operator is not positive definite on the space",
         note);
    return 0;
  }
  const double floor = largest / settings_.max_condition_number;
  int first_kept = 0;
  while (first_kept < m && !(values[first_kept] > floor)) ++first_kept;
  if (first_kept > 0) {
    // Keep the well-conditioned part: W <- W Q_kept Lambda_kept^-1/2, so that W'AW = I.
    const int kept = m - first_kept;
    const Matrix transform =
        eigen.eigenvectors().rightCols(kept) *
        values.tail(kept).cwiseSqrt().cwiseInverse().asDiagonal();
    directions_ = (directions_ * transform).eval();
    applied_directions_ = (applied_directions_ * transform).eval();
    std::ostringstream out;
    out << "recycled space reduced: " << first_kept << " of " << m
        << " directions dependent (W'AW condition above " << settings_.max_condition_number << ")";
    *note = out.str();
    gram = directions_.transpose() * applied_directions_;
    gram = 0.5 * (gram + gram.transpose()).eval();
  }
  gram_.compute(gram);
  if (gram_.info() != Eigen::Success) {
    Drop("the Cholesky factorisation of W'AW failed", note);
    return 0;
  }
  energy_ = gram;
  coefficients_.resize(dimension());
  recorded_coefficients_.resize(dimension(), l);
  return dimension();
}

void RecycledSpace::CorrectIterate(Vector* x, Vector* r) {
  if (dimension() == 0) return;
  coefficients_.noalias() = directions_.transpose() * *r;
  gram_.solveInPlace(coefficients_);
  x->noalias() += directions_ * coefficients_;
  r->noalias() -= applied_directions_ * coefficients_;
}

void RecycledSpace::DeflateDirection(const Vector& z, Vector* p) {
  if (dimension() == 0) return;
  coefficients_.noalias() = applied_directions_.transpose() * z;
  gram_.solveInPlace(coefficients_);
  p->noalias() -= directions_ * coefficients_;
}

void RecycledSpace::RecordDirection(const Vector& p, double beta, double rho, double curvature) {
  if (beta == 0.0 && num_recorded_ > 0) recording_ = false;  // a restart from the true residual
  if (!recording_ || num_recorded_ >= recorded_.cols()) return;
  recorded_.col(num_recorded_) = p;
  if (dimension() > 0) recorded_coefficients_.col(num_recorded_) = coefficients_;
  betas_[num_recorded_] = beta;
  rhos_[num_recorded_] = rho;
  curvatures_[num_recorded_] = curvature;
  ++num_recorded_;
}

void RecycledSpace::Harvest(const Preconditioner& preconditioner, int num_used_directions,
                            double iterations_per_decade, std::string* note) {
  auto append = [&](const std::string& text) {
    if (!note->empty()) *note += "; ";
    *note += text;
  };
  const int n = static_cast<int>(recorded_.rows());
  const int m = num_used_directions;
  const int l = num_recorded_;
  if (l > 0) {
    // Z = [W, P]. Deflated PCG keeps p_i' A p_j = 0 (i != j), W' A P = 0, W' r_j = 0 and
    // z_i' r_j = 0 (i != j), so with zhat_j = z_j - W mu_j = p_j - beta_j p_{j-1}:
    //   Z'AZ = diag(W'AW, p_j' A p_j),
    //   Zhat'M Zhat = diag(rho) + Mu' (W'MW) Mu,  W'M Zhat = -(W'MW) Mu,
    // and P = Zhat U^-1 with U unit upper bidiagonal (-beta_j above the diagonal). Only W'MW
    // needs vectors of size n: the pencil costs m applies of M and m^2 n flops, not (m + l)^2 n.
    const int c = m + l;
    Matrix wmw = Matrix::Zero(m, m);
    if (m > 0) {
      column_.resize(n);
      product_.resize(n);
      multiplied_.resize(n, m);
      for (int j = 0; j < m; ++j) {
        column_ = directions_.col(j);
        preconditioner.Multiply(column_, &product_);
        multiplied_.col(j) = product_;
      }
      wmw.noalias() = directions_.transpose() * multiplied_;
      wmw = 0.5 * (wmw + wmw.transpose()).eval();
    }
    Matrix bidiagonal = Matrix::Identity(l, l);
    for (int j = 1; j < l; ++j) bidiagonal(j - 1, j) = -betas_[j];
    Matrix zmz = rhos_.head(l).asDiagonal();
    Matrix wmz = Matrix::Zero(m, l);
    if (m > 0) {
      const auto mu = recorded_coefficients_.leftCols(l);
      zmz += mu.transpose() * wmw * mu;
      wmz = -wmw * mu;
    }
    // P'MP = U^-T (Zhat'M Zhat) U^-1 and W'MP = (W'M Zhat) U^-1, by triangular solves with U'.
    const Matrix lower = bidiagonal.transpose();
    const auto lower_view = lower.triangularView<Eigen::Lower>();
    const Matrix left = lower_view.solve(zmz);                                  // U^-T ZMZ
    const Matrix pmp = lower_view.solve(Matrix(left.transpose())).transpose();  // ... U^-1
    const Matrix wmp = lower_view.solve(Matrix(wmz.transpose())).transpose();
    Matrix gram(c, c);
    gram.topLeftCorner(m, m) = wmw;
    gram.topRightCorner(m, l) = wmp;
    gram.bottomLeftCorner(l, m) = wmp.transpose();
    gram.bottomRightCorner(l, l) = 0.5 * (pmp + pmp.transpose());
    Matrix energy = Matrix::Zero(c, c);
    if (m > 0) energy.topLeftCorner(m, m) = energy_;
    energy.bottomRightCorner(l, l) = curvatures_.head(l).asDiagonal();
    // The k lowest Ritz pairs of energy y = theta gram y. Usually gram is well conditioned and one
    // Cholesky-based generalized solve does it; when directions are nearly dependent (gram close
    // to singular) its independent part is whitened by an eigen-decomposition instead.
    Matrix transform;
    const int k_wanted = settings_.max_dimension;
    const Eigen::GeneralizedSelfAdjointEigenSolver<Matrix> pencil(energy, gram);
    if (pencil.info() == Eigen::Success && pencil.eigenvalues().allFinite() &&
        pencil.eigenvalues()[0] > 0.0 &&
        pencil.eigenvalues()[c - 1] < 1.0 / kHarvestDependence * pencil.eigenvalues()[0]) {
      transform = pencil.eigenvectors().leftCols(std::min(k_wanted, c));
    } else {
      const Eigen::SelfAdjointEigenSolver<Matrix> gram_eigen(gram);
      if (gram_eigen.info() == Eigen::Success && gram_eigen.eigenvalues().allFinite() &&
          gram_eigen.eigenvalues()[c - 1] > 0.0) {
        const Vector& values = gram_eigen.eigenvalues();
        int first = 0;
        while (first < c && !(values[first] > kHarvestDependence * values[c - 1])) ++first;
        const int rank = c - first;
        // C = Q Lambda^-1/2 over the independent part: C' Z'MZ C = I.
        const Matrix whiten = gram_eigen.eigenvectors().rightCols(rank) *
                              values.tail(rank).cwiseSqrt().cwiseInverse().asDiagonal();
        const Matrix reduced = whiten.transpose() * energy * whiten;
        const Eigen::SelfAdjointEigenSolver<Matrix> ritz(0.5 * (reduced + reduced.transpose()));
        if (ritz.info() == Eigen::Success) {
          transform = whiten * ritz.eigenvectors().leftCols(std::min(k_wanted, rank));
        }
      }
    }
    bool harvested = false;
    if (transform.cols() > 0 && transform.allFinite()) {
      // Ascending Ritz values: the first k vectors are the low end of M^-1 A's spectrum.
      next_.noalias() = recorded_.leftCols(l) * transform.bottomRows(l);
      if (m > 0) next_.noalias() += directions_ * transform.topRows(m);
      if (next_.allFinite()) {
        directions_.swap(next_);
        harvested = true;
      }
    }
    if (!harvested) {
      directions_.resize(0, 0);
      append("recycled space dropped: the Rayleigh-Ritz step failed");
    }
  }
  // The refresh rule: a space that makes the iteration converge more slowly per decade of
  // residual reduction than the plain iteration did is not helping; drop it and start afresh.
  if (iterations_per_decade < 0) return;
  if (m == 0) {
    reference_rate_ = iterations_per_decade;
  } else if (reference_rate_ > 0 &&
             iterations_per_decade > settings_.max_rate_ratio * reference_rate_) {
    std::ostringstream out;
    out << "recycled space dropped after this solve: " << iterations_per_decade
        << " iterations per decade with it, " << reference_rate_ << " without (max_rate_ratio "
        << settings_.max_rate_ratio << ")";
    append(out.str());
    directions_.resize(0, 0);
  }
}

void RecycledSpace::SetDirections(const Matrix& directions) {
  directions_ = directions;
  applied_directions_.resize(0, 0);
}

void RecycledSpace::Clear() {
  directions_.resize(0, 0);
  applied_directions_.resize(0, 0);
  num_recorded_ = 0;
  recording_ = true;
  reference_rate_ = -1;
}

}  // namespace warmstart::internal
