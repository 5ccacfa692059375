// The rod contact handler: ground and rod-rod candidates, their position-level projection with
// Coulomb friction, and ground restitution (rod_contacts.h has the design note).
#include "rod/rod_contacts.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "rod/projection_system.h"
#include "rod/rod_kernels.h"

namespace rod {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// |normal| may differ from 1 by this much in options: scene files carry rounded decimals (an
// inclined normal written with 3 digits, [-0.342, 0.940, 0], has |n| = 1.0003). It is normalised.
constexpr double kNormalTolerance = 1e-3;
// Distances (m) and direction lengths below this are treated as zero: no normal can be taken.
constexpr double kTinyDistance = 1e-12;
// Coupled rod pairs: the current closest-point normal is used while it stays within about 45
// degrees of the pair's normal of the step (PairSeparation).
constexpr double kSameSideCosine = 0.7;
// A 2x2 system of two point rows is treated as singular when det <= this * (trace)^2, i.e. when
// the two rows are dependent to about 1e-10 (a segment standing on its axis, zero length).
constexpr double kSingularRatio = 1e-10;
// Upper bound of RodContactOptions::num_sweeps (a guard against typos such as 1e6).
constexpr int kMaxNumSweeps = 100;
// Relative tolerance on r_a + r_b of "touching at rest" for segments of one rod.
constexpr double kRestTouchingTolerance = 1e-9;
// Friction acts on a contact of this step while its gap is below this fraction of the radius
// (the normal pass leaves resolved contacts at a gap of about 0; a contact lifted off by more
// than this is no longer touching).
constexpr double kFrictionGapFraction = 1e-2;
// Coupled normal rows: the deepest a pushing contact may rest, over the (smaller) radius
// (CoupledContactRow::depth_limit). The bound on penetration at the peak of an impact;
// resting contacts are eps w lambda deep, 1e-5 r and less in the shipped scenes.
constexpr double kMaxRestingDepthPerRadius = 0.1;

// Everything a point constraint needs of one segment at the current iterate.
struct Body {
  Vector3 x;
  Matrix3 rotation;
  Matrix3 inverse_inertia;  // world frame, 1/(kg m^2)
  double inverse_mass = 0;
  bool movable = false;
};

Body MakeBody(const Segment& segment, const Vector3& x, const Quaternion& q) {
  Body body;
  body.x = x;
  body.rotation = q.toRotationMatrix();
  body.inverse_inertia =
      body.rotation * segment.inverse_inertia.asDiagonal() * body.rotation.transpose();
  body.inverse_mass = segment.inverse_mass;
  body.movable = !segment.fixed && (segment.inverse_mass > 0 || segment.inverse_inertia.any());
  return body;
}

// w = (1/m) |dir|^2 + (rho x dir)^T I^-1 (rho x dir): the generalised inverse mass of a point
// constraint along dir acting at arm rho.
double InverseMassAlong(const Body& body, const Vector3& rho, const Vector3& direction) {
  if (!body.movable) return 0.0;
  const Vector3 arm = rho.cross(direction);
  return body.inverse_mass * direction.squaredNorm() + arm.dot(body.inverse_inertia * arm);
}

// The coupling of two rows on one body: (1/m) d_1 . d_2 + (rho_1 x d_1)^T I^-1 (rho_2 x d_2).
double Coupling(const Body& body, const Vector3& rho_1, const Vector3& direction_1,
                const Vector3& rho_2, const Vector3& direction_2) {
  return body.inverse_mass * direction_1.dot(direction_2) +
         rho_1.cross(direction_1).dot(body.inverse_inertia * rho_2.cross(direction_2));
}

// Applies the impulse (kg m) at arm rho: x += impulse / m, q <- normalize(q + 1/2 (0, dphi) q)
// with dphi = I^-1 (rho x impulse).
void ApplyImpulse(const Body& body, const Vector3& linear, const Vector3& angular, Vector3* x,
                  Quaternion* q) {
  if (!body.movable) return;
  *x += body.inverse_mass * linear;
  ApplyRotation(body.inverse_inertia * angular, q);
}

// Solves the rows of one body, A lambda = rhs with A = [[a00, a01], [a01, a11]], for the rows
// whose `use` flag is set. Dependent rows (a singular A: both ends of a segment seen along the
// same direction, e.g. slip along its axis) get the minimum-norm solution A^+ rhs, which shares
// the work between the two rows instead of loading one of them.
void SolveTwoRows(double a00, double a01, double a11, const double rhs[2], const bool use[2],
                  double lambda[2]) {
  lambda[0] = lambda[1] = 0;
  if (use[0] && use[1]) {
    const double det = a00 * a11 - a01 * a01;
    const double trace = a00 + a11;
    if (det > kSingularRatio * trace * trace) {
      lambda[0] = (a11 * rhs[0] - a01 * rhs[1]) / det;
      lambda[1] = (a00 * rhs[1] - a01 * rhs[0]) / det;
    } else if (trace > 0) {
      // Rank one: A = trace w w^T with |w| = 1, so A^+ = A / trace^2.
      lambda[0] = (a00 * rhs[0] + a01 * rhs[1]) / (trace * trace);
      lambda[1] = (a01 * rhs[0] + a11 * rhs[1]) / (trace * trace);
    }
    return;
  }
  if (use[0] && a00 > 0) lambda[0] = rhs[0] / a00;
  if (use[1] && a11 > 0) lambda[1] = rhs[1] / a11;
}

// The 2x2 linear complementarity problem of two unilateral rows of one body: lambda >= 0 with
// residual A lambda - violation >= 0 and lambda . residual = 0 (violation_k > 0 means row k is
// violated by that much; <= 0 means it has that much room). Enumerates the four active sets, as
// the problem is tiny: pushing one end of a segment may lift the other or drive it further in.
void SolveTwoRowComplementarity(double a00, double a01, double a11, const double violation[2],
                                double lambda[2]) {
  constexpr double kSlack = 1e-14;  // relative round-off allowed in the complementarity test
  const double scale = kSlack * (std::abs(violation[0]) + std::abs(violation[1]));
  const bool both[2] = {true, true};
  SolveTwoRows(a00, a01, a11, violation, both, lambda);
  if (lambda[0] >= 0 && lambda[1] >= 0) {
    const double r0 = a00 * lambda[0] + a01 * lambda[1] - violation[0];
    const double r1 = a01 * lambda[0] + a11 * lambda[1] - violation[1];
    if (r0 >= -scale && r1 >= -scale) return;
  }
  for (int k = 0; k < 2; ++k) {
    const double a_kk = k == 0 ? a00 : a11;
    if (violation[k] <= 0 || a_kk <= 0) continue;
    const double value = violation[k] / a_kk;
    const double other_residual = a01 * value - violation[1 - k];
    if (other_residual >= -scale) {
      lambda[k] = value;
      lambda[1 - k] = 0;
      return;
    }
  }
  // Neither row alone works and both together need a pull: nothing is violated, or A is
  // degenerate; push the more violated row alone (never pull).
  lambda[0] = lambda[1] = 0;
  const int k = violation[0] >= violation[1] ? 0 : 1;
  const double a_kk = k == 0 ? a00 : a11;
  if (violation[k] > 0 && a_kk > 0) lambda[k] = violation[k] / a_kk;
}

// The body-frame axis coordinate of end k: -l/2 for k = 0, +l/2 for k = 1 (m).
double EndCoordinate(const Segment& segment, int k) {
  return (k == 0 ? -0.5 : 0.5) * segment.length;
}

bool SizesMatch(const RodModel& model, const RodState& state) {
  return static_cast<int>(state.positions.size()) == model.num_segments() &&
         static_cast<int>(state.orientations.size()) == model.num_segments();
}

// n . (x + R local) - height - radius: the gap of a body point to the ground plane (m).
double GroundGap(const Body& body, const Vector3& local, double radius, const Vector3& normal,
                 double height) {
  return normal.dot(body.x + body.rotation * local) - height - radius;
}

// Segments a and b of one rod, or of one assembly (rods joined by junctions, directly or
// through others), that touch or overlap in the rest pose (within round-off): by construction,
// not a contact (a rod's neighbours, the crossing of a net's rods, a branch's base on its parent
// and on its siblings: the joints hold them there, and a contact row would push them apart
// against the joints). False for segments of separate rods, even where they touch at rest (a
// pile's rods laid on each other are in contact).
bool TouchingAtRest(const RodModel& model, int a, int b) {
  const std::vector<Segment>& segments = model.segments();
  const RestPose& rest = model.rest_pose();
  const int n = model.num_segments();
  const bool joined = model.AssemblyOf(segments[a].rod) == model.AssemblyOf(segments[b].rod);
  if (!joined || static_cast<int>(rest.positions.size()) != n ||
      static_cast<int>(rest.orientations.size()) != n) {
    return false;
  }
  Vector3 a0, a1, b0, b1;
  SegmentEndPoints(segments[a], rest.positions[a], rest.orientations[a], &a0, &a1);
  SegmentEndPoints(segments[b], rest.positions[b], rest.orientations[b], &b0, &b1);
  const SegmentClosestPoints closest = ClosestPointsBetweenSegments(a0, a1, b0, b1);
  const double touching = (segments[a].radius + segments[b].radius) * (1.0 + kRestTouchingTolerance);
  return closest.distance_squared <= touching * touching;
}

// Adds to `pairs` (sorted, unique) each pair's neighbours along either rod: (a +- 1, b) and
// (a, b +- 1), for pairs of different rods that are not both fixed. The
// broad phase sweeps each segment from its old pose to its prediction, but the projection moves
// segments off those paths, and a crossing that slides onto the next segment of a rod during
// the projection had no candidate: thin fast rods passed through (bench/contacts/impact_trials).
void AddNeighbourPairs(const RodModel& model, std::vector<CandidatePair>* pairs) {
  const std::vector<Segment>& segments = model.segments();
  const int n = static_cast<int>(segments.size());
  const std::size_t num_found = pairs->size();
  auto add = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= n || y >= n || x == y) return;
    if (segments[x].fixed && segments[y].fixed) return;
    // Self-contact pairs keep what the broad phase found: a rod's neighbours of a candidate
    // include segments that touch it at rest.
    if (segments[x].rod == segments[y].rod) return;
    CandidatePair pair;
    pair.first = std::min(x, y);
    pair.second = std::max(x, y);
    pairs->push_back(pair);
  };
  auto same_rod = [&](int s, int t) { return t >= 0 && t < n && segments[t].rod == segments[s].rod; };
  for (std::size_t i = 0; i < num_found; ++i) {
    const int a = (*pairs)[i].first, b = (*pairs)[i].second;
    for (int step : {-1, 1}) {
      if (same_rod(a, a + step)) add(a + step, b);
      if (same_rod(b, b + step)) add(a, b + step);
    }
  }
  std::sort(pairs->begin(), pairs->end());
  pairs->erase(std::unique(pairs->begin(), pairs->end()), pairs->end());
}

