// Training data for the rod's learned warm start: trajectories of the paper's two
// scenarios (Table 1) simulated with the direct solver, recorded as (input graph, converged
// projection result) samples, and a compact binary file format for them.
//
// Design note. A sample is the first outer iteration of one time step: the input graph is the
// encoding (rod_graph.h, with the data set's RodEncoding) of the state p_0; the edge targets are
// the converged dlambda of that iteration's projection system (the exact solution: block LDL^T
// for a rod, tree LDL^T for a tree, the block Cholesky for a net's loops) in joint order, minus the previous step's converged dlambda when the encoding's target
// is the correction; the node targets are the segment corrections dp = (dx, dphi) that the
// iteration applied (dphi the world rotation vector 2 Im(q_1 conj(q_0))). The network predicts for
// the first outer iteration only (RodLearnedWarmStart's default): later iterations' corrections
// are orders of magnitude smaller and would dominate nothing but the normalisation. With
// record_outer_iterations = kAll every outer iteration k of every step is a sample, in order k =
// 0, 1, ... after each other: the encoding of p_k, the exact solution of iteration k's own
// system, its base guess formed from the earlier steps' iteration-k solutions (the projection(4)
// guess the classical slot k gets at run time), its residual input, and the dp iteration k
// applied (for the last one, read after the step: no later iteration begins). Their right-hand
// sides are 1e-2..1e-4 of the first's, so such data want an output scale per sample
// (RodEncoding::scale_by_residual). With the step target (RodEncoding::predicts_step) a sample
// is still encoded at the first outer iteration (p_0 = p*, its S and b, the residual input from
// the base), but its edge target is the step's final accumulated multipliers less the base (the
// previous step's final ones), read after the step, as the node target is the whole step's dp;
// a trajectory's first step has no base and gives no sample. The target is what the driving
// solver ended with (a loose CG's included), not an exact solve. Optionally
// the sample keeps the projection matrix S itself (its diagonal and upper 6x6 blocks), so that a
// loss can measure the error in the norm CG works in (RodEnergyLoss). Trajectories are independent
// and seeded by (seed, index). With a portable build the data are the same for any thread count;
// with -march=native on AVX-512 machines Eigen's vectorised reductions over 6x6 blocks depend on
// where the blocks lie in memory (address mod 64), so the last bits of helix data can change
// with the thread count or the allocation pattern (bending-rod data were unaffected, checked).
//
// File format (little-endian): the 8 bytes "WSROD02\n"; uint64 length and that many bytes of
// JSON metadata (scenario, counts, seed, command, "rod_encoding", "system_blocks"); uint64 number
// of samples; then per sample int32 n (nodes), int32 m (edges), int32 e (edge inputs, 5, 11 or 17),
// float32 node features (14 x n, column per node), float32 edge features (e x m), int32 senders
// (m), int32 receivers (m), float32 node targets (6 x n), float32 edge targets (6 x m) and, if
// "system_blocks" is true, float64 diagonal blocks (36 x m, column-major 6x6 each) and float64
// upper blocks (36 x (m - 1)); if the metadata's "system_couplings" is true (assemblies: some
// sample has a coupling S_ik with i + 1 < k), then int32 c, c pairs of int32 (i, k) and float64
// blocks S_ik (36 x c). About 4 kB per sample at N = 30 without the blocks, 21 kB with.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gnn/loss.h"
#include "gnn/trainer.h"
#include "rod/rod_graph.h"
#include "rod/rod_simulator.h"

