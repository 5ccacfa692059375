// Training data for the rod's learned warm start: simulation with a recording warm start, and the
// binary file format (see the header).
#include "rod/rod_dataset.h"

#include "warmstart/block_cholesky_solver.h"
#include "warmstart/classical_warm_starts.h"
#include "warmstart/enum_names.h"

#include <atomic>
#include <cstring>
#include <limits>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "rod/block_tridiagonal_solver.h"
#include "rod/projection_system.h"
#include "rod/rod_learned_warm_start.h"
#include "rod/tree_ldlt_solver.h"
#include "rod/paper_scenarios.h"

namespace rod {
namespace {

constexpr char kMagic[8] = {'W', 'S', 'R', 'O', 'D', '0', '2', '\n'};

}  // namespace

void RecordSystemBlocks(const ProjectionSystem& system, SystemBlocks* blocks) {
  blocks->diagonal = system.diagonal_blocks();
  blocks->coupling_pairs.clear();
  blocks->couplings.clear();
  if (system.IsBlockTridiagonal()) {
    blocks->upper = system.upper_blocks();
    return;
  }
  const int m = system.num_blocks();
  blocks->upper.assign(m > 0 ? m - 1 : 0, Matrix6::Zero());
  for (int c = 0; c < system.num_couplings(); ++c) {
    const int i = system.coupling_first(c), k = system.coupling_second(c);
    if (k == i + 1) {
      blocks->upper[i] = system.coupling_blocks()[c];
    } else {
      blocks->coupling_pairs.emplace_back(i, k);
      blocks->couplings.push_back(system.coupling_blocks()[c]);
    }
  }
}

namespace {

// Records the first outer iteration of every step: the graph of p_0 and dlambda (and S) when the
// solve of outer iteration 0 is observed (the state behind the system is still p_0 then), dp when
// outer iteration 1 begins (the state is p_1 by then). Keeps each step's dlambda as the next
// step's "previous" for the correction target. Never predicts (the zero guess). With
// record_outer_iterations = kAll, every outer iteration k likewise (dp when k + 1 begins, or in
// FinishStep for the last), each with the base guess of its own history.
class SampleRecorder final : public warmstart::WarmStart {
 public:
  SampleRecorder(const DatasetOptions& options, RodDataset* dataset)
      : options_(options), dataset_(dataset) {
    const int slots =
        options.record_outer_iterations == OuterIterationSet::kAll ? options.outer_iterations : 1;
    step_ = options.encoding.predicts_step();
    for (int k = 0; k < slots; ++k) base_guesses_.emplace_back(options.encoding);
  }
  std::string Name() const override { return "recorder"; }
  /// Completes the last outer iteration's sample once the step is done (its state is the
  /// step's result, p_K, then). The step target's sample is completed here: its edge target is
  /// the step's final multipliers less the base (the previous step's final ones), and those
  /// final multipliers are the next step's base. A step without a base (a trajectory's first)
  /// gives no sample: at run time the first step recalls nothing, so nothing is predicted.
  void FinishStep() {
    if (!step_) {
      CompletePending();
      return;
    }
    if (state_ == nullptr || step_op_ == nullptr) return;
    const Eigen::VectorXd& final_multipliers = state_->multipliers;
    if (has_pending_ && base_.size() == final_multipliers.size()) {
      const int m = static_cast<int>(final_multipliers.size()) / 6;
      const Eigen::VectorXd correction = final_multipliers - base_;
      pending_.targets.edge =
          Eigen::Map<const Eigen::MatrixXd>(correction.data(), 6, m) / pending_scale_;
      CompletePending();
    }
    has_pending_ = false;
    // RodBaseGuess reads only the solution for this target.
    base_guesses_[0].Observe(*step_op_, final_multipliers, final_multipliers);
  }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator&, const warmstart::Vector&,
                      warmstart::Vector*) override {}
  void DoBeginOuterIteration(int outer_iteration) override {
    iteration_ = outer_iteration;
    if (iteration_ == 0) has_pending_ = false;  // a sample never outlives its step
    if (iteration_ >= 1 && !step_) CompletePending();
  }
  // The pending sample's dp: the state moved from p_k (kept with the sample) to p_{k+1}.
  void CompletePending() {
    if (!has_pending_) return;
    const int n = static_cast<int>(positions_.size());
    pending_.targets.node.resize(6, n);
    for (int s = 0; s < n; ++s) {
      const Quaternion relative = state_->orientations[s] * orientations_[s].conjugate();
      const Vector3 rotation = 2.0 * (relative.w() >= 0 ? 1.0 : -1.0) * relative.vec();
      pending_.targets.node.col(s) << state_->positions[s] - positions_[s], rotation;
    }
    dataset_->samples.push_back(std::move(pending_));
    if (options_.record_system_blocks) dataset_->systems.push_back(std::move(pending_system_));
    has_pending_ = false;
  }
  void DoObserveSolution(const warmstart::LinearOperator& op, const warmstart::Vector& rhs,
                         const warmstart::Vector& solution) override {
    const RodStepContext* context = RodContextOf(op);
    if (iteration_ >= static_cast<int>(base_guesses_.size()) || context == nullptr) return;
    RodBaseGuess& base_guess = base_guesses_[static_cast<size_t>(iteration_)];
    // A new sample: its graph is encoded now, from p_k and this system's b and base guess.
    pending_ = gnn::Sample();
    positions_ = context->state->positions;
    orientations_ = context->state->orientations;
    model_ = context->model;
    state_ = context->state;
    has_pending_ = true;
    const int m = static_cast<int>(solution.size()) / 6;
    const auto* system = dynamic_cast<const ProjectionSystem*>(&op);
    // The base for this system, formed from the earlier steps' solutions as at run time; then
    // this solution joins the history, whatever becomes of the sample.
    base_guess.Form(op, rhs, &base_);
    if (!step_) base_guess.Observe(op, rhs, solution);
    if (step_) {
      // The step target: the sample is completed at the step's end (FinishStep), which also
      // extends the base's history; this system is S of the first outer iteration at p*.
      step_op_ = &op;
      pending_.targets.edge.setZero(6, m);
    } else if (options_.cg_tolerances.empty() || system == nullptr) {
      pending_.targets.edge = Eigen::Map<const Eigen::MatrixXd>(solution.data(), 6, m);
    } else {
      // Driven by a loose solve: the target is still the exact solution of this system, from
      // the exact solver "direct" picks for its structure (the chain solver, tree LDL^T without
      // loops, the block Cholesky with them: nets). Without one the sample is dropped.
      exact_.resize(solution.size());
      if (system->IsBlockTridiagonal()) {
        if (!direct_.Factorize(system->diagonal_blocks(), system->upper_blocks())) {
          has_pending_ = false;
          return;
        }
        direct_.SolveFactorized(rhs, &exact_);
      } else {
        exact_.setZero();
        warmstart::StoppingCriteria exact_criteria;
        // The structure is checked once per pattern (a trajectory keeps its junctions).
        if (system != checked_system_ || system->pattern_version() != checked_version_) {
          checked_system_ = system;
          checked_version_ = system->pattern_version();
          loop_free_ = TreeLdltSolver::IsLoopFree(*system);
        }
        warmstart::LinearSolver& exact_solver =
            loop_free_ ? static_cast<warmstart::LinearSolver&>(tree_) : loops_;
        if (exact_solver.Solve(*system, rhs, exact_criteria, &exact_).termination_type !=
            warmstart::TerminationType::kConverged) {
          has_pending_ = false;
          return;
        }
      }
      pending_.targets.edge = Eigen::Map<const Eigen::MatrixXd>(exact_.data(), 6, m);
    }
    // The residual input exactly as RodGraphEncoding computes it at run time (the same function
    // on the same system, rhs and base); zero features if a joint has no rows (a system the
    // run time refuses to encode).
    residual_features_.resize(0);
    if (options_.encoding.residual_input && system != nullptr) {
      std::string unused;
      if (FindJointBlocks(*system, *model_, &joint_blocks_, &unused)) {
        ScaledBaseResidual(*system, rhs, base_, joint_blocks_, &residual_, &residual_features_);
      }
    }
    // The state is still p_0 here (the correction is applied after the solve returns), so this
    // is the graph RodGraphEncoding builds for the same solve.
    const RodGraph graph = EncodeRodGraph(*model_, *state_, options_.encoding, &base_, &rhs,
                                          &residual_features_);
    ToNetworkGraph(graph, &pending_.graph);
    pending_scale_ = graph.output_scale;
    if (!step_ && options_.encoding.has_base_guess() && base_.size() == solution.size()) {
      pending_.targets.edge -= Eigen::Map<const Eigen::MatrixXd>(base_.data(), 6, m);
    }
    if (!step_) pending_.targets.edge /= graph.output_scale;
    if (options_.record_system_blocks) {
      if (system != nullptr) RecordSystemBlocks(*system, &pending_system_);
    }
  }