// Keeps the accumulated friction impulse inside the cone |t| <= mu n (Coulomb).
Vector3 ClampToCone(const Vector3& tangent_impulse, double mu, double normal_impulse) {
  const double limit = mu * normal_impulse;
  const double norm = tangent_impulse.norm();
  if (norm <= limit) return tangent_impulse;
  return tangent_impulse * (limit / norm);
}

}  // namespace

const warmstart::OptionSchema<GroundOptions>& GroundSchema() {
  using warmstart::NumberRange;
  static const warmstart::OptionSchema<GroundOptions> schema = [] {
    warmstart::OptionSchema<GroundOptions> s;
    s.Number("height", NumberRange::Any(), "m", [](GroundOptions& o) -> double& { return o.height; },
             "the plane is normal . x = height");
    s.Vector3("normal", "", [](GroundOptions& o) -> Vector3& { return o.normal; },
              "unit vector (within 1e-3), pointing out of the ground");
    s.Number("friction", NumberRange::NonNegative(), "",
             [](GroundOptions& o) -> double& { return o.friction; }, "mu, static and dynamic");
    s.Number("restitution", NumberRange::Closed(0, 1), "",
             [](GroundOptions& o) -> double& { return o.restitution; });
    s.Number("thickness_margin", NumberRange::NonNegative(), "m",
             [](GroundOptions& o) -> double& { return o.thickness_margin; },
             "candidates come this close to the plane");
    return s;
  }();
  return schema;
}

const warmstart::OptionSchema<RodContactOptions>& RodContactSchema() {
  using warmstart::NumberRange;
  static const warmstart::OptionSchema<RodContactOptions> schema = [] {
    warmstart::OptionSchema<RodContactOptions> s;
    s.Number("friction", NumberRange::NonNegative(), "",
             [](RodContactOptions& o) -> double& { return o.friction; }, "mu, static and dynamic");
    s.Number("thickness_margin", NumberRange::NonNegative(), "m",
             [](RodContactOptions& o) -> double& { return o.thickness_margin; },
             "candidates when the swept capsules come this close");
    s.Integer("sweeps", 1, kMaxNumSweeps, [](RodContactOptions& o) -> int& { return o.num_sweeps; },
              "Gauss-Seidel sweeps over all contacts per contact pass");
    return s;
  }();
  return schema;
}

bool GroundOptions::IsValid(std::string* error) const {
  if (!GroundSchema().Validate(*this, "ground.", error)) return false;
  if (std::abs(normal.norm() - 1.0) > kNormalTolerance) {
    if (error != nullptr) {
      *error = warmstart::OutOfRangeMessage(
          "ground.normal", GroundSchema().Find("normal")->ValueText(*this),
          "a unit vector, |n| within 1e-3 of 1");
    }
    return false;
  }
  return true;
}

bool RodContactOptions::IsValid(std::string* error) const {
  return RodContactSchema().Validate(*this, "rod_contacts.", error);
}

std::unique_ptr<RodContactHandler> RodContactHandler::Create(
    const std::optional<GroundOptions>& ground, const std::optional<RodContactOptions>& rods,
    std::string* error) {
  std::string local_error;
  if (!ground && !rods) {
    local_error = "neither ground nor rod_contacts is given: install no contact handler";
  } else if (ground && !ground->IsValid(&local_error)) {
  } else if (rods && !rods->IsValid(&local_error)) {
  } else {
    return std::unique_ptr<RodContactHandler>(new RodContactHandler(ground, rods));
  }
  if (error != nullptr) *error = local_error;
  return nullptr;
}

RodContactHandler::RodContactHandler(const std::optional<GroundOptions>& ground,
                                     const std::optional<RodContactOptions>& rods)
    : ground_(ground), rod_contacts_(rods) {
  if (ground_) ground_normal_ = ground_->normal.normalized();
}

std::vector<std::string> RodContactHandler::EffectNames() const {
  std::vector<std::string> names;
  if (ground_) names.push_back("ground_contacts");
  if (rod_contacts_) names.push_back("rod_contacts");
  return names;
}

std::vector<int> RodContactHandler::GroundCandidates() const {
  std::vector<int> segments;
  for (const GroundContact& contact : ground_contacts_) segments.push_back(contact.segment);
  return segments;
}

std::vector<CandidatePair> RodContactHandler::RodCandidates() const {
  std::vector<CandidatePair> pairs;
  for (const RodPairContact& contact : rod_pairs_) pairs.push_back({contact.a, contact.b});
  return pairs;
}

std::vector<std::pair<int, int>> RodContactHandler::ActiveContacts() const {
  std::vector<std::pair<int, int>> active;
  for (const RodPairContact& contact : rod_pairs_) {
    if (contact.normal_impulse > 0) active.emplace_back(contact.a, contact.b);
  }
  for (const GroundContact& contact : ground_contacts_) {
    if (contact.normal_impulse[0] > 0 || contact.normal_impulse[1] > 0) {
      active.emplace_back(contact.segment, -1);
    }
  }
  return active;
}

