// Inference time of the paper's graph network (3 blocks, 2-layer MLPs, width 32; rod feature
// sizes 14/5 in, 6/6 out) on chain graphs of 10..10000 nodes with the fused and the reference
// kernels, narrower and shallower variants, its FLOP rate, and the rate of a
// plain small float GEMM (32x32 times 32xn, 32x96 times 96xn) as this machine's practical peak;
// and the multilevel network against it per node on chains and grids of 100..10000 nodes.
#include <benchmark/benchmark.h>
#include <immintrin.h>

#include <Eigen/Core>
#include <random>

#include "gnn/backpropagation.h"
#include "gnn/graph.h"
#include "gnn/graph_hierarchy.h"
#include "gnn/graph_network.h"
#include "gnn/trainer.h"

namespace gnn {
namespace {

Graph MakeChain(int num_nodes) {
  std::mt19937_64 engine(1);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  Graph graph;
  graph.node_features.resize(14, num_nodes);
  graph.edge_features.resize(5, num_nodes - 1);
  for (Eigen::Index i = 0; i < graph.node_features.size(); ++i) {
    graph.node_features.data()[i] = uniform(engine);
  }
  for (Eigen::Index i = 0; i < graph.edge_features.size(); ++i) {
    graph.edge_features.data()[i] = uniform(engine);
  }
  for (int j = 0; j + 1 < num_nodes; ++j) {
    graph.senders.push_back(j);
    graph.receivers.push_back(j + 1);
  }
  return graph;
}

// reference: the first implementation's kernels (InferenceWorkspace::UseReferenceKernels), so that
// one run measures both.
void RunInference(benchmark::State& state, bool reuse_encoded_edges, bool reference = false) {
  const int num_nodes = static_cast<int>(state.range(0));
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 7);
  const Graph graph = MakeChain(num_nodes);
  InferenceWorkspace workspace;
  workspace.UseReferenceKernels(reference);
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);  // warm-up: sizes the workspace
  for (auto _ : state) {
    network.Predict(graph, &workspace, &outputs, reuse_encoded_edges);
    benchmark::DoNotOptimize(outputs.node.data());
    benchmark::ClobberMemory();
  }
  const int64_t flops = CountInferenceFlops(config, num_nodes, num_nodes - 1);
  state.SetItemsProcessed(state.iterations() * num_nodes);
  state.counters["FLOP/s"] =
      benchmark::Counter(static_cast<double>(flops), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time/node"] = benchmark::Counter(
      static_cast<double>(num_nodes),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// A width x height grid, nodes row by row, one edge per neighbour pair (right and down), as the
// rod's graph has one edge per joint.
Graph MakeGrid(int width, int height) {
  Graph graph = MakeChain(width * height);
  graph.senders.clear();
  graph.receivers.clear();
  for (int row = 0; row < height; ++row) {
    for (int column = 0; column < width; ++column) {
      const int i = row * width + column;
      if (column + 1 < width) {
        graph.senders.push_back(i);
        graph.receivers.push_back(i + 1);
      }
      if (row + 1 < height) {
        graph.senders.push_back(i);
        graph.receivers.push_back(i + width);
      }
    }
  }
  std::mt19937_64 engine(2);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  graph.edge_features.resize(5, static_cast<Eigen::Index>(graph.senders.size()));
  for (Eigen::Index i = 0; i < graph.edge_features.size(); ++i) {
    graph.edge_features.data()[i] = uniform(engine);
  }
  return graph;
}

// The multilevel network of the benchmark: one block on the graph, one coarse and one up block per
// level, coarsening down to 4 nodes; otherwise the paper's sizes.
GraphNetworkConfig MultilevelConfig() {
  GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  config.num_blocks = 1;
  config.max_num_levels = kMaxNumLevels;
  config.min_coarse_nodes = 4;
  config.num_level_blocks = 1;
  return config;
}

// range(0): 0 chain, 1 grid (floor(sqrt(n)) wide, n / width high); range(1): about n nodes;
// range(2): 0 the paper's single-level network, 1 the multilevel one; range(3): 0 the fused
// kernels, 1 the reference kernels (UseReferenceKernels). The counter time/node is the
// number to compare; levels is the depth of the graph's hierarchy, parameters the weights and
// biases.
void BM_InferencePerNode(benchmark::State& state) {
  const bool grid = state.range(0) == 1;
  const int size = static_cast<int>(state.range(1));
  const bool multilevel = state.range(2) == 1;
  const GraphNetworkConfig config =
      multilevel ? MultilevelConfig() : GraphNetworkConfig::Paper(14, 5, 6, 6);
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 7);
  int width = 1;
  while ((width + 1) * (width + 1) <= size) ++width;
  const Graph graph = grid ? MakeGrid(width, size / width) : MakeChain(size);
  InferenceWorkspace workspace;
  workspace.UseReferenceKernels(state.range(3) == 1);
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);  // warm-up: sizes the workspace, coarsens
  for (auto _ : state) {
    network.Predict(graph, &workspace, &outputs);
    benchmark::DoNotOptimize(outputs.node.data());
    benchmark::ClobberMemory();
  }
  GraphHierarchy hierarchy;
  BuildGraphHierarchy(graph.num_nodes(), graph.senders, graph.receivers,
                      {config.max_num_levels, config.min_coarse_nodes}, &hierarchy);
  const int64_t flops =
      CountInferenceFlops(config, graph.num_nodes(), graph.num_edges(), &hierarchy);
  state.counters["nodes"] = graph.num_nodes();
  state.counters["levels"] = hierarchy.depth();
  state.counters["parameters"] = static_cast<double>(network.parameters().NumScalars());
  state.counters["FLOP/s"] =
      benchmark::Counter(static_cast<double>(flops), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time/node"] = benchmark::Counter(
      static_cast<double>(graph.num_nodes()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// Coarsening alone (what a structure change costs the multilevel network), on the same graphs.
void BM_BuildGraphHierarchy(benchmark::State& state) {
  const bool grid = state.range(0) == 1;
  const int size = static_cast<int>(state.range(1));
  int width = 1;
  while ((width + 1) * (width + 1) <= size) ++width;
  const Graph graph = grid ? MakeGrid(width, size / width) : MakeChain(size);
  GraphHierarchy hierarchy;
  for (auto _ : state) {
    BuildGraphHierarchy(graph.num_nodes(), graph.senders, graph.receivers, {kMaxNumLevels, 4},
                        &hierarchy);
    benchmark::DoNotOptimize(hierarchy.levels.data());
  }
  state.counters["time/node"] = benchmark::Counter(
      static_cast<double>(graph.num_nodes()),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_Inference(benchmark::State& state) { RunInference(state, false); }
void BM_InferenceCachedEdges(benchmark::State& state) { RunInference(state, true); }
void BM_InferenceReference(benchmark::State& state) { RunInference(state, false, true); }

// The time side of the accuracy-time front: the paper's network with other widths (latent size
// = hidden width = range(1)) and block counts (range(2)) on a chain of range(0) nodes, fused
// kernels. The accuracy side (trained on the rod's data): scripts/pareto_front.sh.
void BM_InferenceArchitecture(benchmark::State& state) {
  const int num_nodes = static_cast<int>(state.range(0));
  GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  config.latent_size = static_cast<int>(state.range(1));
  config.hidden_width = static_cast<int>(state.range(1));
  config.num_blocks = static_cast<int>(state.range(2));
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 7);
  const Graph graph = MakeChain(num_nodes);
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);
  for (auto _ : state) {
    network.Predict(graph, &workspace, &outputs);
    benchmark::DoNotOptimize(outputs.node.data());
    benchmark::ClobberMemory();
  }
  state.counters["parameters"] = static_cast<double>(network.parameters().NumScalars());
  state.counters["FLOP/s"] = benchmark::Counter(
      static_cast<double>(CountInferenceFlops(config, num_nodes, num_nodes - 1)),
      benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time/node"] = benchmark::Counter(
      static_cast<double>(num_nodes),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// A batch of 16 chains of 30 nodes, as one concatenated graph.
void BM_InferenceBatch16(benchmark::State& state) {
  const int num_nodes = static_cast<int>(state.range(0));
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 7);
  std::vector<Graph> graphs(16, MakeChain(num_nodes));
  std::vector<const Graph*> pointers;
  for (const Graph& graph : graphs) pointers.push_back(&graph);
  Graph batch;
  GraphBatchIndex index;
  BatchGraphs(pointers, &batch, &index, nullptr);
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network.Predict(batch, &workspace, &outputs);
  for (auto _ : state) {
    network.Predict(batch, &workspace, &outputs);
    benchmark::DoNotOptimize(outputs.node.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * batch.num_nodes());
  state.counters["FLOP/s"] = benchmark::Counter(
      static_cast<double>(CountInferenceFlops(config, batch.num_nodes(), batch.num_edges())),
      benchmark::Counter::kIsIterationInvariantRate);
}

// Forward pass, loss and backward pass of one sample in double (the training pass), paper
// architecture, chain of n nodes.
void BM_LossAndGradient(benchmark::State& state) {
  const int num_nodes = static_cast<int>(state.range(0));
  const GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  const GraphNetworkParameters<double> parameters = InitializeParameters(config, 7);
  const Normalizer normalizer = Normalizer::Identity(14, 5, 6, 6);
  const Graph graph = MakeChain(num_nodes);
  const GraphValues targets{Eigen::MatrixXd::Random(6, num_nodes),
                            Eigen::MatrixXd::Random(6, num_nodes - 1)};
  GraphNetworkParameters<double> gradient = ZeroParameters(config);
  TrainingWorkspace workspace;
  const MseLoss loss;
  for (auto _ : state) {
    const double value = EvaluateLossAndGradient(config, parameters, normalizer, graph, targets,
                                                 loss, LossContext{}, &gradient, &workspace);
    benchmark::DoNotOptimize(value);
  }
  state.SetItemsProcessed(state.iterations() * num_nodes);
  // Forward + backward is about 3x the forward multiply-adds.
  state.counters["FLOP/s"] = benchmark::Counter(
      3.0 * static_cast<double>(CountInferenceFlops(config, num_nodes, num_nodes - 1)),
      benchmark::Counter::kIsIterationInvariantRate);
}

// Training epochs through the Trainer: 64 chains of n nodes, mini-batches of 16, 4 epochs per
// run, on 1 or 2 threads. Items are sample gradient evaluations.
void BM_TrainingEpochs(benchmark::State& state) {
  const int num_nodes = static_cast<int>(state.range(0));
  const int num_threads = static_cast<int>(state.range(1));
  constexpr int kNumSamples = 64;
  constexpr int kNumEpochs = 4;
  Dataset samples;
  for (int s = 0; s < kNumSamples; ++s) {
    Sample sample;
    sample.graph = MakeChain(num_nodes);
    sample.targets.node = Eigen::MatrixXd::Random(6, num_nodes);
    sample.targets.edge = Eigen::MatrixXd::Random(6, num_nodes - 1);
    samples.push_back(std::move(sample));
  }
  GraphNetwork network = GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(14, 5, 6, 6), 7);
  TrainerOptions options;
  options.max_num_epochs = kNumEpochs;
  options.batch_size = 16;
  options.num_threads = num_threads;
  const Trainer trainer(options);
  const MseLoss loss;
  for (auto _ : state) {
    const TrainingSummary summary = trainer.Train(samples, nullptr, loss, &network);
    benchmark::DoNotOptimize(summary.best_loss);
  }
  state.SetItemsProcessed(state.iterations() * kNumSamples * kNumEpochs);
}

// The practical peak: one Eigen float GEMM rows x depth times depth x n, in chunks of 256
// columns as the inference does, into a preallocated result.
void RunGemm(benchmark::State& state, int rows, int depth) {
  const int columns = static_cast<int>(state.range(0));
  const Eigen::MatrixXf weight = Eigen::MatrixXf::Random(rows, depth);
  const Eigen::MatrixXf input = Eigen::MatrixXf::Random(depth, columns);
  Eigen::MatrixXf output(rows, columns);
  for (auto _ : state) {
    for (int first = 0; first < columns; first += kChunkColumns) {
      const int count = std::min(kChunkColumns, columns - first);
      output.middleCols(first, count).noalias() = weight * input.middleCols(first, count);
    }
    benchmark::DoNotOptimize(output.data());
    benchmark::ClobberMemory();
  }
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * rows * depth * columns,
                                                benchmark::Counter::kIsIterationInvariantRate);
}

// The core's peak: independent register-resident fused multiply-adds (16 accumulators hide the
// FMA latency), widest vectors the build enables.
void BM_FmaPeak(benchmark::State& state) {
  constexpr int kNumIterations = 4096;
#if defined(__AVX512F__)
  using Vector = __m512;
  constexpr int kLanes = 16;
  auto fma = [](Vector a, Vector b, Vector c) { return _mm512_fmadd_ps(a, b, c); };
  auto splat = [](float x) { return _mm512_set1_ps(x); };
#elif defined(__FMA__)
  using Vector = __m256;
  constexpr int kLanes = 8;
  auto fma = [](Vector a, Vector b, Vector c) { return _mm256_fmadd_ps(a, b, c); };
  auto splat = [](float x) { return _mm256_set1_ps(x); };
#else
  using Vector = float;
  constexpr int kLanes = 1;
  auto fma = [](Vector a, Vector b, Vector c) { return a * b + c; };
  auto splat = [](float x) { return x; };
#endif
  constexpr int kNumAccumulators = 16;
  for (auto _ : state) {
    Vector accumulators[kNumAccumulators];
    for (int a = 0; a < kNumAccumulators; ++a) accumulators[a] = splat(0.001f * a);
    const Vector x = splat(0.999f);
    const Vector y = splat(0.0001f);
    for (int i = 0; i < kNumIterations; ++i) {
      for (int a = 0; a < kNumAccumulators; ++a) accumulators[a] = fma(accumulators[a], x, y);
    }
    for (int a = 0; a < kNumAccumulators; ++a) benchmark::DoNotOptimize(accumulators[a]);
  }
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * kLanes * kNumAccumulators * kNumIterations,
                                                benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Gemm32x32(benchmark::State& state) { RunGemm(state, 32, 32); }
void BM_Gemm32x96(benchmark::State& state) { RunGemm(state, 32, 96); }

BENCHMARK(BM_Inference)->Arg(10)->Arg(30)->Arg(100)->Arg(300)->Arg(1000)->Arg(3000)->Arg(10000);
BENCHMARK(BM_InferenceReference)
    ->Arg(10)
    ->Arg(30)
    ->Arg(100)
    ->Arg(300)
    ->Arg(1000)
    ->Arg(3000)
    ->Arg(10000);
BENCHMARK(BM_InferenceCachedEdges)->Arg(10)->Arg(100)->Arg(1000)->Arg(10000);
BENCHMARK(BM_InferenceBatch16)->Arg(30)->Arg(100);
BENCHMARK(BM_InferenceArchitecture)->ArgsProduct({{1000}, {16, 24, 32}, {1, 2, 3}});
BENCHMARK(BM_InferencePerNode)->ArgsProduct({{0, 1}, {100, 1000, 10000}, {0, 1}, {0, 1}});
BENCHMARK(BM_BuildGraphHierarchy)->ArgsProduct({{0, 1}, {100, 1000, 10000}});
BENCHMARK(BM_LossAndGradient)->Arg(30)->Arg(100)->Arg(1000);
BENCHMARK(BM_TrainingEpochs)
    ->Args({30, 1})
    ->Args({30, 2})
    ->Args({100, 1})
    ->Args({100, 2})
    ->UseRealTime();
BENCHMARK(BM_FmaPeak);
BENCHMARK(BM_Gemm32x32)->Arg(10)->Arg(100)->Arg(256)->Arg(1000)->Arg(10000);
BENCHMARK(BM_Gemm32x96)->Arg(256)->Arg(1000)->Arg(10000);

}  // namespace
}  // namespace gnn

BENCHMARK_MAIN();