 private:
  DatasetOptions options_;
  RodDataset* dataset_;
  gnn::Sample pending_;
  SystemBlocks pending_system_;
  std::vector<RodBaseGuess> base_guesses_;  // one history per recorded outer iteration
  warmstart::Vector exact_, base_, residual_;
  Eigen::VectorXd residual_features_;
  std::vector<int> joint_blocks_;
  BlockTridiagonalSolver direct_;
  TreeLdltSolver tree_;
  warmstart::BlockCholeskySolver loops_;  // keeps its analysis while the pattern repeats
  const ProjectionSystem* checked_system_ = nullptr;
  int checked_version_ = -1;
  bool loop_free_ = false;
  std::vector<Vector3> positions_;
  std::vector<Quaternion> orientations_;
  const RodModel* model_ = nullptr;
  const RodState* state_ = nullptr;
  int iteration_ = 0;
  bool has_pending_ = false;
  bool step_ = false;  // the step target (RodEncoding::predicts_step)
  double pending_scale_ = 1.0;  // the pending sample's output scale
  const warmstart::LinearOperator* step_op_ = nullptr;  // the step's first system (step target)
};

bool SimulateTrajectory(const DatasetOptions& options, int index, RodDataset* samples,
                        std::string* error) {
  std::seed_seq seeds{static_cast<uint32_t>(options.seed), static_cast<uint32_t>(options.seed >> 32),
                      static_cast<uint32_t>(index)};
  std::mt19937 random(seeds);
  std::vector<RodDescription> rods;
  std::vector<JunctionDescription> junctions;
  if (options.assembly_sampler) {
    if (!options.assembly_sampler(random, &rods, &junctions, error)) {
      *error = "trajectory " + std::to_string(index) + ": " + *error;
      return false;
    }
  } else {
    rods.push_back(options.scenario == Scenario::kBendingRod
                       ? SampleBendingRod(BendingRodRanges(), random)
                       : SampleHelix(HelixRanges(), random));
  }
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  if (!RodModel::Build(rods, junctions, effects, &model, error)) return false;
  SimulatorOptions simulator_options;
  simulator_options.time_step_in_seconds = options.time_step_in_seconds;
  simulator_options.solver.type = ProjectionSolverType::kDirect;
  simulator_options.solver.outer = FixedOuterIterations(options.outer_iterations);
  if (!options.cg_tolerances.empty()) {
    simulator_options.solver.type = ProjectionSolverType::kConjugateGradient;
    simulator_options.solver.preconditioner = warmstart::PreconditionerType::kJacobi;
    simulator_options.solver.inner.max_num_iterations = 10000;
    simulator_options.solver.inner.relative_tolerance =
        options.cg_tolerances[static_cast<size_t>(index) % options.cg_tolerances.size()];
  }
  auto simulator = RodSimulator::Create(model, simulator_options, error);
  if (simulator == nullptr) return false;
  SampleRecorder recorder(options, samples);
  simulator->set_warm_start(&recorder);
  RodState state = MakeInitialState(model);
  for (int step = 0; step < options.num_steps; ++step) {
    if (!simulator->Step(&state).finite) {
      *error = "trajectory " + std::to_string(index) + " became non-finite at step " +
               std::to_string(step);
      return false;
    }
    recorder.FinishStep();
  }
  return true;
}

template <typename T>
void Write(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
bool Read(std::istream& in, T* value) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(value), sizeof(T)));
}
void WriteFloats(std::ostream& out, const Eigen::MatrixXf& matrix) {
  out.write(reinterpret_cast<const char*>(matrix.data()),
            static_cast<std::streamsize>(sizeof(float) * matrix.size()));
}
bool ReadFloats(std::istream& in, Eigen::MatrixXf* matrix) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(matrix->data()),
                                   static_cast<std::streamsize>(sizeof(float) * matrix->size())));
}

}  // namespace

