// Where contacts slot into the XPBD step (the paper's Algorithm 1, lines 6 and 13): an interface,
// so that the step knows no contact geometry and a scene without contacts has no contact object.
#pragma once

#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

class ContactHandler {
 public:
  virtual ~ContactHandler() = default;
  /// Line 6: collision candidates from the old and the predicted state.
  virtual void GenerateCandidates(const RodModel& model, const RodState& old_state,
                                  const RodState& predicted_state) = 0;
  /// Line 13: projects the contact constraints on the current iterate.
  virtual void Project(const RodModel& model, double time_step_in_seconds, RodState* state) = 0;
  /// How far `state` violates the contact constraints, in the units of the scaled joint
  /// violation (dimensionless: a depth over a segment length). The projection keeps iterating
  /// while this is above its constraint tolerance. Default: 0 (the handler reports nothing and
  /// the projection stops on the joints alone).
  virtual double Violation(const RodModel& model, const RodState& state) const {
    (void)model, (void)state;
    return 0.0;
  }
  /// After the velocity update of the same step (e.g. restitution, which changes v and w only).
  /// `old_state` is the state at the start of the step. Default: nothing.
  virtual void AfterVelocityUpdate(const RodModel& model, const RodState& old_state,
                                   double time_step_in_seconds, RodState* state) {
    (void)model, (void)old_state, (void)time_step_in_seconds, (void)state;
  }
  /// The effect names the simulator summary lists for this handler.
  virtual std::vector<std::string> EffectNames() const { return {"contacts"}; }
};

}  // namespace rod
