// Rod contacts as a rod::ContactHandler: candidates against a ground plane and between rod
// segments (Algorithm 1, line 6), and their position-level projection with Coulomb friction inside
// the solver iterations (line 13), plus an optional restitution pass after the velocity update.
// A scene without "ground" and "rod_contacts" has no handler at all, hence no collision work.
//
// Design note.
//   Candidates (GenerateCandidates(p, p*), once per step). Ground: every free segment whose swept
//   capsule (the convex hull of its axis end points at p and p*, inflated by r) comes within
//   ground.thickness_margin of the plane; the minimum over the four end points decides, which is
//   exact for a half-space. Rods: the hierarchical spatial hash (spatial_hash.h) over the swept
//   capsule boxes inflated by r + rod_contacts.thickness_margin / 2, which drops neighbours of one
//   rod and pairs of fixed segments; pairs of one rod that already overlap in the rest pose
//   (segments shorter than their diameter) are dropped as well, since they touch by construction.
//   The old state's poses are kept for friction and for the separation side below.
//   Projection (Project, after every outer iteration): rod_contacts.num_sweeps Gauss-Seidel
//   sweeps (1 with the ground only), each (a) closing the zero-stretch rows of the joints next to
//   segments in contact, (b) the rod pairs in candidate order, (c) the ground, last, so that it
//   holds at the end. Each contact is a point constraint on the segment axes, corrected with the
//   generalised inverse masses w = 1/m + (rho x n)^T I_world^-1 (rho x n) of the bodies involved
//   (zero for fixed segments), x += dlambda n / m, q <- normalize(q + 1/2 (0, I^-1 (rho x n)
//   dlambda) q). Ground: C_k = n . e_k - height - r >= 0 at both axis end points e_k of a segment,
//   solved together as one 2x2 complementarity problem per segment (one after the other they set
//   up a see-saw that converges at rate 1/2 and leaves spurious spin; the complementarity form
//   lets a push at one end lift or sink the other). Rods: the closest points of the two axes,
//   C = d - (r_a + r_b) >= 0. Segments that (a) or (b) move and that were no ground candidate
//   are tested against the ground again and added when near.
//   Why (a): the contact pass moves the segments in contact only; a soft rod folding around
//   another one then opens its joints between outer iterations (up to 0.2 m in the paper's
//   rod-on-rod scene at 4 outer iterations) and the other rod slips through the opening. Point
//   constraints x_a + R_a c_a = x_b + R_b c_b (3x3 generalised inverse mass) on those joints keep
//   the rod closed inside the contact pass; bend-twist rows and the multipliers stay with the rod
//   solver (the stretch rows are inextensible, compliance about 0).
//   No tunnelling: the broad phase is swept, and each rod pair gets its normal and side from
//   continuous collision detection. Normal: at GenerateCandidates, the direction between the
//   closest points at the pair's time of impact on the straight sweep from the old poses to the
//   prediction (SegmentTimeOfImpact, conservative advancement to r_a + r_b; the start of the step
//   for pairs already touching, n_old), kept for the whole step: the pair is a half-space
//   (p_a - p_b) . n >= r_a + r_b at its current closest points, so its direction no longer turns
//   with the iterate and a pair that went through is pushed back. Side: each time a pair is
//   projected, the straight sweep of its closed axes (ends at the middles of their joints) from
//   the start of the step to the current iterate is tested for the axes passing through each
//   other (SegmentAxesCrossingTime, exact); a pair that crossed an odd number of times is pushed
//   back along the common normal at the crossing, towards the side it started on. Closed axes
//   so that a rod slipping through a joint the solver left open counts as crossing. Pairs with
//   no direction at all (axes touching, no history) fall back to the current closest points.
//   The ground is a half-space and cannot be tunnelled. The limit is the solver, not the
//   detection: in a sustained contact of thin soft rods the alternation of rod and contact
//   projections does not converge within the default 25 outer iterations, the contact pass
//   leaves the joints next to the contact open by up to the rod's diameter, and the other rod
//   slips through the open joint (docs/contacts.md, "Fast impacts"); more contact sweeps, more
//   outer iterations or smaller steps fix it.
//   Friction (Macklin et al. 2014, "Unified particle physics", at position level): u_t is the
//   tangential displacement of the contact point (a material point of each axis) since the start of
//   the step, relative between the bodies. The tangential impulse that removes u_t is accumulated
//   over the outer iterations and kept inside the Coulomb cone of the accumulated normal impulse,
//   |lambda_t| <= mu lambda_n: inside it the contact sticks (u_t removed fully), otherwise the
//   impulse is clamped to the cone (dynamic friction; one mu for static and dynamic). This is
//   Macklin's rule "remove u_t fully when |u_t| < mu d, otherwise by min(mu d / |u_t|, 1)" written
//   with multipliers; both are the same when the normal and tangential rows have the same
//   generalised inverse mass (a segment translating on its two end points, or particles). Friction
//   acts at the axis points, not on the capsule surface: no rolling torque.
//   Restitution: the position-level projection is perfectly inelastic (the normal velocity
//   (x - x_old) / h of a resolved contact is about 0). ApplyRestitution, called after the
//   velocity update, sets the normal velocity of active ground contacts to -e v_n(start of step)
//   when they approached faster than 2 |g| h (slower contacts are resting ones: no bounce, no
//   jitter). Rod-rod contacts are inelastic (scenes have no restitution key for them).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rod/contact_geometry.h"
#include "rod/rod_model.h"
#include "rod/contact_handler.h"
#include "rod/rod_state.h"
#include "rod/spatial_hash.h"
#include "warmstart/option_schema.h"
#include "warmstart/unknown_layout.h"

