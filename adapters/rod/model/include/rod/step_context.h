// What a step hands to the parts that need the state behind a system (a learned warm start
// encodes the rod's current iterate): the model, the iterate, the state at the start of the step,
// the outer iteration and the time step. Carried by the ProjectionSystem being solved.
#pragma once

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

struct RodStepContext {
  const RodModel* model = nullptr;
  const RodState* state = nullptr;  ///< The current iterate p_j, lambda_j (not yet corrected).
  const RodState* previous_state = nullptr;  ///< The state at the start of the step.
  int outer_iteration = 0;
  double time_step_in_seconds = 0;
};

}  // namespace rod
