// Training data for the rod's learned warm start: simulation with a recording warm start, and the
// binary file format (see the header).
#include "rod/rod_dataset.h"

#include "warmstart/enum_names.h"

#include <atomic>
#include <cstring>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "rod/rod_learned_warm_start.h"
#include "rod/scene.h"

namespace rod {
namespace {

constexpr char kMagic[8] = {'W', 'S', 'R', 'O', 'D', '0', '1', '\n'};

// Records the first outer iteration of every step: the graph of p_0 when the simulator hands over
// the context, dlambda when the solve is observed, dp when the context of iteration 1 shows p_1.
class SampleRecorder final : public warmstart::WarmStart, public RodContextConsumer {
 public:
  explicit SampleRecorder(gnn::Dataset* samples) : samples_(samples) {}
  std::string Name() const override { return "recorder"; }

  void SetRodContext(const RodStepContext& context) override {
    iteration_ = context.outer_iteration;
    if (iteration_ == 0) {
      pending_ = gnn::Sample();
      ToNetworkGraph(EncodeRodGraph(*context.model, *context.state), &pending_.graph);
      positions_ = context.state->positions;
      orientations_ = context.state->orientations;
      has_pending_ = true;
      has_multipliers_ = false;
    } else if (iteration_ == 1 && has_pending_ && has_multipliers_) {
      const int n = static_cast<int>(positions_.size());
      pending_.targets.node.resize(6, n);
      for (int s = 0; s < n; ++s) {
        const Quaternion relative = context.state->orientations[s] * orientations_[s].conjugate();
        const Vector3 rotation = 2.0 * (relative.w() >= 0 ? 1.0 : -1.0) * relative.vec();
        pending_.targets.node.col(s) << context.state->positions[s] - positions_[s], rotation;
      }
      samples_->push_back(std::move(pending_));
      has_pending_ = false;
    }
  }

 protected:
  void DoPredictGuess(const warmstart::LinearOperator&, const warmstart::Vector&,
                      warmstart::Vector*) override {}
  void DoObserveSolution(const warmstart::LinearOperator&, const warmstart::Vector&,
                         const warmstart::Vector& solution) override {
    if (iteration_ != 0 || !has_pending_) return;
    const int m = static_cast<int>(solution.size()) / 6;
    pending_.targets.edge = Eigen::Map<const Eigen::MatrixXd>(solution.data(), 6, m);
    has_multipliers_ = true;
  }

