// One summary for every solver of the library: how it ended, how much it cost, how accurate it is.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace warmstart {

enum class TerminationType {
  kConverged,         ///< ||b - A x|| <= max(rtol ||b||, atol).
  kMaxIterations,     ///< The iteration budget ran out; x is the last (finite) iterate.
  kNumericalFailure,  ///< NaN/inf or a breakdown (e.g. p'Ap <= 0); x is finite (see message).
  kInvalidInput,      ///< Options, sizes or inputs were rejected; x is untouched.
};

const char* TerminationTypeToString(TerminationType type);

/// What happened to the initial guess before the solve (filled by SolveWithWarmStart).
enum class GuessStatus {
  kNotUsed,            ///< The solver ignores initial guesses (direct solvers) or none was formed.
  kAccepted,           ///< The predicted guess was used as it was.
  kScaled,             ///< Used after the energy-optimal rescaling.
  kRejectedWrongSize,  ///< Wrong size: replaced by zero.
  kRejectedNonFinite,  ///< NaN or inf: replaced by zero.
  kRejectedNonPositiveEnergy,  ///< x0' A x0 <= 0 or not finite while scaling: replaced by zero.
};

const char* GuessStatusToString(GuessStatus status);
bool IsRejected(GuessStatus status);

struct SolveSummary {
  TerminationType termination_type = TerminationType::kInvalidInput;
  std::string message;
  std::string solver;  ///< e.g. "conjugate_gradient(jacobi)".

  int num_iterations = -1;
  double rhs_norm = -1;                ///< ||b||.
  double tolerance = -1;               ///< The absolute threshold max(rtol ||b||, atol) used.
  double initial_residual_norm = -1;   ///< ||b - A x0|| for the guess actually used.
  double final_residual_norm = -1;     ///< ||b - A x|| recomputed from x, not a recurrence.
  double time_in_seconds = -1;         ///< Wall time of the solve (guess excluded).
  /// ||b - A x_k|| per iteration (index 0 is the initial residual), only when requested in the
  /// options; recurrence values for CG, true residuals for Gauss-Seidel.
  std::vector<double> residual_history;

  // Recycled Krylov space (deflated solvers only; -1 and empty for the others).
  int recycled_dimension = -1;  ///< Directions deflated in this solve (0: the plain iteration).
  /// ||b - A x0|| after the Galerkin start x0 = x_-1 + W (W'AW)^-1 W' r_-1, where x_-1 is the
  /// guess whose residual is initial_residual_norm.
  double deflated_initial_residual_norm = -1;
  /// What the safeguard or the refresh rule did to the space (why it was dropped or reduced).
  std::string recycled_space_note;
  /// Part of time_in_seconds spent on the space: A W, W'AW and its checks, the harvest.
  double recycled_space_seconds = -1;

  // Warm start (SolveWithWarmStart fills these; a plain Solve leaves them as they are).
  std::string warm_start;               ///< Name of the warm start, empty if none.
  GuessStatus guess_status = GuessStatus::kNotUsed;
  double guess_scale = -1;              ///< The energy-optimal factor applied, -1 if none.
  double guess_time_in_seconds = -1;    ///< Time to predict and safeguard the guess.

  /// Sets how the solve ended (for solver implementations).
  void SetTermination(TerminationType type, std::string text, int iterations) {
    termination_type = type;
    message = std::move(text);
    num_iterations = iterations;
  }

  bool IsConverged() const { return termination_type == TerminationType::kConverged; }
  /// Converged or out of budget: x is a finite approximation worth using.
  bool IsSolutionUsable() const {
    return termination_type == TerminationType::kConverged ||
           termination_type == TerminationType::kMaxIterations;
  }
  /// One line: solver, termination, iterations, residuals, time, guess.
  std::string BriefReport() const;
};

}  // namespace warmstart
