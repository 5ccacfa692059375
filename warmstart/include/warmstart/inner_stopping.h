// Inner stopping policies: how accurately each linear solve of a nonlinear (outer) iteration is
// solved. A Newton-like loop solves a sequence of systems whose right-hand sides shrink from one
// outer iteration to the next; asking each of them for the same relative accuracy wastes work on
// corrections already below the accuracy of the whole solve.
//
// Design note. A policy is a small object that is told when a nonlinear solve begins and hands out
// the StoppingCriteria of each outer iteration's solve in turn:
//   per_system        rtol ||b_j|| for every system (the paper's setting);
//   per_step          rtol ||b_0|| for j = 0, and that absolute target for the later systems,
//                     whose right-hand sides are corrections of the first (the default);
//   eisenstat_walker  the forcing term eta_j = gamma (||b_j|| / ||b_{j-1}||)^2 (Eisenstat and
//                     Walker 1996, choice 2, with their safeguard), eta_0 = eta_max, capped at
//                     eta_max and floored by the per_step target.
// Every policy keeps the solver's stopping rule ||b - A x|| <= max(rtol ||b||, atol) relative to
// ||b||; only the tolerances change.
#pragma once

#include <memory>
#include <string>

#include "warmstart/linear_solver.h"
#include "warmstart/option_schema.h"

namespace warmstart {

enum class StoppingPolicy { kPerSystem, kPerStep, kEisenstatWalker };
const char* StoppingPolicyToString(StoppingPolicy policy);
/// Parses "per_system", "per_step", "eisenstat_walker"; false if unknown.
bool ParseStoppingPolicy(const std::string& name, StoppingPolicy* policy);

const std::vector<StoppingPolicy>& AllStoppingPolicies();

struct InnerStoppingOptions {
  StoppingPolicy policy = StoppingPolicy::kPerStep;
  double relative_tolerance = 1e-6;  ///< rtol, in [0, 1).
  int max_num_iterations = 1000;     ///< Inner iterations per solve, >= 1.
  double eisenstat_walker_gamma = 0.9;         ///< eisenstat_walker only: in (0, 1].
  double eisenstat_walker_max_forcing = 1e-1;  ///< eisenstat_walker only: eta_max in (0, 1).
  /// InnerStoppingSchema().Validate with no key prefix (the Eisenstat-Walker fields only for
  /// that policy).
  bool IsValid(std::string* error) const;
};

/// The declared fields: "stopping", "relative_tolerance", "max_iterations",
/// "eisenstat_walker_gamma", "eisenstat_walker_max_forcing" (the names scenes use).
const OptionSchema<InnerStoppingOptions>& InnerStoppingSchema();

class InnerStopping {
 public:
  virtual ~InnerStopping() = default;
  /// A new nonlinear solve (e.g. a time step) begins.
  virtual void Begin() = 0;
  /// The criteria of the solve of outer iteration `outer_iteration` (0, 1, ... in order) whose
  /// right-hand side has norm `rhs_norm`.
  virtual StoppingCriteria Next(int outer_iteration, double rhs_norm) = 0;
  virtual std::string Name() const = 0;
};

class PerSystemStopping final : public InnerStopping {
 public:
  PerSystemStopping(double relative_tolerance, int max_num_iterations)
      : relative_tolerance_(relative_tolerance), max_num_iterations_(max_num_iterations) {}
  void Begin() override {}
  StoppingCriteria Next(int outer_iteration, double rhs_norm) override;
  std::string Name() const override { return "per_system"; }

 private:
  double relative_tolerance_;
  int max_num_iterations_;
};

class PerStepStopping final : public InnerStopping {
 public:
  PerStepStopping(double relative_tolerance, int max_num_iterations)
      : relative_tolerance_(relative_tolerance), max_num_iterations_(max_num_iterations) {}
  void Begin() override { first_rhs_norm_ = -1; }
  StoppingCriteria Next(int outer_iteration, double rhs_norm) override;
  std::string Name() const override { return "per_step"; }

 private:
  double relative_tolerance_;
  int max_num_iterations_;
  double first_rhs_norm_ = -1;
};

class EisenstatWalkerStopping final : public InnerStopping {
 public:
  EisenstatWalkerStopping(double relative_tolerance, int max_num_iterations, double gamma,
                          double max_forcing)
      : relative_tolerance_(relative_tolerance),
        max_num_iterations_(max_num_iterations),
        gamma_(gamma),
        max_forcing_(max_forcing) {}
  void Begin() override;
  StoppingCriteria Next(int outer_iteration, double rhs_norm) override;
  std::string Name() const override { return "eisenstat_walker"; }
  /// eta of the last Next.
  double last_forcing() const { return previous_forcing_; }

 private:
  double relative_tolerance_;
  int max_num_iterations_;
  double gamma_;
  double max_forcing_;
  double first_rhs_norm_ = -1;
  double previous_rhs_norm_ = -1;
  double previous_forcing_ = 0;
};

/// The policy of `options`; nullptr with *error naming the field for invalid options.
std::unique_ptr<InnerStopping> CreateInnerStopping(const InnerStoppingOptions& options,
                                                   std::string* error);

}  // namespace warmstart