const char* ScenarioToString(Scenario scenario) {
  return scenario == Scenario::kHelix ? "helix" : "bending_rod";
}

bool ParseScenario(const std::string& name, Scenario* scenario) {
  return warmstart::ParseEnumName(name, {Scenario::kBendingRod, Scenario::kHelix},
                                  ScenarioToString, scenario);
}

bool DatasetOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (num_trajectories < 1) return fail("num_trajectories must be >= 1");
  if (num_steps < 1) return fail("num_steps must be >= 1");
  if (!(time_step_in_seconds > 0)) return fail("time_step must be > 0 s");
  if (outer_iterations < 2) return fail("outer_iterations must be >= 2 (dp needs the second)");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  if (num_shards < 1 || num_shards > num_trajectories) {
    return fail("num_shards = " + std::to_string(num_shards) + " must be in [1, num_trajectories = " +
                std::to_string(num_trajectories) + "]");
  }
  if (shard_index < 0 || shard_index >= num_shards) {
    return fail("shard_index = " + std::to_string(shard_index) + " must be in [0, " +
                std::to_string(num_shards - 1) + "]");
  }
  if (encoding.predicts_step() && record_outer_iterations == OuterIterationSet::kAll) {
    return fail("rod_encoding.target 'step_correction_to_previous' has one sample per step (the "
                "step's final multipliers): record_outer_iterations must be first");
  }
  for (double tolerance : cg_tolerances) {
    if (!(tolerance > 0 && tolerance < 1)) {
      return fail("cg_tolerances: " + std::to_string(tolerance) + " is not in (0, 1)");
    }
  }
  return true;
}

