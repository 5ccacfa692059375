// Randomised fast impacts between two free rods: how often one passes through the other and how
// deep they overlap. Prints a Markdown table per time step and radius (docs/contacts.md, "Fast
// impacts").
//
// Each trial: rods A and B (N = 10, L = 1 m, E = 1e6 Pa, r = 5 mm or 20 mm) crossing in the x-z
// plane at 5 to 90 degrees, B 0.3 m above A, approaching along y at 1 to 30 m/s with both moving
// (a random share of the speed each, plus a lateral drift of B up to 1 m/s), rod-rod contacts
// with the default options, the default outer loop (tolerance 1e-5, cap 25), no gravity.
// Each trial runs 0.3 s.
//
// Passing through, two measures:
//   - "axes crossed" (the measure): from each step's start to its end, with every point moving
//     on a straight line, an axis of a segment of A meets an axis of a segment of B, or an edge
//     of A's polyline (through its joint points, closed even where a joint opens) meets one of
//     B's (rod::SegmentAxesCrossingTime, exact). A rod cannot get to the other side of the other
//     without that; wrapping around it or sliding past an end does not trigger it. Judged over
//     the whole run. With substeps (--substeps, or steps split by --max-substeps) every
//     substep's sweep is judged (RodSimulator::set_keep_substep_states), as are the
//     penetration and the length at every substep's end.
//   - "projection flipped" (the first measure, kept for comparison): the crossing of the two
//     rods' projections along y, followed from step to step (the nearest crossing within 0.2 m
//     along both rods), has B's height over A change from positive to negative; judged until a
//     few steps after the first contact. It also fires when a soft rod wraps around the other
//     (a segment turning through the vertical moves the projected crossing onto the far side
//     without any pass-through), so it over-counts at large steps; see docs/contacts.md.
// Penetration: r_a + r_b minus the smallest axis distance of a segment of A and one of B, at the
// end of each step, over the run; the table gives its peak over the trials and how many trials
// exceed 10% of the radius (the bound at an impact's peak). "collided" counts trials in
// which a rod-rod contact pushed within the first measure's window. Length: the peak over the
// trials of |polyline length / rest length - 1| of either rod at a step's end (the bound
// is 1e-3). "unconverged" counts trials with at least one step that ended above the outer loop's
// tolerance.
//
// Usage: impact_trials [trials per time step, default 1000] [seed, default 20261215]
//                      [--outer-iterations K] (the cap of the outer loop, default 25)
//                      [--substeps S] (substeps per step, default 1)
//                      [--max-substeps M] (split a step that does not converge into 2, 4, ...
//                      times S substeps, up to M; default 0: never)
//                      [--sweeps W] (rod_contacts.sweeps, default 4)
//                      [--contact-projection alternating|coupled] (solver.contact_projection,
//                      default alternating; the direct solver either way)
//                      [--multiplier-warm-start none|contacts|all]
//                      (solver.multiplier_warm_start, default none; contacts needs coupled)
//                      [--trace TRIAL H R] (logs trial TRIAL at h = H s, r = R m, step by step
//                      and outer iteration by outer iteration, and prints no table)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "rod/contact_geometry.h"
#include "rod/rod_contacts.h"
#include "rod/rod_simulator.h"
#include "rod/rod_state.h"
#include "rod/step_options.h"