namespace rod {

/// The scene key "ground": the half-space normal . x >= height.
struct GroundOptions {
  double height = 0.0;                   ///< m, the plane is normal . x = height.
  Vector3 normal = Vector3::UnitY();     ///< Unit (|normal| within 1e-3 of 1); normalised.
  double friction = 0.0;                 ///< mu >= 0, static and dynamic.
  double restitution = 0.0;              ///< e in [0, 1]; used by ApplyRestitution only.
  /// m, >= 0: a segment is a candidate when its swept capsule comes this close to the plane. 0 is
  /// enough for the prediction; raise it if the rod solve moves segments far after it.
  double thickness_margin = 0.0;
  /// False with `error` naming the field (ground.normal, ...) and its allowed range.
  bool IsValid(std::string* error) const;
};

/// The scene key "rod_contacts": contacts between segments (of different rods and of one rod).
struct RodContactOptions {
  double friction = 0.0;  ///< mu >= 0, static and dynamic.
  /// m, >= 0: two segments are candidates when their swept capsules come this close.
  double thickness_margin = 0.0;
  /// Gauss-Seidel sweeps over all contacts per Project call, in [1, 100] (scene key "sweeps").
  /// Pairs sharing segments (a rod crossing a rod at a joint gives four) need more than one:
  /// in the rod-on-rod scene one sweep left 32% of the contact depth, 2 sweeps 3%, 4 sweeps 0.4%.
  int num_sweeps = 4;
  bool IsValid(std::string* error) const;
};

/// The keys of the scene object "ground" (height m, normal, friction, restitution,
/// thickness_margin m).
const warmstart::OptionSchema<GroundOptions>& GroundSchema();
/// The keys of the scene object "rod_contacts" (friction, thickness_margin m, sweeps).
const warmstart::OptionSchema<RodContactOptions>& RodContactSchema();

/// Counters and timings, readable at any time. "Last step" values are reset by
/// GenerateCandidates; totals accumulate until ResetStatistics.
struct ContactStatistics {
  int num_ground_candidates = 0;       ///< Last step: segments tested against the ground.
  int num_rod_candidates = 0;          ///< Last step: segment pairs from the broad phase.
  int num_active_ground_contacts = 0;  ///< Last step: axis end points pushed by the ground.
  int num_active_rod_contacts = 0;     ///< Last step: segment pairs pushed apart.
  int num_projections = 0;             ///< Last step: Project calls.
  double detection_seconds = 0;        ///< Last step: GenerateCandidates.
  double projection_seconds = 0;       ///< Last step: all Project calls.
  double restitution_seconds = 0;      ///< Last step: ApplyRestitution.
  std::int64_t num_steps = 0;          ///< GenerateCandidates calls.
  /// Coupled: contacts that pushed at the end of the previous step (rod pairs and ground end
  /// points), how many of them also pushed at the end of the step before (the same contact by
  /// key), and how many of this step's candidates started from a previous value
  /// (RecallCoupledMultipliers).
  int num_final_contacts = 0, num_persistent_contacts = 0, num_recalled_contacts = 0;
  std::int64_t total_final_contacts = 0, total_persistent_contacts = 0;
  std::int64_t total_recalled_contacts = 0;
  std::int64_t total_ground_candidates = 0, total_rod_candidates = 0;
  std::int64_t total_active_ground_contacts = 0, total_active_rod_contacts = 0;
  double total_detection_seconds = 0, total_projection_seconds = 0;
  double total_restitution_seconds = 0;
};

class RodContactHandler : public ContactHandler {
 public:
  /// Checks the options; nullptr with `error` naming the field if one is invalid or if neither
  /// is given (a scene without contact keys should install no handler).
  static std::unique_ptr<RodContactHandler> Create(const std::optional<GroundOptions>& ground,
                                                   const std::optional<RodContactOptions>& rods,
                                                   std::string* error);

