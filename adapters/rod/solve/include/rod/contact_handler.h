// Where contacts slot into the XPBD step (the paper's Algorithm 1, lines 6 and 13): an interface,
// so that the step knows no contact geometry and a scene without contacts has no contact object.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "rod/rod_model.h"
#include "rod/rod_state.h"

namespace rod {

/// One row of the coupled contact projection, evaluated at an iterate: a ground row acts on one
/// segment (the other side is the world), a rod-rod row on two. A normal row is unilateral,
/// C(p) >= 0 with lambda >= 0. Each is followed by two friction rows of the same contact point:
/// the relative tangential displacement of the contact's material points since the start of
/// the step along one tangent (C = 0 while the contact sticks).
struct CoupledContactRow {
  int segment = 0;
  int segment_b = -1;        ///< The second segment of a rod-rod row; -1 for the ground.
  std::uint8_t feature = 0;  ///< Which row of the contact (ground: 3 x end + 0 normal, 1, 2).
  bool tangent = false;      ///< A friction row (false: a normal row).
  int normal_row = -1;       ///< The index of the contact's normal row (its own for one).
  double friction = 0;       ///< mu of the contact (0: its friction rows are never used).
  /// C, m: the ground gap n . (x + R p) - height - r, or the signed axis distance of a rod pair
  /// minus r_a + r_b; friction rows: the tangential displacement along `direction`.
  double value = 0;
  /// The world direction of the row's impulse on segment (a): the normal n (from b to a for a
  /// rod pair) or a tangent.
  Vector3 direction = Vector3::Zero();
  /// dC/d(dx, dphi) in the segment's generalised coordinates (dphi a world rotation vector):
  /// [d^T, (rho x d)^T] with rho = R p the contact point's arm and d = direction.
  Vector6 jacobian = Vector6::Zero();
  /// The same for segment_b (rod-rod rows): [-d^T, -(rho_b x d)^T].
  Vector6 jacobian_b = Vector6::Zero();
  /// The accumulated lambda of this step along `direction`, kg m (normal rows: >= 0).
  double multiplier = 0;
  double scale = 1;  ///< 1 / segment length (1/m): C times it is the scaled violation.
  /// Normal rows, m: the deepest the row may rest while it pushes. Its regularised equation
  /// (LinearizedProjection) leaves it eps w lambda deep by design; past this depth that is no
  /// longer a solution (a pinched crossing's balanced impulses reached 1.8 r), and the row's
  /// residual counts the excess. RodContactHandler sets kMaxRestingDepthPerRadius times the
  /// (smaller) radius.
  double depth_limit = std::numeric_limits<double>::infinity();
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
  /// After a projection that converged: the deepest penetration at `state`, in Violation's units,
  /// of contacts the projection did not resolve: contacts that were not among this step's
  /// candidates (their rows were never projected: the iterate moved far from the sweep to the
  /// prediction that the candidates came from), or that it left on the wrong side.
  /// Above the constraint tolerance the simulator reports the (sub)step unconverged, so that a
  /// split step (SimulatorOptions::max_substeps) runs again with shorter sweeps. Default: 0.
  virtual double MissedContactViolation(const RodModel& model, const RodState& state) {
    (void)model, (void)state;
    return 0.0;
  }
  /// After the velocity update of the same step (e.g. restitution, which changes v and w only).
  /// `old_state` is the state at the start of the step. Default: nothing.
  virtual void AfterVelocityUpdate(const RodModel& model, const RodState& old_state,
                                   double time_step_in_seconds, RodState* state) {
    (void)model, (void)old_state, (void)time_step_in_seconds, (void)state;
  }
  /// The coupled projection (solver.contact_projection "coupled"). SetCoupledContacts(true) asks
  /// the handler to hand its contact rows (ground and rod-rod, normal and friction) to the
  /// projection system instead of projecting them itself; false if it cannot (the default), and
  /// then nothing changes. While coupled, Violation measures the normal rows by their
  /// complementarity residual.
  virtual bool SetCoupledContacts(bool coupled) { return !coupled; }
  /// Every row of this step's candidates at `state`: per contact point its normal row and its
  /// two friction rows (row i keeps its index for the whole step; candidates may be added, never
  /// removed, and added rows come last). A normal row that cannot be evaluated at `state` (no
  /// direction to push along) has value +inf. Coupled only.
  virtual void EvaluateCoupledRows(const RodModel& model, const RodState& state,
                                   std::vector<CoupledContactRow>* rows) const {
    (void)model, (void)state;
    rows->clear();
  }
  /// Adds `delta` (kg m) to the accumulated lambda of row `row` of EvaluateCoupledRows, which
  /// evaluated it as `evaluated` (a friction row's impulse acts along evaluated.direction).
  virtual void AddToCoupledMultiplier(int row, const CoupledContactRow& evaluated, double delta) {
    (void)row, (void)evaluated, (void)delta;
  }
  /// The coupled projection's saved iterates: remember the accumulated multipliers of every
  /// candidate in `slot` (0: the line search's, a rejected trial's AddToCoupledMultiplier calls
  /// undone; 1: the best iterate of the step; 2: the cold start of a warm-started step; 3: the
  /// end of a first run that is run again), and return to them.
  static constexpr int kNumMultiplierSlots = 4;
  virtual void SaveCoupledMultipliers(int slot) { (void)slot; }
  virtual void RestoreCoupledMultipliers(int slot) { (void)slot; }
  /// Coupled, at the start of a step's projection (solver.multiplier_warm_start): sets the
  /// accumulated multipliers of this step's candidates to the values the same contacts had at the
  /// end of the previous step (a contact keyed by what it touches, so that candidates that appear,
  /// vanish or reorder between steps keep their own values), adds to (*impulses)[s] the
  /// generalised impulse those contacts applied to segment s over the previous step (the sum of
  /// J^T dlambda of its corrections), and returns the number of contacts matched. The caller moves the state by M^-1 times the
  /// impulses and may undo it with RestoreCoupledMultipliers. Default: nothing matched.
  virtual int RecallCoupledMultipliers(std::vector<Vector6>* impulses) {
    (void)impulses;
    return 0;
  }
  /// Split steps (SimulatorOptions::max_substeps): SaveStepStart, called at the start of a step
  /// that may be split, remembers what the handler carries from one step into the next (the
  /// coupled contacts' multipliers that RecallCoupledMultipliers starts from);
  /// RestoreStepStart returns to it before an attempt runs again, so that no attempt starts from
  /// an abandoned attempt's contacts. Default: nothing (a handler that carries nothing).
  virtual void SaveStepStart() {}
  virtual void RestoreStepStart() {}
  /// The effect names the simulator summary lists for this handler.
  virtual std::vector<std::string> EffectNames() const { return {"contacts"}; }
};

}  // namespace rod