namespace {

using rod::Vector3;

constexpr int kNumSegmentsPerRod = 10;
// The bound on the penetration at an impact's peak, as a fraction of the radius.
constexpr double kPenetrationBound = 0.1;

struct Crossing {
  double height = 0, along_a = 0, along_b = 0;
};

// Every place where B's and A's polylines cross in the x-z plane: B's height over A there and
// the arc-length positions of the crossing along A and B (m).
std::vector<Crossing> CrossingsInXz(const std::vector<Vector3>& a, const std::vector<Vector3>& b) {
  std::vector<Crossing> crossings;
  double arc_a = 0;
  for (std::size_t i = 0; i + 1 < a.size(); ++i) {
    const Eigen::Vector2d p(a[i].x(), a[i].z());
    const Eigen::Vector2d r(a[i + 1].x() - a[i].x(), a[i + 1].z() - a[i].z());
    double arc_b = 0;
    for (std::size_t k = 0; k + 1 < b.size(); ++k) {
      const Eigen::Vector2d q(b[k].x(), b[k].z());
      const Eigen::Vector2d u(b[k + 1].x() - b[k].x(), b[k + 1].z() - b[k].z());
      const double denominator = r.x() * u.y() - r.y() * u.x();
      const Eigen::Vector2d d = q - p;
      const double s = (d.x() * u.y() - d.y() * u.x()) / denominator;
      const double t = (d.x() * r.y() - d.y() * r.x()) / denominator;
      if (std::abs(denominator) > 1e-15 && s >= 0 && s <= 1 && t >= 0 && t <= 1) {
        Crossing crossing;
        crossing.height = (b[k].y() + t * (b[k + 1].y() - b[k].y())) -
                          (a[i].y() + s * (a[i + 1].y() - a[i].y()));
        crossing.along_a = arc_a + s * (a[i + 1] - a[i]).norm();
        crossing.along_b = arc_b + t * (b[k + 1] - b[k]).norm();
        crossings.push_back(crossing);
      }
      arc_b += (b[k + 1] - b[k]).norm();
    }
    arc_a += (a[i + 1] - a[i]).norm();
  }
  return crossings;
}

// The crossing that continues `previous`: the nearest along both rods, if within `reach` (m).
std::optional<Crossing> Track(const std::vector<Crossing>& crossings, const Crossing& previous,
                              double reach) {
  std::optional<Crossing> best;
  double best_distance = reach;
  for (const Crossing& crossing : crossings) {
    const double distance = std::max(std::abs(crossing.along_a - previous.along_a),
                                     std::abs(crossing.along_b - previous.along_b));
    if (distance < best_distance) best = crossing, best_distance = distance;
  }
  return best;
}

// The axis end points of every segment, in model order.
std::vector<std::pair<Vector3, Vector3>> SegmentAxes(const rod::RodModel& model,
                                                     const rod::RodState& state) {
  std::vector<std::pair<Vector3, Vector3>> axes(model.num_segments());
  for (int s = 0; s < model.num_segments(); ++s) {
    rod::SegmentEndPoints(model.segments()[s], state.positions[s], state.orientations[s],
                          &axes[s].first, &axes[s].second);
  }
  return axes;
}

// True if rod 0 passed through rod 1 on the straight sweep from `before` to `after`
// (rod::RodsCrossed).
bool AxesCrossed(const rod::RodModel& model, const rod::RodState& before,
                 const rod::RodState& after, bool trace = false) {
  const rod::RodCrossing crossing = rod::RodsCrossed(model, before, after, 0, 1);
  if (crossing.crossed && trace) {
    // Segments are numbered within their rod, as in the rest of the trace.
    const int offset_b = crossing.edges ? 0 : kNumSegmentsPerRod;
    std::printf("  axes crossed: %s %d of A and %d of B at tau = %.3f\n",
                crossing.edges ? "polyline edge" : "segment", crossing.index_a,
                crossing.index_b - offset_b, crossing.time);
  }
  return crossing.crossed;
}

// r_a + r_b minus the smallest axis distance between a segment of rod 0 and one of rod 1 (m;
// negative when apart), and that pair.
double Penetration(const rod::RodModel& model, const rod::RodState& state, int* pair_a = nullptr,
                   int* pair_b = nullptr) {
  const auto axes = SegmentAxes(model, state);
  double deepest = -std::numeric_limits<double>::infinity();
  const auto& segments = model.segments();
  for (int i = 0; i < model.num_segments(); ++i) {
    for (int k = 0; k < model.num_segments(); ++k) {
      if (segments[i].rod != 0 || segments[k].rod != 1) continue;
      const rod::SegmentClosestPoints closest = rod::ClosestPointsBetweenSegments(
          axes[i].first, axes[i].second, axes[k].first, axes[k].second);
      const double depth =
          segments[i].radius + segments[k].radius - std::sqrt(closest.distance_squared);
      if (depth > deepest) {
        deepest = depth;
        if (pair_a != nullptr) *pair_a = i, *pair_b = k;
      }
    }
  }
  return deepest;
}

// The largest joint gap |x_a + R_a c_a - x_b - R_b c_b| of the model, m.
double MaxJointGap(const rod::RodModel& model, const rod::RodState& state) {
  double gap = 0;
  for (const rod::Joint& joint : model.joints()) {
    const Vector3 point_a =
        state.positions[joint.a] + state.orientations[joint.a] * joint.joint_point_a;
    const Vector3 point_b =
        state.positions[joint.b] + state.orientations[joint.b] * joint.joint_point_b;
    gap = std::max(gap, (point_a - point_b).norm());
  }
  return gap;
}

// One line about a state: B's height over A at each crossing of the projections, the deepest
// pair and its depth, the largest joint gap.
std::string Describe(const rod::RodModel& model, const rod::RodState& state) {
  std::string text;
  char buffer[160];
  for (const Crossing& crossing :
       CrossingsInXz(rod::RodPolyline(model, state, 0), rod::RodPolyline(model, state, 1))) {
    std::snprintf(buffer, sizeof buffer, " height %+.4f at (%.3f, %.3f)", crossing.height,
                  crossing.along_a, crossing.along_b);
    text += buffer;
  }
  int a = -1, b = -1;
  const double depth = Penetration(model, state, &a, &b);
  std::snprintf(buffer, sizeof buffer, "; deepest %d-%d depth %.4f; joint gap %.4f", a, b, depth,
                MaxJointGap(model, state));
  return text + buffer;
}

// A contact handler that forwards to the real one and logs each stage of the step (--trace).
class TracingHandler : public rod::ContactHandler {
 public:
  explicit TracingHandler(rod::RodContactHandler* handler) : handler_(handler) {}
  void GenerateCandidates(const rod::RodModel& model, const rod::RodState& old_state,
                          const rod::RodState& predicted_state) override {
    handler_->GenerateCandidates(model, old_state, predicted_state);
    std::printf("  start     :%s\n  prediction:%s\n  candidates:",
                Describe(model, old_state).c_str(), Describe(model, predicted_state).c_str());
    for (const rod::CandidatePair& pair : handler_->RodCandidates()) {
      std::printf(" %d-%d", pair.first, pair.second);
    }
    std::printf("\n");
    num_projections_ = 0;
  }
  void Project(const rod::RodModel& model, double h, rod::RodState* state) override {
    std::printf("  rod solve %2d:%s\n", num_projections_, Describe(model, *state).c_str());
    handler_->Project(model, h, state);
    std::printf("  contacts  %2d:%s; active", num_projections_, Describe(model, *state).c_str());
    for (const auto& [a, b] : handler_->ActiveContacts()) std::printf(" %d-%d", a, b);
    std::printf("\n");
    ++num_projections_;
  }
  double Violation(const rod::RodModel& model, const rod::RodState& state) const override {
    return handler_->Violation(model, state);
  }
  double MissedContactViolation(const rod::RodModel& model, const rod::RodState& state) override {
    const double missed = handler_->MissedContactViolation(model, state);
    if (missed > 0) std::printf("  missed contacts: depth / length %.3g\n", missed);
    return missed;
  }
  void AfterVelocityUpdate(const rod::RodModel& model, const rod::RodState& old_state, double h,
                           rod::RodState* state) override {
    handler_->AfterVelocityUpdate(model, old_state, h, state);
  }
  bool SetCoupledContacts(bool coupled) override { return handler_->SetCoupledContacts(coupled); }
  void EvaluateCoupledRows(const rod::RodModel& model, const rod::RodState& state,
                           std::vector<rod::CoupledContactRow>* rows) const override {
    handler_->EvaluateCoupledRows(model, state, rows);
  }
  void AddToCoupledMultiplier(int row, const rod::CoupledContactRow& evaluated,
                              double delta) override {
    handler_->AddToCoupledMultiplier(row, evaluated, delta);
  }
  void SaveCoupledMultipliers(int slot) override { handler_->SaveCoupledMultipliers(slot); }
  void RestoreCoupledMultipliers(int slot) override { handler_->RestoreCoupledMultipliers(slot); }
  std::vector<std::string> EffectNames() const override { return handler_->EffectNames(); }

