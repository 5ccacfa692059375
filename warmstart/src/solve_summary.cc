// Names of the enums and the one-line report of a SolveSummary.
#include "warmstart/solve_summary.h"

#include <cstdio>

namespace warmstart {

const char* TerminationTypeToString(TerminationType type) {
  switch (type) {
    case TerminationType::kConverged: return "converged";
    case TerminationType::kMaxIterations: return "max_iterations";
    case TerminationType::kNumericalFailure: return "numerical_failure";
    case TerminationType::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

const char* GuessStatusToString(GuessStatus status) {
  switch (status) {
    case GuessStatus::kNotUsed: return "not_used";
    case GuessStatus::kAccepted: return "accepted";
    case GuessStatus::kScaled: return "scaled";
    case GuessStatus::kRejectedWrongSize: return "rejected_wrong_size";
    case GuessStatus::kRejectedNonFinite: return "rejected_non_finite";
    case GuessStatus::kRejectedNonPositiveEnergy: return "rejected_non_positive_energy";
  }
  return "unknown";
}

bool IsRejected(GuessStatus status) {
  return status == GuessStatus::kRejectedWrongSize || status == GuessStatus::kRejectedNonFinite ||
         status == GuessStatus::kRejectedNonPositiveEnergy;
}

std::string SolveSummary::BriefReport() const {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "%s: %s after %d iterations, |r0| %.3e -> |r| %.3e (|b| %.3e, tol %.3e), "
                "%.3e s",
                solver.empty() ? "solver" : solver.c_str(), TerminationTypeToString(termination_type),
                num_iterations, initial_residual_norm, final_residual_norm, rhs_norm, tolerance,
                time_in_seconds);
  std::string report = buffer;
  if (!warm_start.empty()) {
    std::snprintf(buffer, sizeof(buffer), "; guess %s (%s), %.3e s", warm_start.c_str(),
                  GuessStatusToString(guess_status), guess_time_in_seconds);
    report += buffer;
  }
  if (recycled_dimension >= 0) {
    std::snprintf(buffer, sizeof(buffer), "; recycled %d directions, |r0| after them %.3e",
                  recycled_dimension, deflated_initial_residual_norm);
    report += buffer;
    if (!recycled_space_note.empty()) report += " (" + recycled_space_note + ")";
  }
  if (!message.empty()) report += "; " + message;
  return report;
}

}  // namespace warmstart
