// The stage times of a step (see stepper.h).
#include "rod/stepper.h"

#include <algorithm>

namespace rod {

double StageSeconds::Total() const {
  return predict + detect + assemble + guess + solve + contact_projection + velocity +
         post_stabilize + measure;
}

void StageSeconds::Add(const StageSeconds& other) {
  predict += other.predict;
  detect += other.detect;
  assemble += other.assemble;
  guess += other.guess;
  solve += other.solve;
  contact_projection += other.contact_projection;
  velocity += other.velocity;
  post_stabilize += other.post_stabilize;
  measure += other.measure;
}

void AddAbandonedAttempt(const StepSummary& abandoned, StepSummary* spent) {
  StepSummary counts = abandoned;
  counts.violations.clear();
  counts.rhs_norms.clear();
  counts.inner_iterations_per_outer.clear();
  counts.violation = 0;
  counts.converged = true;  // leaves spent->converged as it is
  AddSubstep(counts, spent);
  ++spent->num_abandoned_attempts;
}

void AddSubstep(const StepSummary& substep, StepSummary* step) {
  auto append = [](const auto& from, auto* to) { to->insert(to->end(), from.begin(), from.end()); };
  step->num_outer_iterations += substep.num_outer_iterations;
  step->num_inner_iterations += substep.num_inner_iterations;
  append(substep.inner_iterations_per_outer, &step->inner_iterations_per_outer);
  append(substep.rhs_norms, &step->rhs_norms);
  step->num_failed_solves += substep.num_failed_solves;
  step->num_unconverged_solves += substep.num_unconverged_solves;
  step->num_failed_local_solves += substep.num_failed_local_solves;
  append(substep.violations, &step->violations);
  step->violation = std::max(step->violation, substep.violation);
  step->converged = step->converged && substep.converged;
  step->num_line_search_halvings += substep.num_line_search_halvings;
  step->num_failed_line_searches += substep.num_failed_line_searches;
  step->num_limited_corrections += substep.num_limited_corrections;
  step->num_best_iterate_endings += substep.num_best_iterate_endings;
  step->num_multiplier_warm_starts += substep.num_multiplier_warm_starts;
  step->num_rejected_multiplier_warm_starts += substep.num_rejected_multiplier_warm_starts;
  step->num_multiplier_warm_start_retries += substep.num_multiplier_warm_start_retries;
  step->num_missed_contact_endings += substep.num_missed_contact_endings;
  step->num_contact_space_solves += substep.num_contact_space_solves;
  step->num_contact_space_sweeps += substep.num_contact_space_sweeps;
  step->num_unconverged_contact_space_solves += substep.num_unconverged_contact_space_solves;
  step->contact_space_forming_seconds += substep.contact_space_forming_seconds;
  step->contact_space_sweep_seconds += substep.contact_space_sweep_seconds;
  step->num_stalled_projections += substep.num_stalled_projections;
  step->seconds.Add(substep.seconds);
}

}  // namespace rod
