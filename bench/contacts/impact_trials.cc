// Randomised fast impacts between two free rods: how often one passes through the other.
// Prints a Markdown table per time step and radius (docs/contacts.md, "Fast impacts").
//
// Each trial: rods A and B (N = 10, L = 1 m, E = 1e6 Pa, r = 5 mm or 20 mm) crossing in the x-z
// plane at 5 to 90 degrees, B 0.3 m above A, approaching along y at 1 to 30 m/s with both moving
// (a random share of the speed each, plus a lateral drift of B up to 1 m/s), rod-rod contacts
// with the default options, the default outer loop (tolerance 1e-5, cap 25), no gravity.
// Passing through: the crossing of the two rods' projections along y, followed from step to step
// (the nearest crossing within 0.2 m along both rods), has B's height over A change from positive
// to negative; judged until a few steps after the first contact (later the rods tumble and wrap
// together, and a crossing of their projections is no longer where they touch). The table's
// "collided" counts trials in which a rod-rod contact pushed while they were judged.
//
// Usage: impact_trials [trials per time step, default 1000] [seed, default 20261215]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "rod/rod_contacts.h"
#include "rod/rod_simulator.h"

namespace {

using rod::Vector3;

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

rod::RodDescription Rod(const Vector3& origin, const Vector3& direction, double radius,
                        const Vector3& velocity) {
  rod::RodDescription rod;
  rod.num_segments = 10;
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
  bool passed = false;
  bool finite = true;
};

Outcome Trial(std::mt19937& random, double time_step, double radius) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double angle = (5.0 + 85.0 * unit(random)) * std::numbers::pi / 180.0;
  const double speed = 1.0 + 29.0 * unit(random);
  const double share = unit(random);
  const Vector3 offset(0.5 * (unit(random) - 0.5), 0.0, 0.5 * (unit(random) - 0.5));
  const Vector3 drift(2.0 * (unit(random) - 0.5), 0.0, 2.0 * (unit(random) - 0.5));
  const Vector3 direction_b(std::cos(angle), 0.0, std::sin(angle));
  const std::vector<rod::RodDescription> rods = {
      Rod(Vector3(-0.5, 0, 0), Vector3::UnitX(), radius, Vector3(0, share * speed, 0)),
      Rod(offset + Vector3(0, 0.3, 0) - 0.5 * direction_b, direction_b, radius,
          Vector3(0, -(1.0 - share) * speed, 0) + drift)};
  rod::RodModel model;
  std::string error;
  rod::SimulatorOptions options;
  options.time_step_in_seconds = time_step;
  options.solver.type = rod::ProjectionSolverType::kDirect;
  auto handler = rod::RodContactHandler::Create(std::nullopt, rod::RodContactOptions(), &error);
  if (!rod::RodModel::Build(rods, rod::SceneEffects(), &model, &error) || handler == nullptr) {
    std::fprintf(stderr, "impact_trials: %s\n", error.c_str());
    std::exit(1);
  }
  auto simulator = rod::RodSimulator::Create(model, options, &error);
  if (simulator == nullptr) {
    std::fprintf(stderr, "impact_trials: %s\n", error.c_str());
    std::exit(1);
  }
  simulator->set_contact_handler(handler.get());
  rod::RodState state = rod::MakeInitialState(model);
  const int num_steps = static_cast<int>(std::ceil(0.3 / time_step));
  const int window = std::max(3, static_cast<int>(std::ceil(0.02 / time_step)));
  constexpr double kSameCrossing = 0.2;  // m: how far a crossing may move along a rod per step
  Outcome outcome;
  // The crossing of the two rods' projections at the start (the trials are built to cross once),
  // followed from step to step; passing through is its height changing sign.
  const std::vector<Crossing> initial =
      CrossingsInXz(rod::RodPolyline(model, state, 0), rod::RodPolyline(model, state, 1));
  std::optional<Crossing> tracked;
  if (initial.size() == 1) tracked = initial[0];
  int first_contact = -1;
  for (int step = 0; step < num_steps && !outcome.passed && tracked; ++step) {
    if (!simulator->Step(&state).finite) {
      outcome.finite = false;
      break;
    }
    if (handler->statistics().num_active_rod_contacts > 0) {
      outcome.collided = true;
      if (first_contact < 0) first_contact = step;
    }
    if (first_contact >= 0 && step > first_contact + window) break;
    const std::optional<Crossing> next = Track(
        CrossingsInXz(rod::RodPolyline(model, state, 0), rod::RodPolyline(model, state, 1)),
        *tracked, kSameCrossing);
    outcome.passed = next && tracked->height > 0 && next->height < 0;
    tracked = next;
  }
  return outcome;
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 1000;
  const unsigned seed = argc > 2 ? static_cast<unsigned>(std::atoll(argv[2])) : 20261215u;
  if (trials < 1) {
    std::fprintf(stderr, "impact_trials: trials must be >= 1, got '%s'\n", argv[1]);
    return 1;
  }
  std::printf("| h (s) | r (mm) | trials | collided | passed through | not finite |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (double time_step : {0.005, 0.01, 0.02}) {
    for (double radius : {0.005, 0.02}) {
      std::mt19937 random(seed);
      int collided = 0, passed = 0, not_finite = 0;
      for (int t = 0; t < trials; ++t) {
        const Outcome outcome = Trial(random, time_step, radius);
        collided += outcome.collided;
        passed += outcome.passed;
        not_finite += !outcome.finite;
      }
      std::printf("| %g | %g | %d | %d | %d | %d |\n", time_step, 1e3 * radius, trials, collided,
                  passed, not_finite);
    }
  }
  return 0;
}