void RodContactHandler::GenerateCandidates(const RodModel& model, const RodState& old_state,
                                           const RodState& predicted_state) {
  const Clock::time_point start = Clock::now();
  ContactStatistics& stats = statistics_;
  stats.num_ground_candidates = stats.num_rod_candidates = 0;
  stats.num_active_ground_contacts = stats.num_active_rod_contacts = 0;
  stats.num_projections = 0;
  stats.projection_seconds = stats.restitution_seconds = 0;
  ++stats.num_steps;
  stats.num_recalled_contacts = 0;
  if (coupled_) KeepFinalContacts();
  ground_contacts_.clear();
  rod_pairs_.clear();
  ground_candidate_flags_.assign(model.num_segments(), 0);
  valid_step_ = SizesMatch(model, old_state) && SizesMatch(model, predicted_state);
  if (!valid_step_) {
    stats.detection_seconds = SecondsSince(start);
    stats.total_detection_seconds += stats.detection_seconds;
    return;
  }
  old_positions_ = old_state.positions;
  old_orientations_ = old_state.orientations;
  joint_at_start_.assign(model.num_segments(), -1);
  joint_at_end_.assign(model.num_segments(), -1);
  for (int j = 0; j < model.num_joints(); ++j) {
    // A rod's own joints only: a junction sits at either end of either segment, and its joint
    // (stored after the rods') would take the place of the rod's joint there.
    if (model.joints()[j].junction >= 0) continue;
    joint_at_end_[model.joints()[j].a] = j;
    joint_at_start_[model.joints()[j].b] = j;
  }
  const int n = model.num_segments();
  const std::vector<Segment>& segments = model.segments();
  // The closed axes at the start of the step, for the side test of PairSeparation.
  old_closed_starts_.resize(n);
  old_closed_ends_.resize(n);
  if (rod_contacts_) {
    for (int s = 0; s < n; ++s) {
      SegmentEndPoints(segments[s], old_state.positions[s], old_state.orientations[s],
                       &old_closed_starts_[s], &old_closed_ends_[s]);
      CloseAxis(model, old_state.positions, old_state.orientations, s, &old_closed_starts_[s],
                &old_closed_ends_[s]);
    }
  }

  if (ground_) {
    for (int s = 0; s < n; ++s) {
      const Segment& segment = segments[s];
      if (segment.fixed) continue;
      Vector3 ends[4];
      SegmentEndPoints(segment, old_state.positions[s], old_state.orientations[s], &ends[0],
                       &ends[1]);
      SegmentEndPoints(segment, predicted_state.positions[s], predicted_state.orientations[s],
                       &ends[2], &ends[3]);
      double gap = std::numeric_limits<double>::infinity();
      for (const Vector3& end : ends) {
        gap = std::min(gap, ground_normal_.dot(end) - ground_->height - segment.radius);
      }
      // A non-finite state is not a candidate (!(gap >= margin) would make it one).
      if (gap < ground_->thickness_margin) {
        GroundContact contact;
        contact.segment = s;
        ground_contacts_.push_back(contact);
        ground_candidate_flags_[s] = 1;
      }
    }
  }

  if (rod_contacts_) {
    const double half_margin = 0.5 * rod_contacts_->thickness_margin;
    broad_phase_input_.boxes.resize(n);
    broad_phase_input_.groups.resize(n);
    broad_phase_input_.fixed.resize(n);
    for (int s = 0; s < n; ++s) {
      const Segment& segment = segments[s];
      Vector3 a0, b0, a1, b1;
      SegmentEndPoints(segment, old_state.positions[s], old_state.orientations[s], &a0, &b0);
      SegmentEndPoints(segment, predicted_state.positions[s], predicted_state.orientations[s], &a1,
                       &b1);
      broad_phase_input_.boxes[s] = SweptCapsuleAabb(a0, b0, a1, b1, segment.radius + half_margin);
      broad_phase_input_.groups[s] = segment.rod;
      broad_phase_input_.fixed[s] = segment.fixed ? 1 : 0;
    }
    spatial_hash_.FindCandidatePairs(broad_phase_input_, &pairs_);
    AddNeighbourPairs(model, &pairs_);
    for (const CandidatePair& pair : pairs_) {
      const Segment& segment_a = segments[pair.first];
      const Segment& segment_b = segments[pair.second];
      if (TouchingAtRest(model, pair.first, pair.second)) continue;
      const double contact_distance = segment_a.radius + segment_b.radius;
      RodPairContact contact;
      contact.a = pair.first;
      contact.b = pair.second;
      Vector3 a0, a1, b0, b1;
      SegmentEndPoints(segment_a, old_state.positions[pair.first],
                       old_state.orientations[pair.first], &a0, &a1);
      SegmentEndPoints(segment_b, old_state.positions[pair.second],
                       old_state.orientations[pair.second], &b0, &b1);
      const SegmentClosestPoints closest = ClosestPointsBetweenSegments(a0, a1, b0, b1);
      const Vector3 difference = closest.point_a - closest.point_b;
      const double distance = difference.norm();
      if (distance > kTinyDistance) {
        contact.old_normal = difference / distance;
      } else {
        // The axes touch at the start of the step: either side of d1 x d2 will do.
        const Vector3 cross = (a1 - a0).cross(b1 - b0);
        if (cross.norm() > kTinyDistance) contact.old_normal = cross.normalized();
      }
      // The normal at the time of impact on the sweep to the prediction (the start of the step
      // for pairs already touching): the contact's direction for the whole step.
      contact.normal = contact.old_normal;
      SweptSegment sweep_a, sweep_b;
      sweep_a.begin[0] = a0, sweep_a.begin[1] = a1, sweep_b.begin[0] = b0, sweep_b.begin[1] = b1;
      SegmentEndPoints(segment_a, predicted_state.positions[pair.first],
                       predicted_state.orientations[pair.first], &sweep_a.end[0],
                       &sweep_a.end[1]);
      SegmentEndPoints(segment_b, predicted_state.positions[pair.second],
                       predicted_state.orientations[pair.second], &sweep_b.end[0],
                       &sweep_b.end[1]);
      const TimeOfImpact impact = SegmentTimeOfImpact(sweep_a, sweep_b, contact_distance);
      if (impact.hit && impact.normal.squaredNorm() > 0) contact.normal = impact.normal;
      rod_pairs_.push_back(contact);
    }
  }
  stats.num_ground_candidates = static_cast<int>(ground_contacts_.size());
  stats.num_rod_candidates = static_cast<int>(rod_pairs_.size());
  stats.total_ground_candidates += stats.num_ground_candidates;
  stats.total_rod_candidates += stats.num_rod_candidates;
  stats.detection_seconds = SecondsSince(start);
  stats.total_detection_seconds += stats.detection_seconds;
}

void RodContactHandler::Project(const RodModel& model, double /*time_step_in_seconds*/,
                                RodState* state) {
  const Clock::time_point start = Clock::now();
  if (valid_step_ && SizesMatch(model, *state) &&
      static_cast<int>(old_positions_.size()) == model.num_segments()) {
    // Ground contacts of different segments are independent inside one pass; rod pairs couple
    // through shared segments, and a single Gauss-Seidel sweep leaves a crossing of four
    // segments up to 30% of its depth violated, so rod contacts get num_sweeps sweeps. Each
    // sweep first closes the joints next to segments in contact (from the previous passes of
    // this step; see the design note), then the rod pairs, then the ground, last: it is the
    // constraint that must hold at the end (a pile of rods pressed into the ground by rod-rod
    // corrections would otherwise stay below it).
    // Coupled: the normal and friction rows are solved with the joints; what stays a pass is
    // adding the segments that came near the ground as candidates (ProjectContactJoints). No
    // ground pass after it: an iterate within the tolerance may penetrate by up to tolerance x
    // length, and making that exact moved the segments off their joints and rod contacts by as
    // much again, so the pile's steps never got below the tolerance (measured: every step of
    // rod_pile from the 29th at 25 outer iterations, 1.24e-5 after the pass against 9.8e-6
    // before it).
    const int num_sweeps = coupled_ ? 0 : rod_contacts_ ? rod_contacts_->num_sweeps : 1;
    if (coupled_) ProjectContactJoints(model, state);
    for (int sweep = 0; sweep < num_sweeps; ++sweep) {
      ProjectContactJoints(model, state);
      if (rod_contacts_) ProjectRodPairs(model, state);
      if (ground_) ProjectGround(model, state);
    }
  }
  ContactStatistics& stats = statistics_;
  int active_ground = 0;
  for (const GroundContact& contact : ground_contacts_) {
    active_ground += (contact.normal_impulse[0] > 0) + (contact.normal_impulse[1] > 0);
  }
  int active_rods = 0;
  for (const RodPairContact& contact : rod_pairs_) active_rods += contact.normal_impulse > 0;
  stats.total_active_ground_contacts += active_ground - stats.num_active_ground_contacts;
  stats.total_active_rod_contacts += active_rods - stats.num_active_rod_contacts;
  stats.num_active_ground_contacts = active_ground;
  stats.num_active_rod_contacts = active_rods;
  ++stats.num_projections;
  const double seconds = SecondsSince(start);
  stats.projection_seconds += seconds;
  stats.total_projection_seconds += seconds;
}