namespace rod {

enum class Scenario { kBendingRod, kHelix };
const char* ScenarioToString(Scenario scenario);
bool ParseScenario(const std::string& name, Scenario* scenario);

/// Draws the rods and junctions of one trajectory's scene (an assembly: a tree, a net) from
/// `random`; false with *error if the draw is invalid. Called from worker threads, so it must not
/// share mutable state. The generators of assemblies live above this library (rod/scene), so the
/// caller (rodsim generate) supplies them.
using AssemblySampler =
    std::function<bool(std::mt19937& random, std::vector<RodDescription>* rods,
                       std::vector<JunctionDescription>* junctions, std::string* error)>;

struct DatasetOptions {
  Scenario scenario = Scenario::kBendingRod;
  /// If set, every trajectory's scene is drawn by it instead of from `scenario`'s Table-1 ranges
  /// (seeded per trajectory as they are); assembly_name and assembly_ranges describe it in the
  /// metadata ("scenario", "ranges").
  AssemblySampler assembly_sampler;
  std::string assembly_name;
  std::string assembly_ranges;
  int num_trajectories = 256;       ///< >= 1.
  int num_steps = 50;               ///< Steps per trajectory, >= 1.
  double time_step_in_seconds = 0.02;
  int outer_iterations = 4;         ///< Of the simulated step, >= 2 (dp needs the second).
  uint64_t seed = 1;
  int num_threads = 2;              ///< Threads over trajectories, >= 1.
  RodEncoding encoding;             ///< Inputs and targets of the samples.
  /// Which outer iterations of each step become samples: the first (the shipped data) or all.
  OuterIterationSet record_outer_iterations = OuterIterationSet::kFirst;
  bool record_system_blocks = false;  ///< Keep S per sample (for RodEnergyLoss).
  /// Empty: the direct solver drives every trajectory (exact states). Otherwise trajectory t is
  /// driven by Jacobi-CG (per_step stopping) at relative tolerance cg_tolerances[t % size], so
  /// the states carry the constraint drift and the previous multipliers the error of a loose
  /// solve, as at run time; the edge targets stay exact (a direct solve of each recorded system),
  /// the node targets are the dp that was applied.
  std::vector<double> cg_tolerances;
  /// Called after every finished trajectory with (done, total); from worker threads, serialised.
  /// With shards, total is the shard's number of trajectories.
  std::function<void(int, int)> progress;
  /// Simulate only shard `shard_index` of `num_shards`: the contiguous trajectories
  /// ShardTrajectories(num_trajectories, shard_index, num_shards), with the same seeds as in the
  /// whole set, so that the shards' samples in shard order are the whole set's (rodsim generate
  /// under mpiexec: one shard per rank). 0 <= shard_index < num_shards <= num_trajectories.
  int shard_index = 0;
  int num_shards = 1;
  bool IsValid(std::string* error) const;
};

/// The projection matrix of one sample: D_j and U_j = S_{j, j+1} (rod/projection_system.h) and,
/// for assemblies, the couplings S_ik of blocks that are not consecutive (junctions).
struct SystemBlocks {
  std::vector<Matrix6> diagonal;
  std::vector<Matrix6> upper;  ///< diagonal.size() - 1 blocks (zero between rods).
  /// S_ik for i + 1 < k (pairs (i, k) and their blocks, same length); empty for chains.
  std::vector<std::pair<int, int>> coupling_pairs;
  std::vector<Matrix6> couplings;
  /// y = S x for x of 6 * diagonal.size() entries.
  void Apply(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y) const;
};

class ProjectionSystem;

/// S's blocks as a data set keeps them: a chain's bands as they are; for any other structure
/// U_j from the couplings of consecutive blocks (zero where they do not couple) and the other
/// couplings in coupling_pairs / couplings. Every block of `system` must have 6 rows.
void RecordSystemBlocks(const ProjectionSystem& system, SystemBlocks* blocks);

/// Samples with what they were made from. `systems` is empty or has one entry per sample.
struct RodDataset {
  gnn::Dataset samples;
  std::vector<SystemBlocks> systems;
  RodEncoding encoding;
  nlohmann::json metadata = nlohmann::json::object();
};

/// Simulates the trajectories into `dataset` (samples in trajectory order; metadata from
/// DatasetMetadata). False with `error` if the options are invalid or a trajectory became
/// non-finite; `dataset` is untouched then.
bool GenerateDataset(const DatasetOptions& options, RodDataset* dataset, std::string* error);

/// The trajectories [first, end) of shard `index` of `count` over `num_trajectories`: contiguous
/// blocks whose sizes differ by at most one, in order.
std::pair<int, int> ShardTrajectories(int num_trajectories, int index, int count);

/// The metadata block describing how a data set was made (the whole set's, whatever the shard).
nlohmann::json DatasetMetadata(const DatasetOptions& options, int num_samples);

/// The gnn normaliser layout of the rod encoding: log10 on the two moduli of the edges.
gnn::Normalizer RodNormalizerLayout(const RodEncoding& encoding = RodEncoding::Paper());

/// Writes the data set; its metadata gets "rod_encoding" and "system_blocks" set.
bool SaveDataset(const std::string& path, const RodDataset& dataset, std::string* error);
/// Reads a data set; every size is checked (file, sample index, what). `dataset` untouched on error.
bool LoadDataset(const std::string& path, RodDataset* dataset, std::string* error);

/// The energy norm of the edge error relative to the zero guess's, the measure of what CG needs:
///   (y - y*)' S (y - y*) / (lambda*' S lambda*)
/// with lambda* the full converged multipliers (the target plus, for the correction target, the
/// previous multipliers in the edge inputs), plus node_weight times the MSE of the node outputs
/// (max-abs normalised, as gnn::MseLoss). Needs the data sets' system blocks; samples are looked
/// up by LossContext (training or validation set, index). 1 means no better than the zero guess.
/// With `logarithmic`, the edge term is log10 of that ratio: the mean is then the geometric mean,
/// which is what CG iteration counts follow (they grow with the log of the initial error), and
/// no single sample whose base guess is already nearly exact dominates. With `jacobi`, the norm
/// is e' diag(S) e: every mode of the Jacobi-scaled S weighs alike, where the energy norm weighs
/// the slow (small-eigenvalue) modes that set CG's iteration count least.
class RodEnergyLoss final : public gnn::Loss {
 public:
  /// Both data sets must outlive the loss; `validation` may be null. False with *error (in
  /// Create) if a set has no system blocks.
  /// With relative_to_base, the denominator is the energy of the base guess's error (the
  /// target's own energy) instead of lambda*' S lambda*: 1 then means no better than the base.
  static std::unique_ptr<RodEnergyLoss> Create(const RodDataset& training,
                                               const RodDataset* validation, double node_weight,
                                               std::string* error, bool relative_to_base = false,
                                               bool logarithmic = false, bool jacobi = false);
  double Evaluate(const gnn::GraphValues& prediction, const gnn::GraphValues& target,
                  const gnn::LossContext& context, gnn::GraphValues* gradient) const override;

 private:
  RodEnergyLoss() = default;
  const RodDataset* training_ = nullptr;
  const RodDataset* validation_ = nullptr;
  std::vector<double> training_energy_, validation_energy_;  // lambda*' S lambda* per sample
  double node_weight_ = 0;
  bool logarithmic_ = false;
  bool jacobi_ = false;  // the Jacobi norm e' diag(S) e instead of e' S e
  void ApplyNorm(const SystemBlocks& system, const Eigen::Ref<const Eigen::VectorXd>& x,
                 Eigen::Ref<Eigen::VectorXd> y) const;
  /// The log loss is log10(ratio + 1e-6): the floor keeps an exact guess finite (and is far
  /// below what float32 outputs reach).
  static constexpr double kLogFloor = 1e-6;
};

}  // namespace rod