bool GenerateDataset(const DatasetOptions& options, RodDataset* dataset, std::string* error) {
  if (!options.IsValid(error)) return false;
  const auto [first, end] =
      ShardTrajectories(options.num_trajectories, options.shard_index, options.num_shards);
  const int count = end - first;
  std::vector<RodDataset> per_trajectory(count);
  std::vector<std::string> errors(count);
  std::atomic<int> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto worker = [&]() {
    for (int k = next++; k < count; k = next++) {
      SimulateTrajectory(options, first + k, &per_trajectory[k], &errors[k]);
      const int finished = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(finished, count);
      }
    }
  };
  std::vector<std::thread> threads;
  for (int i = 1; i < options.num_threads; ++i) threads.emplace_back(worker);
  worker();
  for (std::thread& thread : threads) thread.join();
  for (int k = 0; k < count; ++k) {
    if (!errors[k].empty()) {
      *error = errors[k];
      return false;
    }
  }
  RodDataset result;
  result.encoding = options.encoding;
  for (RodDataset& trajectory : per_trajectory) {
    if (options.record_system_blocks && trajectory.systems.size() != trajectory.samples.size()) {
      *error = "the projection system was not recorded (the direct solver must see S)";
      return false;
    }
    for (gnn::Sample& sample : trajectory.samples) result.samples.push_back(std::move(sample));
    for (SystemBlocks& system : trajectory.systems) result.systems.push_back(std::move(system));
  }
  result.metadata = DatasetMetadata(options, static_cast<int>(result.samples.size()));
  *dataset = std::move(result);
  return true;
}

std::pair<int, int> ShardTrajectories(int num_trajectories, int index, int count) {
  const auto boundary = [&](int shard) {
    return static_cast<int>(static_cast<int64_t>(num_trajectories) * shard / count);
  };
  return {boundary(index), boundary(index + 1)};
}