bool RodContactHandler::SetCoupledContacts(bool coupled) {
  coupled_ = coupled;
  return true;
}

namespace {

// Appends the two friction rows of the normal row `normal` (index normal_index): C = t . u with
// u the relative displacement of the contact's material points since the start of the step,
// along t1 = the direction of u's tangential part (any unit vector normal to n when there is
// none) and t2 = n x t1; multipliers the projections of the accumulated tangential impulse (on
// a).
void AppendFrictionRows(const CoupledContactRow& normal, int normal_index,
                        const Vector3& displacement, const Vector3& rho_a, const Vector3& rho_b,
                        const Vector3& tangent_impulse, std::vector<CoupledContactRow>* rows) {
  const Vector3& n = normal.direction;
  const Vector3 slip = displacement - displacement.dot(n) * n;
  const double slip_length = slip.norm();
  const Vector3 t1 = slip_length > kTinyDistance ? Vector3(slip / slip_length)
                                                 : Vector3(n.unitOrthogonal());
  const Vector3 tangents[2] = {t1, n.cross(t1)};
  for (int k = 0; k < 2; ++k) {
    CoupledContactRow row = normal;
    row.tangent = true;
    row.normal_row = normal_index;
    row.feature = static_cast<std::uint8_t>(normal.feature + 1 + k);
    const Vector3& t = tangents[k];
    row.direction = t;
    row.value = std::isfinite(normal.value) ? t.dot(displacement) : 0.0;
    row.jacobian.head<3>() = t;
    row.jacobian.tail<3>() = rho_a.cross(t);
    if (normal.segment_b >= 0) {
      row.jacobian_b.head<3>() = -t;
      row.jacobian_b.tail<3>() = -rho_b.cross(t);
    }
    row.multiplier = t.dot(tangent_impulse);
    rows->push_back(row);
  }
}

}  // namespace

void RodContactHandler::EvaluateCoupledRows(const RodModel& model, const RodState& state,
                                            std::vector<CoupledContactRow>* rows) const {
  rows->clear();
  if (!coupled_ || !valid_step_ || !SizesMatch(model, state)) return;
  for (const RodPairContact& contact : rod_pairs_) {
    CoupledContactRow row;
    row.segment = contact.a;
    row.segment_b = contact.b;
    row.multiplier = contact.normal_impulse;
    const Segment& segment_a = model.segments()[contact.a];
    const Segment& segment_b = model.segments()[contact.b];
    row.scale = 1.0 / std::min(segment_a.length, segment_b.length);
    row.depth_limit = kMaxRestingDepthPerRadius * std::min(segment_a.radius, segment_b.radius);
    SegmentClosestPoints closest;
    Vector3 n;
    double signed_distance;
    Vector3 local_a = Vector3::Zero(), local_b = Vector3::Zero();
    Vector3 rho_a = Vector3::Zero(), rho_b = Vector3::Zero();
    row.friction = rod_contacts_ ? rod_contacts_->friction : 0.0;
    row.normal_row = static_cast<int>(rows->size());
    if (!PairSeparation(model, state, contact, &closest, &n, &signed_distance)) {
      row.value = std::numeric_limits<double>::infinity();  // no direction: never active
      row.direction = Vector3::UnitZ();
    } else {
      row.direction = n;
      // C = (p_a - p_b) . n - (r_a + r_b) at the closest axis points, material points of the
      // axes for the linearisation: dC = n . (dx_a + dphi_a x rho_a - dx_b - dphi_b x rho_b).
      row.value = signed_distance - segment_a.radius - segment_b.radius;
      local_a = Vector3(0, 0, (closest.s - 0.5) * segment_a.length);
      local_b = Vector3(0, 0, (closest.t - 0.5) * segment_b.length);
      rho_a = state.orientations[contact.a] * local_a;
      rho_b = state.orientations[contact.b] * local_b;
      row.jacobian.head<3>() = n;
      row.jacobian.tail<3>() = rho_a.cross(n);
      row.jacobian_b.head<3>() = -n;
      row.jacobian_b.tail<3>() = -rho_b.cross(n);
    }
    const Vector3 displacement =
        (state.positions[contact.a] + rho_a -
         (old_positions_[contact.a] + old_orientations_[contact.a] * local_a)) -
        (state.positions[contact.b] + rho_b -
         (old_positions_[contact.b] + old_orientations_[contact.b] * local_b));
    rows->push_back(row);
    AppendFrictionRows(row, row.normal_row, displacement, rho_a, rho_b, contact.tangent_impulse,
                       rows);
  }
  if (!ground_) return;
  const Vector3& n = ground_normal_;
  for (const GroundContact& contact : ground_contacts_) {
    const int s = contact.segment;
    const Segment& segment = model.segments()[s];
    const Body body = MakeBody(segment, state.positions[s], state.orientations[s]);
    for (int k = 0; k < 2; ++k) {
      CoupledContactRow row;
      row.segment = s;
      row.feature = static_cast<std::uint8_t>(3 * k);
      row.friction = ground_->friction;
      row.normal_row = static_cast<int>(rows->size());
      const Vector3 local(0, 0, EndCoordinate(segment, k));
      const Vector3 rho = body.rotation * local;
      row.value = GroundGap(body, local, segment.radius, n, ground_->height);
      row.direction = n;
      // d(n . (x + R p)) = n . dx + n . (dphi x rho) = n . dx + (rho x n) . dphi.
      row.jacobian.head<3>() = n;
      row.jacobian.tail<3>() = rho.cross(n);
      row.multiplier = contact.normal_impulse[k];
      row.scale = 1.0 / segment.length;
      row.depth_limit = kMaxRestingDepthPerRadius * segment.radius;
      const Vector3 displacement =
          state.positions[s] + rho - (old_positions_[s] + old_orientations_[s] * local);
      rows->push_back(row);
      AppendFrictionRows(row, row.normal_row, displacement, rho, Vector3::Zero(),
                         contact.tangent_impulse[k], rows);
    }
  }
}

void RodContactHandler::AddToCoupledMultiplier(int row, const CoupledContactRow& evaluated,
                                               double delta) {
  // Three rows per contact point (normal, two tangents): rod pairs first, then ground ends.
  const int num_pair_rows = 3 * static_cast<int>(rod_pairs_.size());
  if (row < num_pair_rows) {
    RodPairContact& contact = rod_pairs_[row / 3];
    contact.applied_impulse_a += evaluated.jacobian * delta;
    contact.applied_impulse_b += evaluated.jacobian_b * delta;
    if (evaluated.tangent) {
      contact.tangent_impulse += delta * evaluated.direction;
    } else {
      contact.normal_impulse += delta;
    }
    return;
  }
  row -= num_pair_rows;
  GroundContact& contact = ground_contacts_[row / 6];
  const int end = (row % 6) / 3;
  contact.applied_impulse[end] += evaluated.jacobian * delta;
  if (evaluated.tangent) {
    contact.tangent_impulse[end] += delta * evaluated.direction;
  } else {
    contact.normal_impulse[end] += delta;
  }
}

void RodContactHandler::SaveCoupledMultipliers(int slot) {
  saved_ground_contacts_[slot] = ground_contacts_;
  saved_rod_pairs_[slot] = rod_pairs_;
}

void RodContactHandler::RestoreCoupledMultipliers(int slot) {
  ground_contacts_ = saved_ground_contacts_[slot];
  rod_pairs_ = saved_rod_pairs_[slot];
}

