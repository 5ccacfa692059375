// The warm-start base class (non-virtual interface) and the safeguard every guess passes through.
#include "warmstart/warm_start.h"

#include <cmath>

namespace warmstart {

GuessReport ApplySafeguard(const SafeguardOptions& options, const LinearOperator& op,
                           const Vector& rhs, Vector* guess, Vector* work) {
  const int n = op.rows();
  GuessReport report;
  if (guess->size() != n) {
    guess->setZero(n);
    report.status = GuessStatus::kRejectedWrongSize;
    return report;
  }
  if (!guess->allFinite()) {
    guess->setZero();
    report.status = GuessStatus::kRejectedNonFinite;
    return report;
  }
  report.status = GuessStatus::kAccepted;
  if (!options.energy_optimal_scaling) return report;
  work->resize(n);
  op.Apply(*guess, *work);
  const double energy = guess->dot(*work);
  const double projection = guess->dot(rhs);
  double scale = -1;
  report.status =
      DecideEnergyOptimalScale(energy, projection, energy == 0.0 && guess->isZero(0.0), &scale);
  if (report.status == GuessStatus::kRejectedNonPositiveEnergy) {
    guess->setZero();
  } else if (report.status == GuessStatus::kScaled) {
    report.scale = scale;
    *guess *= scale;
  }
  return report;
}

GuessStatus DecideEnergyOptimalScale(double energy, double projection, bool guess_is_zero,
                                     double* scale) {
  if (guess_is_zero) return GuessStatus::kAccepted;  // Zero stays zero; nothing to scale.
  if (!(energy > 0.0) || !std::isfinite(energy) || !std::isfinite(projection)) {
    return GuessStatus::kRejectedNonPositiveEnergy;
  }
  // alpha minimises ||alpha x0 - x*||_A^2 = alpha^2 x0'Ax0 - 2 alpha x0'b + const.
  *scale = projection / energy;
  return GuessStatus::kScaled;
}

GuessReport WarmStart::PredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) {
  ++num_predictions_;
  guess->setZero(op.rows());
  // A guess for a system that does not exist is no guess: the implementation (and the scaling)
  // would read rhs out of bounds or propagate its NaN.
  if (rhs.size() != op.rows() || !rhs.allFinite()) {
    ++num_rejected_guesses_;
    GuessReport report;
    report.status = rhs.size() != op.rows() ? GuessStatus::kRejectedWrongSize
                                            : GuessStatus::kRejectedNonFinite;
    return report;
  }
  DoPredictGuess(op, rhs, guess);
  const GuessReport report = ApplySafeguard(safeguard_, op, rhs, guess, &work_);
  if (IsRejected(report.status)) ++num_rejected_guesses_;
  if (report.status == GuessStatus::kScaled) ++num_scaled_guesses_;
  return report;
}

void WarmStart::ObserveSolution(const LinearOperator& op, const Vector& rhs,
                                const Vector& solution) {
  if (solution.size() != op.rows() || rhs.size() != op.rows() || !solution.allFinite()) {
    ++num_ignored_observations_;
    return;
  }
  DoObserveSolution(op, rhs, solution);
}

void WarmStart::Reset() { DoReset(); }

void WarmStart::DoObserveSolution(const LinearOperator&, const Vector&, const Vector&) {}

}  // namespace warmstart
