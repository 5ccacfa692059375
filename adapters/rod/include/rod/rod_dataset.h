// Training data for the rod's learned warm start (issue 5): trajectories of the paper's two
// scenarios (Table 1) simulated with the direct solver, recorded as (input graph, converged
// projection result) samples, and a compact binary file format for them.
//
// Design note. A sample is the first outer iteration of one time step: the input graph is the
// paper's encoding of the state p_0 (rod_graph.h); the edge targets are the converged dlambda of
// that iteration's projection system (direct block LDL^T, the exact solution) in joint order; the
// node targets are the segment corrections dp = (dx, dphi) that the iteration applied (dphi the
// world rotation vector 2 Im(q_1 conj(q_0))). The network predicts for the first outer iteration
// only (RodLearnedWarmStart's default): later iterations' corrections are orders of magnitude
// smaller and would dominate nothing but the normalisation. Trajectories are independent and
// seeded by (seed, index), so the data are the same for any thread count.
//
// File format (little-endian): the 8 bytes "WSROD01\n"; uint64 length and that many bytes of
// JSON metadata (scenario, counts, seed, command); uint64 number of samples; then per sample
// int32 n (nodes), int32 m (edges), float32 node features (14 x n, column per node), float32 edge
// features (5 x m), int32 senders (m), int32 receivers (m), float32 node targets (6 x n), float32
// edge targets (6 x m). About 4 kB per sample at N = 30.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "gnn/trainer.h"
#include "rod/rod_graph.h"
#include "rod/rod_simulator.h"

namespace rod {

enum class Scenario { kBendingRod, kHelix };
const char* ScenarioToString(Scenario scenario);
bool ParseScenario(const std::string& name, Scenario* scenario);

struct DatasetOptions {
  Scenario scenario = Scenario::kBendingRod;
  int num_trajectories = 256;       ///< >= 1.
  int num_steps = 50;               ///< Steps per trajectory, >= 1.
  double time_step_in_seconds = 0.02;
  int outer_iterations = 4;         ///< Of the simulated step, >= 2 (dp needs the second).
  uint64_t seed = 1;
  int num_threads = 2;              ///< Threads over trajectories, >= 1.
  /// Called after every finished trajectory with (done, total); from worker threads, serialised.
  std::function<void(int, int)> progress;
  bool IsValid(std::string* error) const;
};

/// Simulates the trajectories and appends their samples to `samples` in trajectory order.
/// False with `error` if the options are invalid or a trajectory became non-finite.
bool GenerateDataset(const DatasetOptions& options, gnn::Dataset* samples, std::string* error);

/// The metadata block describing how a data set was made.
nlohmann::json DatasetMetadata(const DatasetOptions& options, int num_samples);

/// The gnn normaliser layout of the rod encoding: log10 on the two moduli of the edges.
gnn::Normalizer RodNormalizerLayout();

bool SaveDataset(const std::string& path, const gnn::Dataset& samples,
                 const nlohmann::json& metadata, std::string* error);
/// Reads a data set; every size is checked (file, sample index, what). `samples` untouched on error.
bool LoadDataset(const std::string& path, gnn::Dataset* samples, nlohmann::json* metadata,
                 std::string* error);

}  // namespace rod