namespace {

// Per kept contact: lambda_n, the friction impulse on a (world), then the impulse sum
// J^T dlambda its three rows applied over its step to segment a and to segment b (zero for the
// ground).
constexpr int kValuesPerContact = 16;

std::uint64_t PairKey(int a, int b) {
  ConstraintKey key;
  key.kind = ConstraintKind::kRodContact;
  key.first = static_cast<std::uint32_t>(a);
  key.second = static_cast<std::uint32_t>(b);
  return key.Pack();
}

std::uint64_t GroundKey(int segment, int end) {
  ConstraintKey key;
  key.kind = ConstraintKind::kGroundContact;
  key.first = static_cast<std::uint32_t>(segment);
  key.feature = static_cast<std::uint8_t>(3 * end);
  return key.Pack();
}

}  // namespace

void RodContactHandler::KeepFinalContacts() {
  final_contacts_.Clear();
  final_values_.resize(kValuesPerContact *
                       static_cast<int>(rod_pairs_.size() + 2 * ground_contacts_.size()));
  const auto keep = [&](std::uint64_t key, double normal_impulse, const Vector3& tangent_impulse,
                        const Vector6& impulse_a, const Vector6& impulse_b) {
    if (!(normal_impulse > 0)) return;
    const int at = final_contacts_.size();
    final_contacts_.AppendBlock(key, kValuesPerContact);
    final_values_[at] = normal_impulse;
    final_values_.segment<3>(at + 1) = tangent_impulse;
    final_values_.segment<6>(at + 4) = impulse_a;
    final_values_.segment<6>(at + 10) = impulse_b;
  };
  for (const RodPairContact& contact : rod_pairs_) {
    keep(PairKey(contact.a, contact.b), contact.normal_impulse, contact.tangent_impulse,
         contact.applied_impulse_a, contact.applied_impulse_b);
  }
  for (const GroundContact& contact : ground_contacts_) {
    for (int k = 0; k < 2; ++k) {
      keep(GroundKey(contact.segment, k), contact.normal_impulse[k], contact.tangent_impulse[k],
           contact.applied_impulse[k], Vector6::Zero());
    }
  }
  final_values_.conservativeResize(final_contacts_.size());
  ContactStatistics& stats = statistics_;
  stats.num_final_contacts = final_contacts_.num_blocks();
  stats.num_persistent_contacts =
      has_previous_contacts_ ? contact_map_.Remap(previous_contacts_, previous_values_,
                                                  final_contacts_, &recalled_values_)
                             : 0;
  stats.total_final_contacts += stats.num_final_contacts;
  stats.total_persistent_contacts += stats.num_persistent_contacts;
  std::swap(previous_contacts_, final_contacts_);
  std::swap(previous_values_, final_values_);
  has_previous_contacts_ = true;
}

void RodContactHandler::SaveStepStart() {
  if (!coupled_) return;
  step_start_.ground_contacts = ground_contacts_;
  step_start_.rod_pairs = rod_pairs_;
  step_start_.previous_contacts = previous_contacts_;
  step_start_.previous_values = previous_values_;
  step_start_.has_previous_contacts = has_previous_contacts_;
}

void RodContactHandler::RestoreStepStart() {
  // The candidates' geometry (old poses, normals, flags) is set again by the attempt's first
  // GenerateCandidates; what it keeps from before is what KeepFinalContacts reads: the
  // multipliers and impulses of the contacts, and the previous contacts for the statistics.
  if (!coupled_) return;
  ground_contacts_ = step_start_.ground_contacts;
  rod_pairs_ = step_start_.rod_pairs;
  previous_contacts_ = step_start_.previous_contacts;
  previous_values_ = step_start_.previous_values;
  has_previous_contacts_ = step_start_.has_previous_contacts;
}

int RodContactHandler::RecallCoupledMultipliers(std::vector<Vector6>* impulses) {
  ContactStatistics& stats = statistics_;
  if (!coupled_ || !valid_step_ || !has_previous_contacts_) return 0;
  // This step's candidates by key, in the order of the rows (rod pairs, then ground ends).
  candidate_contacts_.Clear();
  for (const RodPairContact& contact : rod_pairs_) {
    candidate_contacts_.AppendBlock(PairKey(contact.a, contact.b), kValuesPerContact);
  }
  for (const GroundContact& contact : ground_contacts_) {
    for (int k = 0; k < 2; ++k) {
      candidate_contacts_.AppendBlock(GroundKey(contact.segment, k), kValuesPerContact);
    }
  }
  contact_map_.Remap(previous_contacts_, previous_values_, candidate_contacts_, &recalled_values_);
  // Unmatched blocks are zero; every kept contact pushed (lambda_n > 0).
  int block = 0, matched = 0;
  // The recalled impulse is applied now (by the caller), so it counts as applied in this step.
  const auto recall = [&](int a, int b, double* normal_impulse, Vector3* tangent_impulse,
                          Vector6* applied_a, Vector6* applied_b) {
    const int at = kValuesPerContact * block++;
    if (!(recalled_values_[at] > 0)) return;
    *normal_impulse = recalled_values_[at];
    *tangent_impulse = recalled_values_.segment<3>(at + 1);
    *applied_a = recalled_values_.segment<6>(at + 4);
    (*impulses)[a] += *applied_a;
    if (b >= 0) {
      *applied_b = recalled_values_.segment<6>(at + 10);
      (*impulses)[b] += *applied_b;
    }
    ++matched;
  };
  for (RodPairContact& contact : rod_pairs_) {
    recall(contact.a, contact.b, &contact.normal_impulse, &contact.tangent_impulse,
           &contact.applied_impulse_a, &contact.applied_impulse_b);
  }
  for (GroundContact& contact : ground_contacts_) {
    for (int k = 0; k < 2; ++k) {
      recall(contact.segment, -1, &contact.normal_impulse[k], &contact.tangent_impulse[k],
             &contact.applied_impulse[k], nullptr);
    }
  }
  // A step may recall twice (a run from the other start): its contacts count once.
  stats.total_recalled_contacts += matched - stats.num_recalled_contacts;
  stats.num_recalled_contacts = matched;
  return matched;
}

void RodContactHandler::ProjectGround(const RodModel& model, RodState* state) {
  const double mu = ground_->friction;
  for (GroundContact& contact : ground_contacts_) {
    const Segment& segment = model.segments()[contact.segment];
    if (!MakeBody(segment, state->positions[contact.segment],
                  state->orientations[contact.segment]).movable) {
      continue;
    }
    ProjectGroundNormal(model, &contact, state);
    if (mu <= 0) continue;
    if (contact.normal_impulse[0] <= 0 && contact.normal_impulse[1] <= 0) continue;
    ProjectGroundFriction(model, &contact, state);
  }
}

void RodContactHandler::ProjectGroundNormal(const RodModel& model, GroundContact* contact,
                                            RodState* state) const {
  const Vector3& n = ground_normal_;
  const double height = ground_->height;
  const int s = contact->segment;
  const Segment& segment = model.segments()[s];
  Vector3& x = state->positions[s];
  Quaternion& q = state->orientations[s];
  const Body body = MakeBody(segment, x, q);
  Vector3 rho[2];
  double gap[2];
  for (int k = 0; k < 2; ++k) {
    rho[k] = body.rotation * Vector3(0, 0, EndCoordinate(segment, k));
    gap[k] = n.dot(x + rho[k]) - height - segment.radius;
  }
  // Normal rows: C_k = gap_k >= 0, both ends at once (a 2x2 complementarity problem).
  if (gap[0] < 0 || gap[1] < 0) {
    const double violation[2] = {-gap[0], -gap[1]};
    double lambda[2];
    SolveTwoRowComplementarity(InverseMassAlong(body, rho[0], n),
                               Coupling(body, rho[0], n, rho[1], n),
                               InverseMassAlong(body, rho[1], n), violation, lambda);
    if (lambda[0] > 0 || lambda[1] > 0) {
      const Vector3 linear = (lambda[0] + lambda[1]) * n;
      const Vector3 angular = rho[0].cross(n) * lambda[0] + rho[1].cross(n) * lambda[1];
      ApplyImpulse(body, linear, angular, &x, &q);
      contact->normal_impulse[0] += lambda[0];
      contact->normal_impulse[1] += lambda[1];
    }
  }
}