nlohmann::json DatasetMetadata(const DatasetOptions& options, int num_samples) {
  const bool assembly = static_cast<bool>(options.assembly_sampler);
  const bool every = options.record_outer_iterations == OuterIterationSet::kAll;
  nlohmann::json metadata = {
      {"scenario", assembly ? options.assembly_name : ScenarioToString(options.scenario)},
      {"trajectories", options.num_trajectories},
      {"steps", options.num_steps},
      {"time_step", options.time_step_in_seconds},
      {"outer_iterations", options.outer_iterations},
      {"seed", options.seed},
      {"samples", num_samples},
      {"rod_encoding", options.encoding.ToJson()},
      {"system_blocks", options.record_system_blocks},
      {"driven_by", options.cg_tolerances.empty()
                        ? nlohmann::json("direct")
                        : nlohmann::json({{"solver", "cg(jacobi), per_step"},
                                          {"tolerances", options.cg_tolerances}})},
      {"sample", std::string(every ? "every outer iteration of each step, in order"
                             : options.encoding.predicts_step()
                                 ? "the first outer iteration's system of each step after the "
                                   "first"
                                 : "first outer iteration of each step") +
                     "; targets: dp per node" +
                     (options.encoding.predicts_step() ? " (the whole step's), " : ", ") +
                     (options.encoding.predicts_step()
                          ? "the step's final lambda minus the previous step's final lambda"
                      : options.encoding.target == RodTarget::kCorrectionToPrevious
                          ? "dlambda minus the previous step's dlambda"
                      : options.encoding.target == RodTarget::kCorrectionToProjection
                          ? "dlambda minus the projection(4) guess"
                      : options.encoding.target == RodTarget::kScaledByRhs
                          ? "dlambda / max|b|"
                          : "dlambda") +
                     (options.encoding.scale_by_residual ? " / max|D^-1 r|" : "") +
                     (options.encoding.predicts_step() ? " per edge (as the step ended)"
                                                       : " per edge (direct solver)")},
      {"ranges", assembly ? options.assembly_ranges
                 : options.scenario == Scenario::kBendingRod
                     ? "paper Table 1: N in 10..55, E = 10^U(4,6) Pa, angle U(0,45) deg, "
                       "length U(1,5) m, r 0.05 m, rho 1000 kg/m^3"
                     : "paper Table 1: N in 45..105, G = 10^U(4,6) Pa, helix radius and "
                       "height U(0.4,0.6) m, windings U(2,3), r 0.05 m, rho 1000 kg/m^3"}};
  // Written only for data of every outer iteration, so that the first's keep their bytes.
  if (every) metadata["recorded_outer_iterations"] = "all";
  return metadata;
}

gnn::Normalizer RodNormalizerLayout(const RodEncoding& encoding) {
  gnn::Normalizer normalizer =
      gnn::Normalizer::Identity(RodGraph::kNodeInputSize, encoding.edge_input_size(),
                                RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize);
  normalizer.edge_inputs[3].log10 = true;  // Young's modulus
  normalizer.edge_inputs[4].log10 = true;  // torsion modulus
  return normalizer;
}

void SystemBlocks::Apply(const Eigen::Ref<const Eigen::VectorXd>& x,
                         Eigen::Ref<Eigen::VectorXd> y) const {
  const int m = static_cast<int>(diagonal.size());
  for (int j = 0; j < m; ++j) {
    Vector6 sum = diagonal[j] * x.segment<6>(6 * j);
    if (j + 1 < m) sum.noalias() += upper[j] * x.segment<6>(6 * j + 6);
    if (j > 0) sum.noalias() += upper[j - 1].transpose() * x.segment<6>(6 * j - 6);
    y.segment<6>(6 * j) = sum;
  }
  for (size_t c = 0; c < couplings.size(); ++c) {
    const auto [i, k] = coupling_pairs[c];
    y.segment<6>(6 * i).noalias() += couplings[c] * x.segment<6>(6 * k);
    y.segment<6>(6 * k).noalias() += couplings[c].transpose() * x.segment<6>(6 * i);
  }
}

