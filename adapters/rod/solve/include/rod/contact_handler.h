// Where contacts slot into the XPBD step (the paper's Algorithm 1, lines 6 and 13): an interface,
// so that the step knows no contact geometry and a scene without contacts has no contact object.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

/// One unilateral ground-contact row of the coupled projection, C(p) >= 0 on one segment (the
/// other side is the world), evaluated at an iterate.
struct CoupledContactRow {
  int segment = 0;
  std::uint8_t feature = 0;  ///< Which point of the segment (for a ground contact: end 0 or 1).
  double value = 0;          ///< C, m: the gap n . (x + R p) - height - r.
  /// dC/d(dx, dphi) in the segment's generalised coordinates (dphi a world rotation vector):
  /// [n^T, (rho x n)^T] with rho = R p.
  Vector6 jacobian = Vector6::Zero();
  double multiplier = 0;  ///< The accumulated normal lambda of this step, kg m (>= 0).
  double scale = 1;       ///< 1 / segment length (1/m): C times it is the scaled violation.
};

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
  /// The coupled projection (solver.contact_projection "coupled"). SetCoupledGround(true) asks
  /// the handler to hand its ground normal rows to the projection system instead of projecting
  /// them itself; false if it cannot (the default), and then nothing changes. While coupled:
  /// Project runs what stays a pass (friction with the accumulated normal lambda as cone, other
  /// contacts); Violation measures the ground rows by their complementarity residual.
  virtual bool SetCoupledGround(bool coupled) { return !coupled; }
  /// Every ground row of this step's candidates at `state` (row i keeps its index for the whole
  /// step; candidates may be added, never removed). Coupled only.
  virtual void EvaluateCoupledRows(const RodModel& model, const RodState& state,
                                   std::vector<CoupledContactRow>* rows) const {
    (void)model, (void)state;
    rows->clear();
  }
  /// Adds `delta` (kg m) to the accumulated lambda of row `row` of EvaluateCoupledRows.
  virtual void AddToCoupledMultiplier(int row, double delta) { (void)row, (void)delta; }
  /// The effect names the simulator summary lists for this handler.
  virtual std::vector<std::string> EffectNames() const { return {"contacts"}; }
};

}  // namespace rod