void RodContactHandler::ProjectGroundFriction(const RodModel& model, GroundContact* contact_in,
                                              RodState* state) const {
  GroundContact& contact = *contact_in;
  const Vector3& n = ground_normal_;
  const double height = ground_->height;
  const double mu = ground_->friction;
  const int s = contact.segment;
  const Segment& segment = model.segments()[s];
  Vector3& x = state->positions[s];
  Quaternion& q = state->orientations[s];
  Vector3 rho[2];
  // Friction rows along the tangential displacement since the start of the step.
  const Body body = MakeBody(segment, x, q);
  const Matrix3 old_rotation = old_orientations_[s].toRotationMatrix();
  Vector3 direction[2] = {Vector3::Zero(), Vector3::Zero()};
  double slip[2] = {0, 0};
  bool has_slip[2] = {false, false};
  for (int k = 0; k < 2; ++k) {
    const Vector3 local(0, 0, EndCoordinate(segment, k));
    rho[k] = body.rotation * local;
    const double gap_now = n.dot(x + rho[k]) - height - segment.radius;
    if (contact.normal_impulse[k] <= 0 || gap_now > kFrictionGapFraction * segment.radius) {
      continue;
    }
    const Vector3 displacement = (x + rho[k]) - (old_positions_[s] + old_rotation * local);
    const Vector3 tangential = displacement - displacement.dot(n) * n;
    slip[k] = tangential.norm();
    if (slip[k] <= kTinyDistance) continue;
    direction[k] = tangential / slip[k];
    has_slip[k] = true;
  }
  if (!has_slip[0] && !has_slip[1]) return;
  double lambda[2];
  const double a00 = InverseMassAlong(body, rho[0], direction[0]);
  const double a11 = InverseMassAlong(body, rho[1], direction[1]);
  const double a01 = Coupling(body, rho[0], direction[0], rho[1], direction[1]);
  SolveTwoRows(a00, a01, a11, slip, has_slip, lambda);
  Vector3 linear = Vector3::Zero();
  Vector3 angular = Vector3::Zero();
  for (int k = 0; k < 2; ++k) {
    if (contact.normal_impulse[k] <= 0 || lambda[k] == 0) continue;
    const Vector3 wanted = contact.tangent_impulse[k] - lambda[k] * direction[k];
    const Vector3 allowed = ClampToCone(wanted, mu, contact.normal_impulse[k]);
    const Vector3 impulse = allowed - contact.tangent_impulse[k];
    contact.tangent_impulse[k] = allowed;
    linear += impulse;
    angular += rho[k].cross(impulse);
  }
  if (linear.squaredNorm() > 0 || angular.squaredNorm() > 0) {
    ApplyImpulse(body, linear, angular, &x, &q);
  }
}

void RodContactHandler::AddGroundCandidateIfNear(const RodModel& model, const RodState& state,
                                                 int s) {
  if (!ground_ || ground_candidate_flags_[s] != 0) return;
  const Segment& segment = model.segments()[s];
  if (segment.fixed) return;
  Vector3 start, end;
  SegmentEndPoints(segment, state.positions[s], state.orientations[s], &start, &end);
  const double gap = std::min(ground_normal_.dot(start), ground_normal_.dot(end)) -
                     ground_->height - segment.radius;
  if (gap < ground_->thickness_margin) {
    GroundContact contact;
    contact.segment = s;
    ground_contacts_.push_back(contact);
    ground_candidate_flags_[s] = 1;
  }
}

void RodContactHandler::ProjectContactJoints(const RodModel& model, RodState* state) {
  // The joints next to segments with an active contact of this step, in joint order.
  const int num_segments = model.num_segments();
  contact_segment_flags_.assign(num_segments, 0);
  bool any = false;
  if (coupled_) {
    // Coupled rows are solved with the joints, so their segments need no closing here. But any
    // segment may have been carried towards the ground during the step (pressed by a rod pair,
    // pulled by its joints after a neighbour's impact) without being a candidate at detection:
    // every segment within the margin now becomes one, so that the next outer iteration has its
    // rows and Violation sees it (a helix converged with a segment 1.3 cm below the ground
    // before). O(N) per outer iteration, only in scenes with a ground.
    for (int s = 0; s < num_segments; ++s) AddGroundCandidateIfNear(model, *state, s);
    return;
  }
  for (const GroundContact& contact : ground_contacts_) {
    if (contact.normal_impulse[0] > 0 || contact.normal_impulse[1] > 0) {
      contact_segment_flags_[contact.segment] = 1;
      any = true;
    }
  }
  for (const RodPairContact& contact : rod_pairs_) {
    if (contact.normal_impulse > 0) {
      contact_segment_flags_[contact.a] = contact_segment_flags_[contact.b] = 1;
      any = true;
    }
  }
  if (!any) return;
  const std::vector<Joint>& joints = model.joints();
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = joints[j];
    if (contact_segment_flags_[joint.a] == 0 && contact_segment_flags_[joint.b] == 0) continue;
    AddGroundCandidateIfNear(model, *state, joint.a);
    AddGroundCandidateIfNear(model, *state, joint.b);
    const Segment& segment_a = model.segments()[joint.a];
    const Segment& segment_b = model.segments()[joint.b];
    Vector3& xa = state->positions[joint.a];
    Vector3& xb = state->positions[joint.b];
    Quaternion& qa = state->orientations[joint.a];
    Quaternion& qb = state->orientations[joint.b];
    const Body body_a = MakeBody(segment_a, xa, qa);
    const Body body_b = MakeBody(segment_b, xb, qb);
    const Vector3 rho_a = body_a.rotation * joint.joint_point_a;
    const Vector3 rho_b = body_b.rotation * joint.joint_point_b;
    const Vector3 violation = (xa + rho_a) - (xb + rho_b);
    if (violation.squaredNorm() == 0) continue;
    // K = sum over bodies of (1/m) 1 - [rho]x I^-1 [rho]x: the 3x3 generalised inverse mass of a
    // point-to-point constraint.
    Matrix3 k = Matrix3::Zero();
    for (const auto& [body, rho] : {std::pair<const Body&, const Vector3&>(body_a, rho_a),
                                    std::pair<const Body&, const Vector3&>(body_b, rho_b)}) {
      if (!body.movable) continue;
      const Matrix3 skew = Skew(rho);
      k += body.inverse_mass * Matrix3::Identity() - skew * body.inverse_inertia * skew;
    }
    // 64-byte aligned: the factorisation's rounding must not depend on the stack address.
    alignas(64) const Eigen::LDLT<Matrix3> factorization(k);
    if (factorization.info() != Eigen::Success) continue;
    const Vector3 impulse = factorization.solve(-violation);  // on a; -impulse on b
    if (!impulse.allFinite()) continue;
    ApplyImpulse(body_a, impulse, rho_a.cross(impulse), &xa, &qa);
    ApplyImpulse(body_b, -impulse, -rho_b.cross(impulse), &xb, &qb);
  }
}

