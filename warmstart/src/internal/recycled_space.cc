// The recycled space's safeguard, projections and harmonic Rayleigh-Ritz refresh (see the header).
#include "internal/recycled_space.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace warmstart::internal {
namespace {

// Directions of [W, P] whose A-norm is below this fraction of the largest (eigenvalues of Z'AZ)
// are numerically in the span of the others; W'AW of the kept ones then has a condition number
// of at most 1 / this, far below what the solve's max_condition_number allows.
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
  const int n = op.rows();
  const int l = settings_.num_harvested_directions;
  if (recorded_.rows() != n || recorded_.cols() != l) {
    recorded_.resize(n, l);
    applied_recorded_.resize(n, l);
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
  coefficients_.resize(dimension());
  projected_.resize(dimension());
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

void RecycledSpace::RecordDirection(const Vector& p, const Vector& applied_p) {
  if (num_recorded_ >= recorded_.cols()) return;
  recorded_.col(num_recorded_) = p;
  applied_recorded_.col(num_recorded_) = applied_p;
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
  if (l > 0 && m + l > 0) {
    // Z = [W, P], A Z = [A W, A P]: the projected pencil of the harmonic Ritz values of M^-1 A,
    // (AZ)' M^-1 (AZ) y = theta Z'AZ y, which needs M^-1 only (the preconditioner's Apply).
    const int c = m + l;
    Matrix basis(n, c), applied(n, c), preconditioned(n, c);
    if (m > 0) {
      basis.leftCols(m) = directions_;
      applied.leftCols(m) = applied_directions_;
    }
    basis.rightCols(l) = recorded_.leftCols(l);
    applied.rightCols(l) = applied_recorded_.leftCols(l);
    Vector column(n), result(n);
    for (int j = 0; j < c; ++j) {
      column = applied.col(j);
      preconditioner.Apply(column, &result);
      preconditioned.col(j) = result;
    }
    Matrix energy = basis.transpose() * applied;  // Z'AZ
    energy = 0.5 * (energy + energy.transpose()).eval();
    Matrix harmonic = applied.transpose() * preconditioned;  // (AZ)' M^-1 (AZ)
    harmonic = 0.5 * (harmonic + harmonic.transpose()).eval();
    const Eigen::SelfAdjointEigenSolver<Matrix> energy_eigen(energy);
    bool harvested = false;
    if (energy_eigen.info() == Eigen::Success && energy_eigen.eigenvalues().allFinite() &&
        energy_eigen.eigenvalues()[c - 1] > 0.0) {
      const Vector& values = energy_eigen.eigenvalues();
      int first = 0;
      while (first < c && !(values[first] > kHarvestDependence * values[c - 1])) ++first;
      const int rank = c - first;
      // C = Q Lambda^-1/2 over the independent part: C' Z'AZ C = I.
      const Matrix whiten = energy_eigen.eigenvectors().rightCols(rank) *
                            values.tail(rank).cwiseSqrt().cwiseInverse().asDiagonal();
      const Matrix reduced = whiten.transpose() * harmonic * whiten;
      const Eigen::SelfAdjointEigenSolver<Matrix> ritz(0.5 * (reduced + reduced.transpose()));
      if (ritz.info() == Eigen::Success) {
        const int k = std::min(settings_.max_dimension, rank);
        // Ascending harmonic Ritz values: the first k are the low end of M^-1 A's spectrum.
        const Matrix next = basis * (whiten * ritz.eigenvectors().leftCols(k));
        if (next.allFinite()) {
          directions_ = next;
          harvested = true;
        }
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
  reference_rate_ = -1;
}

}  // namespace warmstart::internal
