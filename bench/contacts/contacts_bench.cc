// Broad phase of rod contacts against the number of segments: the hierarchical spatial hash
// (expected linear) and the O(n^2) brute force, on random swept capsules at constant density, so
// that the number of true pairs per segment stays the same at every size; and the whole contact
// stage of a step (detection plus projection) on piles of rods (docs/contacts.md).
#include <cmath>
#include <optional>
#include <string>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "rod/rod_contacts.h"
#include "rod/rod_state.h"
#include "rod/spatial_hash.h"

namespace {

constexpr double kSegmentLength = 0.1;     // m
constexpr double kRadius = 0.01;           // m
constexpr double kMotion = 0.01;           // m, swept displacement per step
constexpr double kSegmentsPerCubicMetre = 1000.0;
constexpr int kSegmentsPerRod = 10;

// n random capsules in a cube of volume n / density, swept by a random motion, grouped into rods
// of kSegmentsPerRod consecutive indices (neighbour exclusion applies), none fixed.
rod::BroadPhaseInput MakeScene(int num_segments) {
  std::mt19937 random(2026);
  const double edge = std::cbrt(num_segments / kSegmentsPerCubicMetre);
  std::uniform_real_distribution<double> position(0.0, edge);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  rod::BroadPhaseInput input;
  input.boxes.reserve(num_segments);
  for (int i = 0; i < num_segments; ++i) {
    const rod::Vector3 centre(position(random), position(random), position(random));
    const rod::Vector3 direction =
        rod::Vector3(unit(random), unit(random), unit(random)).normalized();
    const rod::Vector3 motion = kMotion * rod::Vector3(unit(random), unit(random), unit(random));
    const rod::Vector3 a = centre - 0.5 * kSegmentLength * direction;
    const rod::Vector3 b = centre + 0.5 * kSegmentLength * direction;
    input.boxes.push_back(rod::SweptCapsuleAabb(a, b, a + motion, b + motion, kRadius));
    input.groups.push_back(i / kSegmentsPerRod);
    input.fixed.push_back(0);
  }
  return input;
}

void BM_SpatialHash(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const rod::BroadPhaseInput input = MakeScene(n);
  rod::SpatialHash hash;
  std::vector<rod::CandidatePair> pairs;
  for (auto _ : state) {
    hash.FindCandidatePairs(input, &pairs);
    benchmark::DoNotOptimize(pairs.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["pairs"] = static_cast<double>(pairs.size());
  state.counters["box_tests_per_segment"] = static_cast<double>(hash.num_box_tests()) / n;
}

void BM_BruteForce(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const rod::BroadPhaseInput input = MakeScene(n);
  std::vector<rod::CandidatePair> pairs;
  for (auto _ : state) {
    rod::FindCandidatePairsBruteForce(input, &pairs);
    benchmark::DoNotOptimize(pairs.data());
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["pairs"] = static_cast<double>(pairs.size());
}

BENCHMARK(BM_SpatialHash)
    ->Arg(10)->Arg(100)->Arg(1000)->Arg(10000)->Arg(30000)->Arg(100000)
    ->Unit(benchmark::kMicrosecond);
// The brute force stays under a second per call up to 10,000 segments (30,000 took 3 s).
BENCHMARK(BM_BruteForce)
    ->Arg(10)->Arg(100)->Arg(1000)->Arg(10000)
    ->Unit(benchmark::kMicrosecond);

// The whole contact stage of one step on piles of rods of 20 segments (r = 0.02 m, L = 1 m):
// piles of up to 10 crossed layers of 10 rods, each layer resting on the one below, on a grid of
// piles 1.2 m apart, all pressed in by one step of gravity: GenerateCandidates plus 4 Project
// calls (4 outer iterations), as in scenes/rod_pile.json.
void BM_RodContactHandlerPile(benchmark::State& state) {
  const int num_rods = static_cast<int>(state.range(0));
  constexpr int kRodsPerLayer = 10;
  constexpr int kLayersPerPile = 10;
  std::vector<rod::RodDescription> rods;
  for (int k = 0; k < num_rods; ++k) {
    const int pile = k / (kRodsPerLayer * kLayersPerPile);
    const int layer = (k / kRodsPerLayer) % kLayersPerPile;
    const double y = 0.02 + 0.04 * layer;
    const double pile_x = 1.2 * (pile % 10);
    const double pile_z = 1.2 * (pile / 10);
    const double offset = -0.45 + 0.1 * (k % kRodsPerLayer);
    rod::RodDescription rod;
    rod.num_segments = 20;
    rod.length = 1.0;
    rod.radius = 0.02;
    rod.fixed = rod::FixedEnds::kNone;
    if (layer % 2 == 0) {
      rod.origin = rod::Vector3(pile_x - 0.5, y, pile_z + offset);
      rod.direction = rod::Vector3::UnitX();
    } else {
      rod.origin = rod::Vector3(pile_x + offset, y, pile_z - 0.5);
      rod.direction = rod::Vector3::UnitZ();
    }
    rods.push_back(rod);
  }
  rod::SceneEffects effects;
  effects.gravity = rod::Vector3(0, -9.81, 0);
  rod::RodModel model;
  std::string error;
  if (!rod::RodModel::Build(rods, effects, &model, &error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::optional<rod::GroundOptions> ground = rod::GroundOptions();
  ground->friction = 0.3;
  rod::RodContactOptions rod_contacts;
  rod_contacts.friction = 0.3;
  rod_contacts.thickness_margin = 0.01;
  auto handler = rod::RodContactHandler::Create(ground, rod_contacts, &error);
  const rod::RodState old_state = rod::MakeInitialState(model);
  rod::RodState predicted = old_state;
  constexpr double kTimeStep = 0.01;  // s
  for (rod::Vector3& x : predicted.positions) x.y() -= 9.81 * kTimeStep * kTimeStep;
  rod::RodState working;
  for (auto _ : state) {
    working = predicted;
    handler->GenerateCandidates(model, old_state, predicted);
    for (int j = 0; j < 4; ++j) handler->Project(model, kTimeStep, &working);
    benchmark::DoNotOptimize(working.positions.data());
  }
  state.SetItemsProcessed(state.iterations() * model.num_segments());
  const rod::ContactStatistics& stats = handler->statistics();
  state.counters["segments"] = model.num_segments();
  state.counters["rod_candidates"] = stats.num_rod_candidates;
  state.counters["active_rod_contacts"] = stats.num_active_rod_contacts;
  state.counters["detection_ms"] = 1e3 * stats.detection_seconds;
  state.counters["projection_ms"] = 1e3 * stats.projection_seconds;
}

BENCHMARK(BM_RodContactHandlerPile)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