bool RodContactHandler::PairSeparation(const RodModel& model, const RodState& state,
                                       const RodPairContact& contact,
                                       SegmentClosestPoints* closest, Vector3* normal,
                                       double* signed_distance) const {
  const Segment& segment_a = model.segments()[contact.a];
  const Segment& segment_b = model.segments()[contact.b];
  Vector3 a0, a1, b0, b1;
  SegmentEndPoints(segment_a, state.positions[contact.a], state.orientations[contact.a], &a0,
                   &a1);
  SegmentEndPoints(segment_b, state.positions[contact.b], state.orientations[contact.b], &b0,
                   &b1);
  *closest = ClosestPointsBetweenSegments(a0, a1, b0, b1);
  const Vector3 difference = closest->point_a - closest->point_b;
  const double distance = difference.norm();
  // The side: did the closed axes pass through each other on the straight sweep from the start
  // of the step? Closed, so that a rod slipping through an opened joint counts as crossing.
  SweptSegment sweep_a, sweep_b;
  sweep_a.begin[0] = old_closed_starts_[contact.a], sweep_a.begin[1] = old_closed_ends_[contact.a];
  sweep_b.begin[0] = old_closed_starts_[contact.b], sweep_b.begin[1] = old_closed_ends_[contact.b];
  sweep_a.end[0] = a0, sweep_a.end[1] = a1, sweep_b.end[0] = b0, sweep_b.end[1] = b1;
  CloseAxis(model, state.positions, state.orientations, contact.a, &sweep_a.end[0],
            &sweep_a.end[1]);
  CloseAxis(model, state.positions, state.orientations, contact.b, &sweep_b.end[0],
            &sweep_b.end[1]);
  // Axes whose swept boxes are apart cannot have met (the common case of resting contacts:
  // touching capsules have axes r_a + r_b apart).
  bool crossed = false;
  Vector3 crossing_normal = Vector3::Zero();
  if (SweptCapsuleAabb(sweep_a.begin[0], sweep_a.begin[1], sweep_a.end[0], sweep_a.end[1], 0.0)
          .Overlaps(SweptCapsuleAabb(sweep_b.begin[0], sweep_b.begin[1], sweep_b.end[0],
                                     sweep_b.end[1], 0.0))) {
    const TimeOfImpact crossing = SegmentAxesCrossingTime(sweep_a, sweep_b);
    crossed = crossing.num_crossings % 2 == 1;
    crossing_normal = crossing.normal;
  }
  const Vector3& old_normal = contact.old_normal;
  const Vector3& impact_normal = contact.normal;
  // Coupled: the normal of the closest points at this iterate, so that the row's Jacobian is the
  // derivative of C (with the normal kept from the time of impact, the closest points slide
  // along the axes and dC/dx gains terms the row lacks: Newton turned linear, ratio 0.6 per
  // outer iteration, and the helix on the ground diverged at its 22nd step), as long as it stays
  // within about 45 degrees (kSameSideCosine) of the time-of-impact normal. Past that the pair
  // is crossing or going round an end within the step: in a fast impact the prediction puts one
  // rod into the other, the pairs around the crossing then have closest-point normals pointing
  // every way, their rows fight (multipliers of 100 kg m where momentum times h is 0.2 kg m)
  // and the rod is pushed on through (impact_trials, session 9). Those rows take the
  // time-of-impact normal, as the alternation does for every row. The side test above still catches a pass-through.
  // Alternating: the time-of-impact normal, kept for the step (a pass sees the pair once per
  // sweep and must not turn it around).
  const bool current_normal = coupled_ && distance > kTinyDistance &&
                              (impact_normal.squaredNorm() == 0 ||
                               difference.dot(impact_normal) > kSameSideCosine * distance);
  if (!crossed && impact_normal.squaredNorm() > 0 && !current_normal) {
    *normal = impact_normal;
    *signed_distance = difference.dot(impact_normal);
    return true;
  }
  if (!crossed && distance > kTinyDistance) {
    *normal = difference / distance;
    *signed_distance = distance;
    return true;
  }
  // Crossed (or touching axes): push back to the side the pair started on.
  const Vector3& back = crossing_normal.squaredNorm() > 0 ? crossing_normal : old_normal;
  if (back.squaredNorm() == 0) return false;  // coincident axes with no history
  *normal = back;
  *signed_distance = difference.dot(back);
  return true;
}

void RodContactHandler::CloseAxis(const RodModel& model, const std::vector<Vector3>& positions,
                                  const std::vector<Quaternion>& orientations, int s,
                                  Vector3* start, Vector3* end) const {
  if (const int j = joint_at_start_[s]; j >= 0) {
    const Joint& joint = model.joints()[j];
    *start = 0.5 * (*start + positions[joint.a] + orientations[joint.a] * joint.joint_point_a);
  }
  if (const int j = joint_at_end_[s]; j >= 0) {
    const Joint& joint = model.joints()[j];
    *end = 0.5 * (*end + positions[joint.b] + orientations[joint.b] * joint.joint_point_b);
  }
}

double RodContactHandler::Violation(const RodModel& model, const RodState& state) const {
  if (!valid_step_ || !SizesMatch(model, state)) return 0.0;
  double violation = 0.0;
  if (ground_ && coupled_) {
    // The complementarity residual of each row: a pushing row (lambda > 0) must touch, |C|; a
    // free one must not penetrate, max(0, -C).
    for (const GroundContact& contact : ground_contacts_) {
      const Segment& segment = model.segments()[contact.segment];
      const Body body = MakeBody(segment, state.positions[contact.segment],
                                 state.orientations[contact.segment]);
      for (int k = 0; k < 2; ++k) {
        const double gap =
            GroundGap(body, Vector3(0, 0, EndCoordinate(segment, k)), segment.radius,
                      ground_normal_, ground_->height);
        const double residual = contact.normal_impulse[k] > 0 ? std::abs(gap) : -gap;
        violation = std::max(violation, residual / segment.length);
      }
    }
  } else if (ground_) {
    for (const GroundContact& contact : ground_contacts_) {
      const Segment& segment = model.segments()[contact.segment];
      Vector3 start, end;
      SegmentEndPoints(segment, state.positions[contact.segment],
                       state.orientations[contact.segment], &start, &end);
      const double gap = std::min(ground_normal_.dot(start), ground_normal_.dot(end)) -
                         ground_->height - segment.radius;
      violation = std::max(violation, -gap / segment.length);
    }
  }
  for (const RodPairContact& contact : rod_pairs_) {
    SegmentClosestPoints closest;
    Vector3 n;
    double signed_distance;
    if (!PairSeparation(model, state, contact, &closest, &n, &signed_distance)) continue;
    const Segment& segment_a = model.segments()[contact.a];
    const Segment& segment_b = model.segments()[contact.b];
    const double depth = segment_a.radius + segment_b.radius - signed_distance;
    // Coupled: a pushing pair must touch (|C|), a free one must not penetrate.
    const double residual = coupled_ && contact.normal_impulse > 0 ? std::abs(depth) : depth;
    violation = std::max(violation, residual / std::min(segment_a.length, segment_b.length));
  }
  return violation;
}

double RodContactHandler::MissedContactViolation(const RodModel& model, const RodState& state) {
  if (!valid_step_ || !SizesMatch(model, state)) return 0.0;
  const std::vector<Segment>& segments = model.segments();
  const int n = model.num_segments();
  // Every segment's end points at `state`, once, for the ground, the sweeps and the pairs.
  missed_end_points_.resize(n);
  for (int s = 0; s < n; ++s) {
    SegmentEndPoints(segments[s], state.positions[s], state.orientations[s],
                     &missed_end_points_[s][0], &missed_end_points_[s][1]);
  }
  double violation = 0.0;
  if (ground_) {
    for (int s = 0; s < n; ++s) {
      if (segments[s].fixed || ground_candidate_flags_[s] != 0) continue;
      const Vector3& start = missed_end_points_[s][0];
      const Vector3& end = missed_end_points_[s][1];
      const double gap = std::min(ground_normal_.dot(start), ground_normal_.dot(end)) -
                         ground_->height - segments[s].radius;
      violation = std::max(violation, -gap / segments[s].length);
    }
  }
  if (rod_contacts_) {
    missed_input_.boxes.resize(n);
    missed_input_.groups.resize(n);
    missed_input_.fixed.resize(n);
    for (int s = 0; s < n; ++s) {
      const Vector3& start = missed_end_points_[s][0];
      const Vector3& end = missed_end_points_[s][1];
      missed_input_.boxes[s] = SweptCapsuleAabb(start, end, start, end, segments[s].radius);
      missed_input_.groups[s] = segments[s].rod;
      missed_input_.fixed[s] = segments[s].fixed ? 1 : 0;
    }
    // Candidate pairs whose axes met on the straight sweep from the start of the step to `state`:
    // one went through the other, and the projection left it on the far side (its side test
    // follows closed axes from iterate to iterate). On the wrong side, the depth is the contact
    // distance plus the distance between the axes.
    for (const RodPairContact& contact : rod_pairs_) {
      if (segments[contact.a].rod == segments[contact.b].rod) continue;
      SweptSegment sweep[2];
      const int pair[2] = {contact.a, contact.b};
      for (int k = 0; k < 2; ++k) {
        const int s = pair[k];
        SegmentEndPoints(segments[s], old_positions_[s], old_orientations_[s], &sweep[k].begin[0],
                         &sweep[k].begin[1]);
        sweep[k].end[0] = missed_end_points_[s][0];
        sweep[k].end[1] = missed_end_points_[s][1];
      }
      if (!SweptCapsuleAabb(sweep[0].begin[0], sweep[0].begin[1], sweep[0].end[0], sweep[0].end[1],
                            0.0)
               .Overlaps(SweptCapsuleAabb(sweep[1].begin[0], sweep[1].begin[1], sweep[1].end[0],
                                          sweep[1].end[1], 0.0)) ||
          !SegmentAxesCrossingTime(sweep[0], sweep[1]).hit) {
        continue;
      }
      const double distance = std::sqrt(ClosestPointsBetweenSegments(sweep[0].end[0], sweep[0].end[1],
                                                                     sweep[1].end[0], sweep[1].end[1])
                                            .distance_squared);
      const Segment& a = segments[contact.a];
      const Segment& b = segments[contact.b];
      violation = std::max(violation, (a.radius + b.radius + distance) / std::min(a.length, b.length));
    }
    spatial_hash_.FindCandidatePairs(missed_input_, &missed_pairs_);
    for (const CandidatePair& pair : missed_pairs_) {
      if (std::binary_search(pairs_.begin(), pairs_.end(), pair)) continue;
      if (TouchingAtRest(model, pair.first, pair.second)) continue;
      const Segment& a = segments[pair.first];
      const Segment& b = segments[pair.second];
      const auto& ends_a = missed_end_points_[pair.first];
      const auto& ends_b = missed_end_points_[pair.second];
      const double distance = std::sqrt(
          ClosestPointsBetweenSegments(ends_a[0], ends_a[1], ends_b[0], ends_b[1]).distance_squared);
      violation = std::max(violation, (a.radius + b.radius - distance) / std::min(a.length, b.length));
    }
  }
  return violation;
}