bool SaveDataset(const std::string& path, const RodDataset& dataset, std::string* error) {
  const bool with_blocks = !dataset.systems.empty();
  if (with_blocks && dataset.systems.size() != dataset.samples.size()) {
    *error = path + ": " + std::to_string(dataset.systems.size()) + " systems for " +
             std::to_string(dataset.samples.size()) + " samples";
    return false;
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) {
    *error = path + ": cannot open for writing";
    return false;
  }
  out.write(kMagic, sizeof(kMagic));
  nlohmann::json metadata = dataset.metadata.is_object() ? dataset.metadata : nlohmann::json::object();
  metadata["rod_encoding"] = dataset.encoding.ToJson();
  metadata["system_blocks"] = with_blocks;
  // Written only when some sample has them, so chain data sets keep their bytes.
  bool with_couplings = false;
  for (const SystemBlocks& system : dataset.systems) {
    with_couplings = with_couplings || !system.couplings.empty();
  }
  if (with_couplings) {
    metadata["system_couplings"] = true;
  } else {
    metadata.erase("system_couplings");
  }
  const std::string text = metadata.dump();
  Write<uint64_t>(out, text.size());
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  Write<uint64_t>(out, dataset.samples.size());
  for (size_t k = 0; k < dataset.samples.size(); ++k) {
    const gnn::Sample& sample = dataset.samples[k];
    const int32_t n = sample.graph.num_nodes(), m = sample.graph.num_edges();
    const int32_t e = static_cast<int32_t>(sample.graph.edge_features.rows());
    Write(out, n);
    Write(out, m);
    Write(out, e);
    WriteFloats(out, sample.graph.node_features);
    WriteFloats(out, sample.graph.edge_features);
    out.write(reinterpret_cast<const char*>(sample.graph.senders.data()), sizeof(int32_t) * m);
    out.write(reinterpret_cast<const char*>(sample.graph.receivers.data()), sizeof(int32_t) * m);
    WriteFloats(out, sample.targets.node.cast<float>());
    WriteFloats(out, sample.targets.edge.cast<float>());
    if (with_blocks) {
      const SystemBlocks& system = dataset.systems[k];
      for (const Matrix6& block : system.diagonal) Write(out, block);
      for (const Matrix6& block : system.upper) Write(out, block);
      if (with_couplings) {
        Write<int32_t>(out, static_cast<int32_t>(system.couplings.size()));
        for (const auto& [i, k] : system.coupling_pairs) {
          Write<int32_t>(out, i);
          Write<int32_t>(out, k);
        }
        for (const Matrix6& block : system.couplings) Write(out, block);
      }
    }
  }
  if (!out) {
    *error = path + ": write failed";
    return false;
  }
  return true;
}

