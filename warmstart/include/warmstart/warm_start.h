// The warm-start interface: predict an initial guess for a system, observe its converged solution,
// reset. The shape of PETSc's KSPGuess (form, update, reset) with Drake's non-virtual interface.
//
// Design note. A warm start only proposes; it never decides convergence. The public entry
// PredictGuess calls the implementation and then applies the safeguard (ApplySafeguard below):
// a guess of the wrong size or with NaN/inf is replaced by zero and counted, and, if asked, the
// guess is rescaled by the energy-optimal factor alpha = (x0' b) / (x0' A x0). For SPD A this
// alpha minimises the A-norm error ||alpha x0 - x*||_A over alpha, so the scaled guess is never
// worse in the A-norm than the zero guess (alpha = 0 is among the candidates). A bad guess therefore
// costs iterations, never correctness. Time spent in PredictGuess is the caller's to report: see
// SolveWithWarmStart, which counts it.
#pragma once

#include <string>

#include "warmstart/linear_operator.h"
#include "warmstart/solve_summary.h"
#include "warmstart/types.h"

namespace warmstart {

struct SafeguardOptions {
  /// Rescale every accepted guess by alpha = (x0' b) / (x0' A x0) (one extra operator apply).
  bool energy_optimal_scaling = false;
};

/// What the safeguard did to one guess.
struct GuessReport {
  GuessStatus status = GuessStatus::kNotUsed;
  double scale = -1;  ///< alpha when scaling was applied, -1 otherwise.
};

/// The safeguard's decision for a guess x0 from its energy x0' A x0 and its projection x0' b (any
/// vector representation: the PETSc plugin computes both with distributed reductions). A zero guess
/// (`guess_is_zero`) stays zero and is accepted; a non-positive or non-finite energy, or a
/// non-finite projection, rejects the guess (kRejectedNonPositiveEnergy: use zero); otherwise
/// kScaled with `*scale` = alpha = projection / energy, the factor that minimises
/// ||alpha x0 - x*||_A, so that alpha x0 is never worse than zero in the A-norm.
GuessStatus DecideEnergyOptimalScale(double energy, double projection, bool guess_is_zero,
                                     double* scale);

/// Checks `guess` for size rows() and finiteness (replacing it by zero if it fails) and applies the
/// optional energy-optimal scaling. Usable on its own for guesses that do not come from a WarmStart.
/// `work` is scratch space of rows() entries (resized if needed; reuse it to avoid allocation).
GuessReport ApplySafeguard(const SafeguardOptions& options, const LinearOperator& op,
                           const Vector& rhs, Vector* guess, Vector* work);

class WarmStart {
 public:
  virtual ~WarmStart() = default;

  /// Writes a guess for A x = b into `guess` (resized to rows()). Always returns a finite vector of
  /// the right size; the report says whether the safeguard intervened. An rhs of the wrong size or
  /// with NaN/inf gives the zero guess (rejected) without calling the implementation.
  GuessReport PredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess);

  /// Tells the warm start the solution that the solver reached for the system it was last asked
  /// about. Non-finite or wrong-size solutions are ignored (and counted).
  void ObserveSolution(const LinearOperator& op, const Vector& rhs, const Vector& solution);

  /// Forgets all history (a new simulation, a change of problem size).
  void Reset();

  /// Says which outer (Newton-like) iteration of a nonlinear solve the next predictions are for
  /// (0: the first system of a time step). The generic outer loop (outer_loop.h) calls it before
  /// each solve, so that composites (OuterIterationWarmStart) can keep one history per outer
  /// iteration; simple warm starts ignore it.
  void BeginOuterIteration(int outer_iteration) { DoBeginOuterIteration(outer_iteration); }

  /// Whether a prediction for an unknown of `size` entries would be informed (history or a model)
  /// rather than the zero fallback. Nonlinear solvers use it to keep their default starting point
  /// (zero is no fallback for, e.g., quaternions); linear solvers do not need it.
  bool HasInformedGuess(int size) const { return DoHasInformedGuess(size); }

  /// Short name with essential options, e.g. "extrapolation(2)".
  virtual std::string Name() const = 0;

  void set_safeguard_options(const SafeguardOptions& options) { safeguard_ = options; }
  const SafeguardOptions& safeguard_options() const { return safeguard_; }

  int num_predictions() const { return num_predictions_; }
  /// Guesses replaced by zero (wrong size, non-finite, or non-positive energy when scaling).
  int num_rejected_guesses() const { return num_rejected_guesses_; }
  int num_scaled_guesses() const { return num_scaled_guesses_; }
  int num_ignored_observations() const { return num_ignored_observations_; }

 protected:
  /// Writes the raw guess. `guess` arrives sized rows() and zeroed; it may be resized or filled
  /// with anything: the public entry checks it.
  virtual void DoPredictGuess(const LinearOperator& op, const Vector& rhs, Vector* guess) = 0;
  /// Receives a finite solution of size rows().
  virtual void DoObserveSolution(const LinearOperator& op, const Vector& rhs,
                                 const Vector& solution);
  virtual void DoReset() {}
  virtual bool DoHasInformedGuess(int /*size*/) const { return true; }
  virtual void DoBeginOuterIteration(int /*outer_iteration*/) {}

 private:
  SafeguardOptions safeguard_;
  Vector work_;
  int num_predictions_ = 0;
  int num_rejected_guesses_ = 0;
  int num_scaled_guesses_ = 0;
  int num_ignored_observations_ = 0;
};

}  // namespace warmstart