  /// Line 6. Sizes of the states must match the model (otherwise no candidates, nothing later).
  void GenerateCandidates(const RodModel& model, const RodState& old_state,
                          const RodState& predicted_state) override;
  /// Line 13: one Gauss-Seidel pass over the candidates of the current step. Changes x and q of
  /// free segments only, and only of contacts that are violated (or sticking with friction): a
  /// step without contact leaves the state bit-identical.
  void Project(const RodModel& model, double time_step_in_seconds, RodState* state) override;
  /// The deepest penetration among the candidates of this step at `state`, divided by the length
  /// of the (shorter) segment in contact, so that it compares with the strain-scaled joint
  /// violation; 0 when nothing penetrates.
  double Violation(const RodModel& model, const RodState& state) const override;
  /// Segments below the ground that were not ground candidates, pairs of segments that overlap
  /// at `state` and were not candidate pairs (same-rod pairs touching at rest excepted, as for
  /// candidates), and candidate pairs of two rods whose segment axes met on the straight sweep
  /// from the start of the step to `state` (one passed through the other: depth r_a + r_b plus
  /// their distance): the deepest penetration over the shorter segment's length. One broad phase
  /// over the boxes at `state` (no sweep, no margin) and one crossing test per candidate pair
  /// whose swept axes' boxes meet.
  double MissedContactViolation(const RodModel& model, const RodState& state) override;
  /// After the velocity update of the same step: restitution of the active ground contacts (see
  /// the design note); changes v and w only. Does nothing when ground restitution is 0.
  void ApplyRestitution(const RodModel& model, const RodState& old_state,
                        double time_step_in_seconds, RodState* state);
  /// The simulator's hook after the velocity update: ApplyRestitution.
  void AfterVelocityUpdate(const RodModel& model, const RodState& old_state,
                           double time_step_in_seconds, RodState* state) override {
    ApplyRestitution(model, old_state, time_step_in_seconds, state);
  }