 private:
  gnn::Dataset* samples_;
  gnn::Sample pending_;
  std::vector<Vector3> positions_;
  std::vector<Quaternion> orientations_;
  int iteration_ = 0;
  bool has_pending_ = false;
  bool has_multipliers_ = false;
};

bool SimulateTrajectory(const DatasetOptions& options, int index, gnn::Dataset* samples,
                        std::string* error) {
  std::seed_seq seeds{static_cast<uint32_t>(options.seed), static_cast<uint32_t>(options.seed >> 32),
                      static_cast<uint32_t>(index)};
  std::mt19937 random(seeds);
  const RodDescription rod = options.scenario == Scenario::kBendingRod
                                 ? SampleBendingRod(BendingRodRanges(), random)
                                 : SampleHelix(HelixRanges(), random);
  SceneEffects effects;
  effects.gravity = Vector3(0, -9.81, 0);
  RodModel model;
  if (!RodModel::Build({rod}, effects, &model, error)) return false;
  SimulatorOptions simulator_options;
  simulator_options.time_step_in_seconds = options.time_step_in_seconds;
  simulator_options.solver.type = ProjectionSolverType::kDirect;
  simulator_options.solver.max_num_outer_iterations = options.outer_iterations;
  auto simulator = RodSimulator::Create(model, simulator_options, error);
  if (simulator == nullptr) return false;
  SampleRecorder recorder(samples);
  simulator->set_warm_start(&recorder);
  RodState state = MakeInitialState(model);
  for (int step = 0; step < options.num_steps; ++step) {
    if (!simulator->Step(&state).finite) {
      *error = "trajectory " + std::to_string(index) + " became non-finite at step " +
               std::to_string(step);
      return false;
    }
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
  return true;
}

bool GenerateDataset(const DatasetOptions& options, gnn::Dataset* samples, std::string* error) {
  if (!options.IsValid(error)) return false;
  std::vector<gnn::Dataset> per_trajectory(options.num_trajectories);
  std::vector<std::string> errors(options.num_trajectories);
  std::atomic<int> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto worker = [&]() {
    for (int t = next++; t < options.num_trajectories; t = next++) {
      SimulateTrajectory(options, t, &per_trajectory[t], &errors[t]);
      const int finished = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(finished, options.num_trajectories);
      }
    }
  };
  std::vector<std::thread> threads;
  for (int i = 1; i < options.num_threads; ++i) threads.emplace_back(worker);
  worker();
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < options.num_trajectories; ++t) {
    if (!errors[t].empty()) {
      *error = errors[t];
      return false;
    }
  }
  for (gnn::Dataset& trajectory : per_trajectory) {
    for (gnn::Sample& sample : trajectory) samples->push_back(std::move(sample));
  }
  return true;
}

nlohmann::json DatasetMetadata(const DatasetOptions& options, int num_samples) {
  return {{"scenario", ScenarioToString(options.scenario)},
          {"trajectories", options.num_trajectories},
          {"steps", options.num_steps},
          {"time_step", options.time_step_in_seconds},
          {"outer_iterations", options.outer_iterations},
          {"seed", options.seed},
          {"samples", num_samples},
          {"sample", "first outer iteration of each step; targets: dp per node, dlambda per edge "
                     "(direct solver)"},
          {"ranges", options.scenario == Scenario::kBendingRod
                         ? "paper Table 1: N in 10..55, E = 10^U(4,6) Pa, angle U(0,45) deg, "
                           "length U(1,5) m, r 0.05 m, rho 1000 kg/m^3"
                         : "paper Table 1: N in 45..105, G = 10^U(4,6) Pa, helix radius and "
                           "height U(0.4,0.6) m, windings U(2,3), r 0.05 m, rho 1000 kg/m^3"}};
}

gnn::Normalizer RodNormalizerLayout() {
  gnn::Normalizer normalizer =
      gnn::Normalizer::Identity(RodGraph::kNodeInputSize, RodGraph::kEdgeInputSize,
                                RodGraph::kNodeOutputSize, RodGraph::kEdgeOutputSize);
  normalizer.edge_inputs[3].log10 = true;  // Young's modulus
  normalizer.edge_inputs[4].log10 = true;  // torsion modulus
  return normalizer;
}

bool SaveDataset(const std::string& path, const gnn::Dataset& samples,
                 const nlohmann::json& metadata, std::string* error) {
  std::ofstream out(path, std::ios::binary);
  if (!out) {
    *error = path + ": cannot open for writing";
    return false;
  }
  out.write(kMagic, sizeof(kMagic));
  const std::string text = metadata.dump();
  Write<uint64_t>(out, text.size());
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  Write<uint64_t>(out, samples.size());
  for (const gnn::Sample& sample : samples) {
    const int32_t n = sample.graph.num_nodes(), m = sample.graph.num_edges();
    Write(out, n);
    Write(out, m);
    WriteFloats(out, sample.graph.node_features);
    WriteFloats(out, sample.graph.edge_features);
    out.write(reinterpret_cast<const char*>(sample.graph.senders.data()), sizeof(int32_t) * m);
    out.write(reinterpret_cast<const char*>(sample.graph.receivers.data()), sizeof(int32_t) * m);
    WriteFloats(out, sample.targets.node.cast<float>());
    WriteFloats(out, sample.targets.edge.cast<float>());
  }
  if (!out) {
    *error = path + ": write failed";
    return false;
  }
  return true;
}

bool LoadDataset(const std::string& path, gnn::Dataset* samples, nlohmann::json* metadata,
                 std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open the data set";
    return false;
  }
  char magic[sizeof(kMagic)];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    *error = path + ": not a rod data set (bad magic, expected WSROD01)";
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
  nlohmann::json parsed_metadata = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed_metadata.is_discarded()) {
    *error = path + ": metadata is not valid JSON";
    return false;
  }
  if (!Read(in, &count)) {
    *error = path + ": truncated sample count";
    return false;
  }
  gnn::Dataset loaded;
  loaded.reserve(count);
  for (uint64_t k = 0; k < count; ++k) {
    int32_t n = 0, m = 0;
    const std::string where = path + ": sample " + std::to_string(k);
    if (!Read(in, &n) || !Read(in, &m) || n < 1 || m < 0 || n > 10'000'000 || m > 10'000'000) {
      *error = where + ": truncated or invalid sizes";
      return false;
    }
    gnn::Sample sample;
    sample.graph.node_features.resize(RodGraph::kNodeInputSize, n);
    sample.graph.edge_features.resize(RodGraph::kEdgeInputSize, m);
    sample.graph.senders.resize(m);
    sample.graph.receivers.resize(m);
    Eigen::MatrixXf node_targets(RodGraph::kNodeOutputSize, n),
        edge_targets(RodGraph::kEdgeOutputSize, m);
    bool ok = ReadFloats(in, &sample.graph.node_features) &&
              ReadFloats(in, &sample.graph.edge_features);
    ok = ok && in.read(reinterpret_cast<char*>(sample.graph.senders.data()), sizeof(int32_t) * m);
    ok = ok && in.read(reinterpret_cast<char*>(sample.graph.receivers.data()), sizeof(int32_t) * m);
    ok = ok && ReadFloats(in, &node_targets) && ReadFloats(in, &edge_targets);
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
    if (!sample.graph.node_features.allFinite() || !sample.graph.edge_features.allFinite() ||
        !node_targets.allFinite() || !edge_targets.allFinite()) {
      *error = where + ": contains NaN or inf";
      return false;
    }
    sample.targets.node = node_targets.cast<double>();
    sample.targets.edge = edge_targets.cast<double>();
    loaded.push_back(std::move(sample));
  }
  *samples = std::move(loaded);
  if (metadata != nullptr) *metadata = std::move(parsed_metadata);
  return true;
}

}  // namespace rod
