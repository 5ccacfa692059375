// The inner stopping policies (see inner_stopping.h).
#include "warmstart/inner_stopping.h"

#include <algorithm>


namespace warmstart {

const char* StoppingPolicyToString(StoppingPolicy policy) {
  switch (policy) {
    case StoppingPolicy::kPerSystem: return "per_system";
    case StoppingPolicy::kPerStep: return "per_step";
    case StoppingPolicy::kEisenstatWalker: return "eisenstat_walker";
  }
  return "unknown";
}

const std::vector<StoppingPolicy>& AllStoppingPolicies() {
  static const std::vector<StoppingPolicy> policies = {
      StoppingPolicy::kPerStep, StoppingPolicy::kPerSystem, StoppingPolicy::kEisenstatWalker};
  return policies;
}

bool ParseStoppingPolicy(const std::string& name, StoppingPolicy* policy) {
  for (StoppingPolicy candidate : AllStoppingPolicies()) {
    if (name == StoppingPolicyToString(candidate)) {
      *policy = candidate;
      return true;
    }
  }
  return false;
}

const OptionSchema<InnerStoppingOptions>& InnerStoppingSchema() {
  using Options = InnerStoppingOptions;
  static const OptionSchema<Options> schema = [] {
    auto walker = [](const Options& o) { return o.policy == StoppingPolicy::kEisenstatWalker; };
    OptionSchema<Options> s;
    s.Choice<StoppingPolicy>("stopping", AllStoppingPolicies(), StoppingPolicyToString,
                             [](Options& o) -> StoppingPolicy& { return o.policy; },
                             "the target of each inner solve (docs/rod_simulator.md)");
    s.Number("relative_tolerance", NumberRange::HalfOpen(0, 1), "",
             [](Options& o) -> double& { return o.relative_tolerance; },
             "rtol of the inner solves: ||b - A x|| <= rtol ||b||");
    s.Integer("max_iterations", 1, 100'000'000,
              [](Options& o) -> int& { return o.max_num_iterations; },
              "inner iterations per solve");
    s.Number("eisenstat_walker_gamma", NumberRange::OpenClosed(0, 1), "",
             [](Options& o) -> double& { return o.eisenstat_walker_gamma; },
             "gamma of the forcing term")
        .When(walker);
    s.Number("eisenstat_walker_max_forcing", NumberRange::Open(0, 1), "",
             [](Options& o) -> double& { return o.eisenstat_walker_max_forcing; },
             "eta_max, the loosest forcing term")
        .When(walker);
    return s;
  }();
  return schema;
}

bool InnerStoppingOptions::IsValid(std::string* error) const {
  return InnerStoppingSchema().Validate(*this, "", error);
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