  /// Coupled contacts (solver.contact_projection "coupled"): the contact rows go to the
  /// projection system, three per contact point (normal, then two friction rows along the slip
  /// and across it): rod pairs first (rows 3p..3p+2: candidate pair p, between the closest axis
  /// points), then both ends of every ground candidate (rows 3P + 6i + 3k..: candidate i, end k;
  /// ground candidates added during the step come last). Project only adds the segments that
  /// came near the ground as candidates and runs a last ground normal pass (a no-op at a
  /// converged iterate). Violation measures a normal row by |C| while its lambda > 0 and by
  /// max(0, -C) otherwise. Always supported (true).
  bool SetCoupledContacts(bool coupled) override;
  void EvaluateCoupledRows(const RodModel& model, const RodState& state,
                           std::vector<CoupledContactRow>* rows) const override;
  void AddToCoupledMultiplier(int row, const CoupledContactRow& evaluated, double delta) override;
  /// `slot` in [0, kNumMultiplierSlots).
  void SaveCoupledMultipliers(int slot) override;
  void RestoreCoupledMultipliers(int slot) override;
  /// The previous step's contacts that pushed, by key: a rod pair by its two segments, a ground
  /// end point by its segment and end (a warmstart::UnknownLayout, carried by
  /// warmstart::LayoutMap): lambda_n, the world friction impulse, and the generalised impulse
  /// its rows applied to each segment over that step (sum J^T dlambda).
  int RecallCoupledMultipliers(std::vector<Vector6>* impulses) override;
  /// Coupled: the contacts of the step that ended (the candidates and their multipliers and
  /// applied impulses, which the next GenerateCandidates keeps as the previous ones) and the
  /// previous contacts themselves. Alternating: nothing (its impulses are per step).
  void SaveStepStart() override;
  void RestoreStepStart() override;
  bool coupled() const { return coupled_; }

  /// "ground_contacts" and/or "rod_contacts".
  std::vector<std::string> EffectNames() const override;
  const ContactStatistics& statistics() const { return statistics_; }
  void ResetStatistics() { statistics_ = ContactStatistics(); }
  const std::optional<GroundOptions>& ground() const { return ground_; }
  const std::optional<RodContactOptions>& rod_contacts() const { return rod_contacts_; }
  /// Of the current step: the ground candidate segments and the rod candidate pairs.
  std::vector<int> GroundCandidates() const;
  std::vector<CandidatePair> RodCandidates() const;
  /// Of the current step: the contacts that pushed (accumulated normal impulse > 0), as segment
  /// pairs (a, b) for rod-rod contacts and (segment, -1) for the ground, in candidate order.
  std::vector<std::pair<int, int>> ActiveContacts() const;

 private:
  RodContactHandler(const std::optional<GroundOptions>& ground,
                    const std::optional<RodContactOptions>& rods);
  struct GroundContact {
    int segment = 0;
    double normal_impulse[2] = {0, 0};  // accumulated over the step, kg m
    Vector3 tangent_impulse[2] = {Vector3::Zero(), Vector3::Zero()};  // kg m
    // Coupled: the generalised impulse sum J^T dlambda its rows applied to the segment over the
    // step (with each correction's own J), for the next step's warm start.
    Vector6 applied_impulse[2] = {Vector6::Zero(), Vector6::Zero()};
  };
  struct RodPairContact {
    int a = 0;
    int b = 0;
    Vector3 old_normal = Vector3::Zero();  // from b to a at the start of the step; 0 if unknown
    // From b to a at the time of impact on the sweep to the prediction (old_normal if the pair
    // touches at the start or never on that sweep); 0 if unknown.
    Vector3 normal = Vector3::Zero();
    double normal_impulse = 0;             // kg m
    Vector3 tangent_impulse = Vector3::Zero();  // on a, kg m
    // Coupled: sum J^T dlambda applied to a and to b over the step (as GroundContact's).
    Vector6 applied_impulse_a = Vector6::Zero(), applied_impulse_b = Vector6::Zero();
  };
  void ProjectGround(const RodModel& model, RodState* state);
  // The parts of ProjectGround for one candidate: the 2x2 normal complementarity and the
  // friction rows (alternating only).
  void ProjectGroundNormal(const RodModel& model, GroundContact* contact, RodState* state) const;
  void ProjectGroundFriction(const RodModel& model, GroundContact* contact,
                             RodState* state) const;
  void ProjectRodPairs(const RodModel& model, RodState* state);
  void ProjectContactJoints(const RodModel& model, RodState* state);
  // The closest axis points of a candidate pair at `state`, the normal from b to a and the
  // pair's separation along it (negative once the axes passed through each other). If the closed
  // axes (CloseAxis) passed through each other since the start of the step (an odd number of
  // crossings on the straight sweep from the old poses to `state`, SegmentAxesCrossingTime) the
  // normal is the common normal at the crossing, towards the side the pair started on; otherwise
  // the normal of its time of impact (contact.normal). False when no direction is known
  // (touching axes without history).
  bool PairSeparation(const RodModel& model, const RodState& state,
                      const RodPairContact& contact, SegmentClosestPoints* closest,
                      Vector3* normal, double* signed_distance) const;
  // Moves the axis end points `start`, `end` of `segment` (at `positions`, `orientations`) to the
  // middles of its joints, i.e. halfway to the neighbour's joint point (unchanged at a free end).
  // Consecutive closed axes share their end points, so a rod's closed axes form a chain without
  // gaps even where the solver left a joint open: the other rod cannot slip through the opening
  // without crossing one of them.
  void CloseAxis(const RodModel& model, const std::vector<Vector3>& positions,
                 const std::vector<Quaternion>& orientations, int segment, Vector3* start,
                 Vector3* end) const;
  void AddGroundCandidateIfNear(const RodModel& model, const RodState& state, int segment);
  // Coupled: keeps the contacts of the step that ended (those that pushed) as the previous ones,
  // and counts those that pushed in the step before as well (ContactStatistics).
  void KeepFinalContacts();