bool LoadDataset(const std::string& path, RodDataset* dataset, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open the data set";
    return false;
  }
  char magic[sizeof(kMagic)];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    *error = path + ": not a rod data set of this version (bad magic, expected WSROD02; "
                    "regenerate it with rodsim generate)";
    return false;
  }
  uint64_t length = 0, count = 0;
  if (!Read(in, &length) || length > (1u << 20)) {
    *error = path + ": truncated or corrupt metadata length";
    return false;
  }
  std::string text(length, '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(length))) {
    *error = path + ": truncated metadata";
    return false;
  }
  RodDataset loaded;
  loaded.metadata = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (loaded.metadata.is_discarded() || !loaded.metadata.is_object()) {
    *error = path + ": metadata is not a valid JSON object";
    return false;
  }
  std::string encoding_error;
  if (!RodEncoding::FromJson(loaded.metadata.value("rod_encoding", nlohmann::json()),
                             &loaded.encoding, &encoding_error)) {
    *error = path + ": metadata." + encoding_error;
    return false;
  }
  const nlohmann::json blocks_flag = loaded.metadata.value("system_blocks", nlohmann::json(false));
  if (!blocks_flag.is_boolean()) {
    *error = path + ": metadata.system_blocks: expected true or false";
    return false;
  }
  const bool with_blocks = blocks_flag.get<bool>();
  const nlohmann::json couplings_flag =
      loaded.metadata.value("system_couplings", nlohmann::json(false));
  if (!couplings_flag.is_boolean() || (couplings_flag.get<bool>() && !with_blocks)) {
    *error = path + ": metadata.system_couplings: expected true or false, and true only with "
                    "system_blocks";
    return false;
  }
  const bool with_couplings = couplings_flag.get<bool>();
  const int32_t expected_edge_inputs = loaded.encoding.edge_input_size();
  if (!Read(in, &count)) {
    *error = path + ": truncated sample count";
    return false;
  }
  loaded.samples.reserve(count);
  for (uint64_t k = 0; k < count; ++k) {
    int32_t n = 0, m = 0, e = 0;
    const std::string where = path + ": sample " + std::to_string(k);
    if (!Read(in, &n) || !Read(in, &m) || !Read(in, &e) || n < 1 || m < 0 || n > 10'000'000 ||
        m > 10'000'000) {
      *error = where + ": truncated or invalid sizes";
      return false;
    }
    if (e != expected_edge_inputs) {
      *error = where + ": " + std::to_string(e) + " edge inputs, the encoding " +
               loaded.encoding.ToJson().dump() + " has " + std::to_string(expected_edge_inputs);
      return false;
    }
    gnn::Sample sample;
    sample.graph.node_features.resize(RodGraph::kNodeInputSize, n);
    sample.graph.edge_features.resize(e, m);
    sample.graph.senders.resize(m);
    sample.graph.receivers.resize(m);
    Eigen::MatrixXf node_targets(RodGraph::kNodeOutputSize, n),
        edge_targets(RodGraph::kEdgeOutputSize, m);
    bool ok = ReadFloats(in, &sample.graph.node_features) &&
              ReadFloats(in, &sample.graph.edge_features);
    ok = ok && in.read(reinterpret_cast<char*>(sample.graph.senders.data()), sizeof(int32_t) * m);
    ok = ok && in.read(reinterpret_cast<char*>(sample.graph.receivers.data()), sizeof(int32_t) * m);
    ok = ok && ReadFloats(in, &node_targets) && ReadFloats(in, &edge_targets);
    SystemBlocks system;
    if (ok && with_blocks) {
      system.diagonal.resize(m);
      system.upper.resize(m > 0 ? m - 1 : 0);
      for (Matrix6& block : system.diagonal) ok = ok && Read(in, &block);
      for (Matrix6& block : system.upper) ok = ok && Read(in, &block);
    }
    if (ok && with_couplings) {
      int32_t c = -1;
      ok = Read(in, &c) && c >= 0 && c <= 10'000'000;
      if (ok) {
        system.coupling_pairs.resize(c);
        system.couplings.resize(c);
      }
      for (auto& [i, k] : system.coupling_pairs) {
        int32_t first = -1, second = -1;
        ok = ok && Read(in, &first) && Read(in, &second);
        if (ok && !(first >= 0 && first + 1 < second && second < m)) {
          *error = where + ": coupling (" + std::to_string(first) + ", " + std::to_string(second) +
                   ") is not a pair i + 1 < k of blocks in [0, " + std::to_string(m) + ")";
          return false;
        }
        i = first;
        k = second;
      }
      for (Matrix6& block : system.couplings) ok = ok && Read(in, &block);
    }
    if (!ok) {
      *error = where + ": truncated";
      return false;
    }
    for (int j = 0; j < m; ++j) {
      if (sample.graph.senders[j] < 0 || sample.graph.senders[j] >= n ||
          sample.graph.receivers[j] < 0 || sample.graph.receivers[j] >= n) {
        *error = where + ": edge " + std::to_string(j) + " has a node index outside [0, " +
                 std::to_string(n) + ")";
        return false;
      }
    }
    bool finite = sample.graph.node_features.allFinite() &&
                  sample.graph.edge_features.allFinite() && node_targets.allFinite() &&
                  edge_targets.allFinite();
    for (const Matrix6& block : system.diagonal) finite = finite && block.allFinite();
    for (const Matrix6& block : system.upper) finite = finite && block.allFinite();
    for (const Matrix6& block : system.couplings) finite = finite && block.allFinite();
    if (!finite) {
      *error = where + ": contains NaN or inf";
      return false;
    }
    sample.targets.node = node_targets.cast<double>();
    sample.targets.edge = edge_targets.cast<double>();
    loaded.samples.push_back(std::move(sample));
    if (with_blocks) loaded.systems.push_back(std::move(system));
  }
  *dataset = std::move(loaded);
  return true;
}

