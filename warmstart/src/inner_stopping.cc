// The inner stopping policies (see inner_stopping.h).
#include "warmstart/inner_stopping.h"

#include <algorithm>
#include <sstream>

#include "internal/solve_checks.h"
#include "warmstart/enum_names.h"

namespace warmstart {

const char* StoppingPolicyToString(StoppingPolicy policy) {
  switch (policy) {
    case StoppingPolicy::kPerSystem: return "per_system";
    case StoppingPolicy::kPerStep: return "per_step";
    case StoppingPolicy::kEisenstatWalker: return "eisenstat_walker";
  }
  return "unknown";
}

bool ParseStoppingPolicy(const std::string& name, StoppingPolicy* policy) {
  return ParseEnumName(name,
                       {StoppingPolicy::kPerSystem, StoppingPolicy::kPerStep,
                        StoppingPolicy::kEisenstatWalker},
                       StoppingPolicyToString, policy);
}

bool InnerStoppingOptions::IsValid(std::string* error) const {
  if (!internal::CheckStopping(max_num_iterations, relative_tolerance, 0.0, error)) return false;
  if (policy != StoppingPolicy::kEisenstatWalker) return true;
  std::ostringstream out;
  if (!(eisenstat_walker_gamma > 0 && eisenstat_walker_gamma <= 1)) {
    out << "eisenstat_walker_gamma = " << eisenstat_walker_gamma << " must be in (0, 1]";
  } else if (!(eisenstat_walker_max_forcing > 0 && eisenstat_walker_max_forcing < 1)) {
    out << "eisenstat_walker_max_forcing = " << eisenstat_walker_max_forcing
        << " must be in (0, 1)";
  } else {
    return true;
  }
  if (error != nullptr) *error = out.str();
  return false;
}

StoppingCriteria PerSystemStopping::Next(int, double) {
  return {max_num_iterations_, relative_tolerance_, 0.0};
}

StoppingCriteria PerStepStopping::Next(int outer_iteration, double rhs_norm) {
  if (outer_iteration == 0 || first_rhs_norm_ < 0) {
    first_rhs_norm_ = rhs_norm;
    return {max_num_iterations_, relative_tolerance_, 0.0};
  }
  return {max_num_iterations_, 0.0, relative_tolerance_ * first_rhs_norm_};
}

void EisenstatWalkerStopping::Begin() {
  first_rhs_norm_ = previous_rhs_norm_ = -1;
  previous_forcing_ = max_forcing_;
}

StoppingCriteria EisenstatWalkerStopping::Next(int outer_iteration, double rhs_norm) {
  if (outer_iteration == 0 || first_rhs_norm_ < 0) first_rhs_norm_ = rhs_norm;
  double forcing = max_forcing_;
  if (outer_iteration > 0 && previous_rhs_norm_ > 0) {
    const double ratio = rhs_norm / previous_rhs_norm_;
    forcing = gamma_ * ratio * ratio;
    // The safeguard keeps eta from dropping faster than the convergence can follow.
    const double safeguard = gamma_ * previous_forcing_ * previous_forcing_;
    if (safeguard > 0.1) forcing = std::max(forcing, safeguard);
    forcing = std::min(forcing, max_forcing_);
  }
  previous_forcing_ = forcing;
  previous_rhs_norm_ = rhs_norm;
  return {max_num_iterations_, std::max(forcing, relative_tolerance_),
          relative_tolerance_ * first_rhs_norm_};
}

std::unique_ptr<InnerStopping> CreateInnerStopping(const InnerStoppingOptions& options,
                                                   std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  switch (options.policy) {
    case StoppingPolicy::kPerSystem:
      return std::make_unique<PerSystemStopping>(options.relative_tolerance,
                                                 options.max_num_iterations);
    case StoppingPolicy::kPerStep:
      return std::make_unique<PerStepStopping>(options.relative_tolerance,
                                               options.max_num_iterations);
    case StoppingPolicy::kEisenstatWalker:
      return std::make_unique<EisenstatWalkerStopping>(
          options.relative_tolerance, options.max_num_iterations,
          options.eisenstat_walker_gamma, options.eisenstat_walker_max_forcing);
  }
  return nullptr;
}

}  // namespace warmstart