  std::optional<GroundOptions> ground_;
  std::optional<RodContactOptions> rod_contacts_;
  Vector3 ground_normal_ = Vector3::UnitY();
  std::vector<GroundContact> ground_contacts_;
  std::vector<RodPairContact> rod_pairs_;
  // SaveCoupledMultipliers' copies per slot (with the candidates: a contact pass between save
  // and restore can add ground candidates).
  std::vector<GroundContact> saved_ground_contacts_[kNumMultiplierSlots];
  std::vector<RodPairContact> saved_rod_pairs_[kNumMultiplierSlots];
  // KeepFinalContacts: the previous step's pushing contacts and their multipliers.
  warmstart::UnknownLayout previous_contacts_, final_contacts_, candidate_contacts_;
  warmstart::Vector previous_values_, final_values_, recalled_values_;
  bool has_previous_contacts_ = false;
  // SaveStepStart's copies (coupled only).
  struct StepStart {
    std::vector<GroundContact> ground_contacts;
    std::vector<RodPairContact> rod_pairs;
    warmstart::UnknownLayout previous_contacts;
    warmstart::Vector previous_values;
    bool has_previous_contacts = false;
  };
  StepStart step_start_;
  warmstart::LayoutMap contact_map_;
  std::vector<Vector3> old_positions_;
  std::vector<Quaternion> old_orientations_;
  // Per segment: its rod's joint at its start (where it is joint.b) and at its end (joint.a),
  // or -1 (junctions are not in it).
  std::vector<int> joint_at_start_, joint_at_end_;
  // Per segment: its closed axis (CloseAxis) at the start of the step.
  std::vector<Vector3> old_closed_starts_, old_closed_ends_;
  std::vector<std::uint8_t> contact_segment_flags_;
  std::vector<std::uint8_t> ground_candidate_flags_;
  bool valid_step_ = false;  // GenerateCandidates saw consistent sizes
  bool coupled_ = false;  // SetCoupledContacts
  BroadPhaseInput broad_phase_input_;
  std::vector<CandidatePair> pairs_;
  std::vector<std::array<Vector3, 2>> missed_end_points_;  // MissedContactViolation's, per segment
  BroadPhaseInput missed_input_;             // MissedContactViolation's boxes at the iterate
  std::vector<CandidatePair> missed_pairs_;  // and the pairs they give
  SpatialHash spatial_hash_;
  ContactStatistics statistics_;
};

}  // namespace rod