std::unique_ptr<RodEnergyLoss> RodEnergyLoss::Create(const RodDataset& training,
                                                     const RodDataset* validation,
                                                     double node_weight, std::string* error,
                                                     bool relative_to_base, bool logarithmic,
                                                     bool jacobi) {
  std::unique_ptr<RodEnergyLoss> loss(new RodEnergyLoss());
  loss->logarithmic_ = logarithmic;
  loss->jacobi_ = jacobi;
  loss->training_ = &training;
  loss->validation_ = validation;
  loss->node_weight_ = node_weight;
  auto energies = [&](const RodDataset& set, const char* name, std::vector<double>* out) {
    if (set.systems.size() != set.samples.size()) {
      *error = std::string("the energy loss needs the projection matrices: the ") + name +
               " data set has none (generate it with --system-blocks)";
      return false;
    }
    // Scaled targets are correction / s per sample while the base inputs stay in dlambda's
    // units: lambda* = target + base has no meaning there, the base's own energy does.
    if (set.encoding.scale_by_residual && !relative_to_base) {
      *error = std::string("the ") + name + " data set's targets are scaled per sample "
               "(rod_encoding.scale_by_residual): the energy loss needs the base reference "
               "(--energy-reference base)";
      return false;
    }
    const bool correction = set.encoding.has_base_guess();
    out->resize(set.samples.size());
    for (size_t k = 0; k < set.samples.size(); ++k) {
      const gnn::Sample& sample = set.samples[k];
      const int m = sample.graph.num_edges();
      Eigen::VectorXd full = Eigen::Map<const Eigen::VectorXd>(sample.targets.edge.data(), 6 * m);
      if (correction && !relative_to_base) {
        for (int j = 0; j < m; ++j) {
          full.segment<6>(6 * j) +=
              sample.graph.edge_features.col(j).segment<6>(5).cast<double>();
        }
      }
      Eigen::VectorXd product(6 * m);
      loss->ApplyNorm(set.systems[k], full, product);
      // A sample with no load at all (lambda* = 0) weighs like one whose zero guess is exact.
      (*out)[k] = std::max(full.dot(product), std::numeric_limits<double>::min());
    }
    return true;
  };
  if (!energies(training, "training", &loss->training_energy_)) return nullptr;
  if (validation != nullptr && !energies(*validation, "validation", &loss->validation_energy_)) {
    return nullptr;
  }
  return loss;
}

void RodEnergyLoss::ApplyNorm(const SystemBlocks& system, const Eigen::Ref<const Eigen::VectorXd>& x,
                              Eigen::Ref<Eigen::VectorXd> y) const {
  if (!jacobi_) {
    system.Apply(x, y);
    return;
  }
  for (size_t j = 0; j < system.diagonal.size(); ++j) {
    y.segment<6>(6 * j) = system.diagonal[j].diagonal().cwiseProduct(x.segment<6>(6 * j));
  }
}

double RodEnergyLoss::Evaluate(const gnn::GraphValues& prediction, const gnn::GraphValues& target,
                               const gnn::LossContext& context, gnn::GraphValues* gradient) const {
  const bool validation = context.from_validation_set && validation_ != nullptr;
  const RodDataset& set = validation ? *validation_ : *training_;
  const std::vector<double>& energies = validation ? validation_energy_ : training_energy_;
  const SystemBlocks& system = set.systems.at(static_cast<size_t>(context.sample_index));
  const double energy = energies[static_cast<size_t>(context.sample_index)];
  const int m = static_cast<int>(prediction.edge.cols());
  const Eigen::MatrixXd difference = prediction.edge - target.edge;
  const Eigen::Map<const Eigen::VectorXd> error(difference.data(), 6 * m);
  Eigen::VectorXd product(6 * m);
  ApplyNorm(system, error, product);
  const double ratio = error.dot(product) / energy;
  // log: d log(ratio + floor) / dy = (2 S e / energy) / (ratio + floor).
  const double edge_value = logarithmic_ ? std::log10(ratio + kLogFloor) : ratio;
  const double edge_factor =
      logarithmic_ ? 2.0 / energy / ((ratio + kLogFloor) * std::log(10.0)) : 2.0 / energy;
  gnn::MseLoss node_loss(node_weight_, 0.0);
  const double value = edge_value + node_loss.Evaluate(prediction, target, context, gradient);
  if (gradient != nullptr) {
    gradient->edge = Eigen::Map<const Eigen::MatrixXd>(product.data(), 6, m) * edge_factor;
  }
  return value;
}

}  // namespace rod
