// Checks that inference does no heap allocation once the workspace has seen the largest graph.
// This executable interposes glibc's malloc (which operator new and Eigen's aligned allocator
// both call) with a counting wrapper, so every heap allocation of the process is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>

#include "gnn/graph_network.h"
#include "test_graphs.h"

namespace {
std::atomic<long> num_allocations{0};
}  // namespace

// AddressSanitizer owns malloc itself; under it the counting tests are skipped.
#if defined(__SANITIZE_ADDRESS__)
#define GNN_COUNTS_ALLOCATIONS 0
#else
#define GNN_COUNTS_ALLOCATIONS 1
extern "C" {
void* __libc_malloc(std::size_t size);  // glibc's implementation behind malloc
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* malloc(std::size_t size) {
  num_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  num_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, size);
}
}
#endif

namespace gnn {
namespace {

using testing::MakeChainGraph;
using testing::MakeRandomGraph;

TEST(InferenceWorkspaceTest, TheAllocationCounterSeesEigenAndOperatorNew) {
  if (!GNN_COUNTS_ALLOCATIONS) GTEST_SKIP() << "malloc is owned by AddressSanitizer";
  const long before = num_allocations.load();
  Eigen::MatrixXf matrix(64, 64);
  auto pointer = std::make_unique<int>(3);
  EXPECT_GE(num_allocations.load() - before, 2);
  EXPECT_EQ(*pointer + matrix.rows(), 67);
}

TEST(InferenceWorkspaceTest, PredictDoesNotAllocateAfterWarmUp) {
  if (!GNN_COUNTS_ALLOCATIONS) GTEST_SKIP() << "malloc is owned by AddressSanitizer";
  const GraphNetwork network =
      GraphNetwork::CreateRandom(GraphNetworkConfig::Paper(14, 5, 6, 6), 1);
  const Graph large = MakeChainGraph(3000, 14, 5, 2);
  const Graph small = MakeChainGraph(10, 14, 5, 3);
  InferenceWorkspace workspace;
  GraphOutputs large_outputs, small_outputs;
  network.Predict(large, &workspace, &large_outputs);  // warm-up: sizes the workspace
  network.Predict(small, &workspace, &small_outputs);  // sizes the small outputs
  const long before = num_allocations.load();
  for (int repeat = 0; repeat < 3; ++repeat) {
    network.Predict(large, &workspace, &large_outputs);
    network.Predict(small, &workspace, &small_outputs);
    network.Predict(small, &workspace, &small_outputs, /*reuse_encoded_edges=*/true);
  }
  EXPECT_EQ(num_allocations.load() - before, 0);
}

TEST(InferenceWorkspaceTest, MeanAggregationWithoutResidualsDoesNotAllocateEither) {
  if (!GNN_COUNTS_ALLOCATIONS) GTEST_SKIP() << "malloc is owned by AddressSanitizer";
  GraphNetworkConfig config = GraphNetworkConfig::Paper(3, 2, 2, 1);
  config.aggregation = Aggregation::kMean;
  config.residual = false;
  config.num_mlp_layers = 3;
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 2);
  const Graph graph = MakeRandomGraph(600, 1500, 3, 2, 4);
  InferenceWorkspace workspace;
  workspace.Reserve(config, 600, 1500);
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);
  const long before = num_allocations.load();
  network.Predict(graph, &workspace, &outputs);
  EXPECT_EQ(num_allocations.load() - before, 0);
}

// The fused kernels' other paths: one-layer MLPs (through the scratch tile), tanh and sigmoid
// (applied over a stored tile), widths that are not a multiple of the SIMD width; and the
// reference kernels.
TEST(InferenceWorkspaceTest, EveryKernelPathDoesNotAllocateAfterWarmUp) {
  if (!GNN_COUNTS_ALLOCATIONS) GTEST_SKIP() << "malloc is owned by AddressSanitizer";
  GraphNetworkConfig config = GraphNetworkConfig::Paper(3, 2, 2, 3);
  config.latent_size = 24;
  config.hidden_width = 20;
  for (const int num_mlp_layers : {1, 2}) {
    config.num_mlp_layers = num_mlp_layers;
    config.hidden_activation = Activation::kSigmoid;
    config.latent_activation = Activation::kTanh;
    const GraphNetwork network = GraphNetwork::CreateRandom(config, 5);
    const Graph graph = MakeRandomGraph(500, 1200, 3, 2, 6);
    for (const bool reference : {false, true}) {
      InferenceWorkspace workspace;
      workspace.UseReferenceKernels(reference);
      GraphOutputs outputs;
      network.Predict(graph, &workspace, &outputs);
      const long before = num_allocations.load();
      network.Predict(graph, &workspace, &outputs);
      EXPECT_EQ(num_allocations.load() - before, 0)
          << num_mlp_layers << " layers, reference kernels " << reference;
    }
  }
}

TEST(InferenceWorkspaceTest, MultilevelPredictDoesNotAllocateAfterWarmUpOnTheSameGraph) {
  if (!GNN_COUNTS_ALLOCATIONS) GTEST_SKIP() << "malloc is owned by AddressSanitizer";
  GraphNetworkConfig config = GraphNetworkConfig::Paper(14, 5, 6, 6);
  config.num_blocks = 1;
  config.max_num_levels = 32;
  const GraphNetwork network = GraphNetwork::CreateRandom(config, 3);
  const Graph graph = MakeChainGraph(3000, 14, 5, 4);
  InferenceWorkspace workspace;
  GraphOutputs outputs;
  network.Predict(graph, &workspace, &outputs);  // warm-up: coarsens the graph, sizes the levels
  const long before = num_allocations.load();
  for (int repeat = 0; repeat < 3; ++repeat) {
    network.Predict(graph, &workspace, &outputs);
    network.Predict(graph, &workspace, &outputs, /*reuse_encoded_edges=*/true);
  }
  EXPECT_EQ(num_allocations.load() - before, 0);
}

}  // namespace
}  // namespace gnn