void RodContactHandler::ProjectRodPairs(const RodModel& model, RodState* state) {
  const double mu = rod_contacts_->friction;
  for (RodPairContact& contact : rod_pairs_) {
    const int ia = contact.a;
    const int ib = contact.b;
    const Segment& segment_a = model.segments()[ia];
    const Segment& segment_b = model.segments()[ib];
    Vector3& xa = state->positions[ia];
    Vector3& xb = state->positions[ib];
    Quaternion& qa = state->orientations[ia];
    Quaternion& qb = state->orientations[ib];
    Body body_a = MakeBody(segment_a, xa, qa);
    Body body_b = MakeBody(segment_b, xb, qb);
    if (!body_a.movable && !body_b.movable) continue;
    SegmentClosestPoints closest;
    Vector3 n;
    double signed_distance;
    if (!PairSeparation(model, *state, contact, &closest, &n, &signed_distance)) continue;
    const double contact_distance = segment_a.radius + segment_b.radius;
    // Material points of the contact on each axis (body-frame z coordinates).
    const Vector3 local_a(0, 0, (closest.s - 0.5) * segment_a.length);
    const Vector3 local_b(0, 0, (closest.t - 0.5) * segment_b.length);
    Vector3 rho_a = body_a.rotation * local_a;
    Vector3 rho_b = body_b.rotation * local_b;
    const double violation = signed_distance - contact_distance;
    if (violation < 0) {
      const double w = InverseMassAlong(body_a, rho_a, n) + InverseMassAlong(body_b, rho_b, n);
      if (w <= 0) continue;
      const double lambda = -violation / w;
      ApplyImpulse(body_a, lambda * n, rho_a.cross(n) * lambda, &xa, &qa);
      ApplyImpulse(body_b, -lambda * n, -rho_b.cross(n) * lambda, &xb, &qb);
      contact.normal_impulse += lambda;
    }
    if (mu <= 0 || contact.normal_impulse <= 0) continue;
    body_a = MakeBody(segment_a, xa, qa);
    body_b = MakeBody(segment_b, xb, qb);
    rho_a = body_a.rotation * local_a;
    rho_b = body_b.rotation * local_b;
    const Vector3 point_a = xa + rho_a;
    const Vector3 point_b = xb + rho_b;
    const double gap_now = (point_a - point_b).dot(n) - contact_distance;
    if (gap_now > kFrictionGapFraction * std::min(segment_a.radius, segment_b.radius)) continue;
    const Vector3 old_a = old_positions_[ia] + old_orientations_[ia] * local_a;
    const Vector3 old_b = old_positions_[ib] + old_orientations_[ib] * local_b;
    const Vector3 relative = (point_a - old_a) - (point_b - old_b);
    const Vector3 tangential = relative - relative.dot(n) * n;
    const double slip = tangential.norm();
    if (slip <= kTinyDistance) continue;
    const Vector3 direction = tangential / slip;
    const double w = InverseMassAlong(body_a, rho_a, direction) +
                     InverseMassAlong(body_b, rho_b, direction);
    if (w <= 0) continue;
    const Vector3 wanted = contact.tangent_impulse - (slip / w) * direction;
    const Vector3 allowed = ClampToCone(wanted, mu, contact.normal_impulse);
    const Vector3 impulse = allowed - contact.tangent_impulse;  // on a; -impulse on b
    contact.tangent_impulse = allowed;
    ApplyImpulse(body_a, impulse, rho_a.cross(impulse), &xa, &qa);
    ApplyImpulse(body_b, -impulse, -rho_b.cross(impulse), &xb, &qb);
  }
}

void RodContactHandler::ApplyRestitution(const RodModel& model, const RodState& old_state,
                                         double time_step_in_seconds, RodState* state) {
  if (!ground_ || ground_->restitution <= 0 || !valid_step_) return;
  const Clock::time_point start = Clock::now();
  const int num = model.num_segments();
  const bool sizes_ok =
      SizesMatch(model, *state) && SizesMatch(model, old_state) &&
      static_cast<int>(state->velocities.size()) == num &&
      static_cast<int>(state->angular_velocities.size()) == num &&
      static_cast<int>(old_state.velocities.size()) == num &&
      static_cast<int>(old_state.angular_velocities.size()) == num;
  if (sizes_ok) {
    const Vector3& n = ground_normal_;
    const double e = ground_->restitution;
    // Approaches slower than two steps of free fall are resting contacts (Mueller et al. 2020).
    const double threshold = 2.0 * model.effects().gravity.norm() * time_step_in_seconds;
    for (const GroundContact& contact : ground_contacts_) {
      if (contact.normal_impulse[0] <= 0 && contact.normal_impulse[1] <= 0) continue;
      const int s = contact.segment;
      const Segment& segment = model.segments()[s];
      const Body body = MakeBody(segment, state->positions[s], state->orientations[s]);
      if (!body.movable) continue;
      const Matrix3 old_rotation = old_state.orientations[s].toRotationMatrix();
      Vector3& v = state->velocities[s];
      Vector3& w = state->angular_velocities[s];
      Vector3 rho[2];
      double shortfall[2] = {-1, -1};  // target - current normal velocity per end, m/s
      bool any = false;
      for (int k = 0; k < 2; ++k) {
        const Vector3 local(0, 0, EndCoordinate(segment, k));
        rho[k] = body.rotation * local;
        const double current = n.dot(v + w.cross(rho[k]));
        if (contact.normal_impulse[k] <= 0) {
          shortfall[k] = -std::max(0.0, current);  // may not be driven into the ground
          continue;
        }
        const double approach =
            n.dot(old_state.velocities[s] +
                  old_state.angular_velocities[s].cross(old_rotation * local));
        const double target = approach < -threshold ? -e * approach : 0.0;
        shortfall[k] = target - current;
        any = any || (approach < -threshold && shortfall[k] > 0);
      }
      if (!any) continue;
      double impulse[2];
      SolveTwoRowComplementarity(InverseMassAlong(body, rho[0], n),
                                 Coupling(body, rho[0], n, rho[1], n),
                                 InverseMassAlong(body, rho[1], n), shortfall, impulse);
      impulse[0] = std::max(0.0, impulse[0]);
      impulse[1] = std::max(0.0, impulse[1]);
      v += body.inverse_mass * (impulse[0] + impulse[1]) * n;
      w += body.inverse_inertia * (rho[0].cross(n) * impulse[0] + rho[1].cross(n) * impulse[1]);
    }
  }
  const double seconds = SecondsSince(start);
  statistics_.restitution_seconds += seconds;
  statistics_.total_restitution_seconds += seconds;
}

}  // namespace rod