 private:
  rod::RodContactHandler* handler_;
  int num_projections_ = 0;
};

rod::RodDescription Rod(const Vector3& origin, const Vector3& direction, double radius,
                        const Vector3& velocity) {
  rod::RodDescription rod;
  rod.num_segments = kNumSegmentsPerRod;
  rod.length = 1.0;
  rod.radius = radius;
  rod.young_modulus = 1e6;
  rod.origin = origin;
  rod.direction = direction;
  rod.fixed = rod::FixedEnds::kNone;
  rod.velocity = velocity;
  return rod;
}

struct Outcome {
  bool collided = false;
  bool projection_flipped = false;  // the first measure
  bool axes_crossed = false;        // the measure
  double peak_penetration = 0;      // m, >= 0
  double peak_length_change = 0;    // |length / rest length - 1|, either rod
  bool unconverged = false;         // a step ended above the outer loop's tolerance
  int split_steps = 0;              // steps run again with more substeps (--max-substeps)
  bool finite = true;
};

struct TrialOptions {
  double time_step = 0.01;  // s
  double radius = 0.005;    // m
  int max_num_outer_iterations = rod::kDefaultMaxOuterIterations;
  int num_substeps = 1;
  int max_substeps = 0;
  int num_sweeps = rod::RodContactOptions().num_sweeps;
  rod::ContactProjection contact_projection = rod::ContactProjection::kAlternating;
  rod::MultiplierWarmStart multiplier_warm_start = rod::MultiplierWarmStart::kNone;
  bool trace = false;
};

Outcome Trial(std::mt19937& random, const TrialOptions& trial) {
  const double time_step = trial.time_step;
  const double radius = trial.radius;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double angle = (5.0 + 85.0 * unit(random)) * std::numbers::pi / 180.0;
  const double speed = 1.0 + 29.0 * unit(random);
  const double share = unit(random);
  const Vector3 offset(0.5 * (unit(random) - 0.5), 0.0, 0.5 * (unit(random) - 0.5));
  const Vector3 drift(2.0 * (unit(random) - 0.5), 0.0, 2.0 * (unit(random) - 0.5));
  const Vector3 direction_b(std::cos(angle), 0.0, std::sin(angle));
  if (trial.trace) {
    std::printf("angle %.17g rad, speed %.17g m/s, share %.17g, offset (%.17g, 0, %.17g) m, "
                "drift (%.17g, 0, %.17g) m/s\n",
                angle, speed, share, offset.x(), offset.z(), drift.x(), drift.z());
  }
  const std::vector<rod::RodDescription> rods = {
      Rod(Vector3(-0.5, 0, 0), Vector3::UnitX(), radius, Vector3(0, share * speed, 0)),
      Rod(offset + Vector3(0, 0.3, 0) - 0.5 * direction_b, direction_b, radius,
          Vector3(0, -(1.0 - share) * speed, 0) + drift)};
  rod::RodModel model;
  std::string error;
  rod::SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = rod::ProjectionSolverType::kDirect;
  options.solver.outer.max_num_outer_iterations = trial.max_num_outer_iterations;
  options.solver.contact_projection = trial.contact_projection;
  options.solver.multiplier_warm_start = trial.multiplier_warm_start;
  options.num_substeps = trial.num_substeps;
  options.max_substeps = trial.max_substeps;
  rod::RodContactOptions contact_options;
  contact_options.num_sweeps = trial.num_sweeps;
  auto handler = rod::RodContactHandler::Create(std::nullopt, contact_options, &error);
  if (!rod::RodModel::Build(rods, rod::SceneEffects(), &model, &error) || handler == nullptr) {
    std::fprintf(stderr, "impact_trials: %s\n", error.c_str());
    std::exit(1);
  }
  auto simulator = rod::RodSimulator::Create(model, options, &error);
  if (simulator == nullptr) {
    std::fprintf(stderr, "impact_trials: %s\n", error.c_str());
    std::exit(1);
  }
  TracingHandler tracing(handler.get());
  if (trial.trace) {
    simulator->set_contact_handler(&tracing);
  } else {
    simulator->set_contact_handler(handler.get());
  }
  simulator->set_keep_substep_states(true);
  rod::RodState state = rod::MakeInitialState(model);
  const int num_steps = static_cast<int>(std::ceil(0.3 / time_step));
  const int window = std::max(3, static_cast<int>(std::ceil(0.02 / time_step)));
  constexpr double kSameCrossing = 0.2;  // m: how far a crossing may move along a rod per step
  Outcome outcome;
  // The crossing of the two rods' projections at the start (the trials are built to cross once),
  // followed from step to step; passing through is its height changing sign.
  const std::vector<Crossing> initial =
      CrossingsInXz(rod::RodPolyline(model, state, 0), rod::RodPolyline(model, state, 1));
  const double rest_lengths[2] = {rod::PolylineLength(rod::RodPolyline(model, state, 0)),
                                  rod::PolylineLength(rod::RodPolyline(model, state, 1))};
  std::optional<Crossing> tracked;
  if (initial.size() == 1) tracked = initial[0];
  int first_contact = -1;
  bool judging_projection = tracked.has_value();
  for (int step = 0; step < num_steps; ++step) {
    const rod::RodState before = state;
    if (trial.trace) std::printf("step %d\n", step);
    const rod::StepSummary summary = simulator->Step(&state);
    if (trial.trace) {
      std::printf("  end: %d outer iterations, converged %d, violation %.3g, stretch %.3g m;%s\n",
                  summary.num_outer_iterations, summary.converged, summary.violation,
                  summary.max_stretch_violation, Describe(model, state).c_str());
    }
    if (!summary.finite) {
      outcome.finite = false;
      break;
    }
    outcome.unconverged = outcome.unconverged || !summary.converged;
    outcome.split_steps += summary.num_abandoned_attempts > 0;
    // Substep by substep: each substep's straight sweep, and its end's lengths and overlap.
    const rod::RodState* start = &before;
    for (const rod::RodState& end : simulator->substep_states()) {
      for (int r = 0; r < 2; ++r) {
        const double length = rod::PolylineLength(rod::RodPolyline(model, end, r));
        outcome.peak_length_change =
            std::max(outcome.peak_length_change, std::abs(length / rest_lengths[r] - 1));
      }
      if (!outcome.axes_crossed && AxesCrossed(model, *start, end, trial.trace)) {
        outcome.axes_crossed = true;
      }
      outcome.peak_penetration = std::max(outcome.peak_penetration, Penetration(model, end));
      start = &end;
    }
    if (!judging_projection) continue;
    if (handler->statistics().num_active_rod_contacts > 0) {
      outcome.collided = true;
      if (first_contact < 0) first_contact = step;
    }
    if (first_contact >= 0 && step > first_contact + window) {
      judging_projection = false;
      continue;
    }
    const std::optional<Crossing> next = Track(
        CrossingsInXz(rod::RodPolyline(model, state, 0), rod::RodPolyline(model, state, 1)),
        *tracked, kSameCrossing);
    if (next && tracked->height > 0 && next->height < 0) {
      outcome.projection_flipped = true;
      if (trial.trace) std::printf("  projection flipped in this step\n");
    }
    tracked = next;
    judging_projection = !outcome.projection_flipped && tracked.has_value();
  }
  return outcome;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> positional;
  TrialOptions base;
  int trace_trial = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (argument == "--outer-iterations" && i + 1 < argc) {
      base.max_num_outer_iterations = std::atoi(argv[++i]);
    } else if (argument == "--substeps" && i + 1 < argc) {
      base.num_substeps = std::atoi(argv[++i]);
    } else if (argument == "--max-substeps" && i + 1 < argc) {
      base.max_substeps = std::atoi(argv[++i]);
    } else if (argument == "--sweeps" && i + 1 < argc) {
      base.num_sweeps = std::atoi(argv[++i]);
    } else if (argument == "--contact-projection" && i + 1 < argc) {
      const std::string name = argv[++i];
      bool known = false;
      for (rod::ContactProjection projection : rod::AllContactProjections()) {
        if (name == rod::ContactProjectionToString(projection)) {
          base.contact_projection = projection;
          known = true;
        }
      }
      if (!known) {
        std::fprintf(stderr,
                     "impact_trials: --contact-projection: unknown value \"%s\" (alternating or "
                     "coupled)\n",
                     name.c_str());
        return 1;
      }
    } else if (argument == "--multiplier-warm-start" && i + 1 < argc) {
      const std::string name = argv[++i];
      bool known = false;
      for (rod::MultiplierWarmStart start : rod::AllMultiplierWarmStarts()) {
        if (name == rod::MultiplierWarmStartToString(start)) {
          base.multiplier_warm_start = start;
          known = true;
        }
      }
      if (!known) {
        std::fprintf(stderr,
                     "impact_trials: --multiplier-warm-start: unknown value \"%s\" (none, "
                     "contacts or all)\n",
                     name.c_str());
        return 1;
      }
    } else if (argument == "--trace" && i + 3 < argc) {
      trace_trial = std::atoi(argv[++i]);
      base.time_step = std::atof(argv[++i]);
      base.radius = std::atof(argv[++i]);
    } else {
      positional.push_back(argument);
    }
  }
  const int trials = positional.size() > 0 ? std::atoi(positional[0].c_str()) : 1000;
  const unsigned seed =
      positional.size() > 1 ? static_cast<unsigned>(std::atoll(positional[1].c_str())) : 20261215u;
  if (trials < 1 || base.max_num_outer_iterations < 1 || base.num_substeps < 1 ||
      base.num_sweeps < 1 || (base.max_substeps != 0 && base.max_substeps <= base.num_substeps) ||
      (trace_trial >= 0 && !(base.time_step > 0 && base.radius > 0))) {
    std::fprintf(stderr,
                 "impact_trials: usage: impact_trials [trials >= 1] [seed] "
                 "[--outer-iterations K >= 1] [--substeps S >= 1] [--max-substeps 0 or M > S] "
                 "[--sweeps W >= 1] "
                 "[--contact-projection alternating|coupled] "
                 "[--multiplier-warm-start none|contacts|all] [--trace TRIAL H R]\n");
    return 1;
  }
  if (trace_trial >= 0) {
    // The same random stream as the table's run at this h and r: skip the earlier trials.
    std::mt19937 random(seed);
    TrialOptions quiet = base;
    for (int t = 0; t < trace_trial; ++t) Trial(random, quiet);
    TrialOptions trace = base;
    trace.trace = true;
    const Outcome outcome = Trial(random, trace);
    std::printf("trial %d: axes crossed %d, projection flipped %d, peak penetration %.4f m\n",
                trace_trial, outcome.axes_crossed, outcome.projection_flipped,
                outcome.peak_penetration);
    return 0;
  }
  std::printf(
      "| h (s) | r (mm) | trials | collided | passed through (axes crossed) | projection flipped "
      "| peak penetration / r | trials above 10%% r | peak length change | unconverged "
      "| not finite | split steps | CPU s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (double time_step : {0.005, 0.01, 0.02}) {
    for (double radius : {0.005, 0.02}) {
      std::mt19937 random(seed);
      TrialOptions options = base;
      options.time_step = time_step;
      options.radius = radius;
      int collided = 0, crossed = 0, flipped = 0, deep = 0, unconverged = 0, not_finite = 0;
      int split_steps = 0;
      const std::clock_t clock_start = std::clock();
      double peak = 0, peak_length_change = 0;
      int longest_trial = -1, deepest_trial = -1;
      std::string first_failures;
      for (int t = 0; t < trials; ++t) {
        const Outcome outcome = Trial(random, options);
        collided += outcome.collided;
        crossed += outcome.axes_crossed;
        flipped += outcome.projection_flipped;
        not_finite += !outcome.finite;
        unconverged += outcome.unconverged;
        split_steps += outcome.split_steps;
        if (outcome.peak_length_change > peak_length_change) {
          peak_length_change = outcome.peak_length_change;
          longest_trial = t;
        }
        if (outcome.peak_penetration / radius > peak) {
          peak = outcome.peak_penetration / radius;
          deepest_trial = t;
        }
        deep += outcome.peak_penetration > kPenetrationBound * radius;
        if (outcome.axes_crossed && crossed <= 5) first_failures += " " + std::to_string(t);
      }
      const double cpu_seconds = static_cast<double>(std::clock() - clock_start) / CLOCKS_PER_SEC;
      std::printf("| %g | %g | %d | %d | %d | %d | %.3f | %d | %.2g | %d | %d | %d | %.1f |\n",
                  time_step, 1e3 * radius, trials, collided, crossed, flipped, peak, deep,
                  peak_length_change, unconverged, not_finite, split_steps, cpu_seconds);
      if (peak_length_change > 1e-3) {
        std::fprintf(stderr, "h = %g s, r = %g m: largest length change %.2g in trial %d (--trace)\n",
                     time_step, radius, peak_length_change, longest_trial);
      }
      if (peak > kPenetrationBound) {
        std::fprintf(stderr, "h = %g s, r = %g m: deepest penetration %.3g r in trial %d (--trace)\n",
                     time_step, radius, peak, deepest_trial);
      }
      if (!first_failures.empty()) {
        std::fprintf(stderr, "h = %g s, r = %g m: axes crossed in trials%s (--trace)\n",
                     time_step, radius, first_failures.c_str());
      }
    }
  }
  return 0;
}
