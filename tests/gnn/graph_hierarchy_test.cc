// Tests of the graph coarsening: the invariants of every level on chains, grids, random multigraphs
// and stars; the stopping rules; heavy-edge matching making square cells on a grid; determinism and
// the structure-keyed cache.
#include "gnn/graph_hierarchy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>

#include "test_graphs.h"

namespace gnn {
namespace {

using testing::MakeChainGraph;
using testing::MakeRandomGraph;

// More levels than any graph of these tests can have: only the size rules stop the coarsening.
constexpr int kUnlimited = 32;

struct Edges {
  int num_nodes = 0;
  std::vector<int> senders;
  std::vector<int> receivers;
};

Edges ChainEdges(int n) {
  const Graph graph = MakeChainGraph(n, 1, 1, 1);
  return {n, graph.senders, graph.receivers};
}

// A width x height grid with both directions of every neighbour pair, nodes row by row.
Edges GridEdges(int width, int height) {
  Edges edges{width * height, {}, {}};
  auto add = [&edges](int a, int b) {
    edges.senders.insert(edges.senders.end(), {a, b});
    edges.receivers.insert(edges.receivers.end(), {b, a});
  };
  for (int row = 0; row < height; ++row) {
    for (int column = 0; column < width; ++column) {
      const int i = row * width + column;
      if (column + 1 < width) add(i, i + 1);
      if (row + 1 < height) add(i, i + width);
    }
  }
  return edges;
}

// Checks every documented invariant of `level` against the finer level's edges.
void ExpectValidLevel(const CoarseLevel& level, int finer_nodes, const std::vector<int>& senders,
                      const std::vector<int>& receivers) {
  ASSERT_EQ(static_cast<int>(level.parent.size()), finer_nodes);
  ASSERT_EQ(static_cast<int>(level.num_children.size()), level.num_nodes);
  std::vector<int> children(level.num_nodes, 0);
  std::vector<std::vector<int>> members(level.num_nodes);
  for (int i = 0; i < finer_nodes; ++i) {
    ASSERT_GE(level.parent[i], 0);
    ASSERT_LT(level.parent[i], level.num_nodes);
    ++children[level.parent[i]];
    members[level.parent[i]].push_back(i);
  }
  EXPECT_EQ(children, level.num_children);
  // Finer-graph adjacency in either direction, to check that matched nodes are neighbours.
  std::set<std::pair<int, int>> adjacent;
  for (size_t j = 0; j < senders.size(); ++j) {
    adjacent.insert({std::min(senders[j], receivers[j]), std::max(senders[j], receivers[j])});
  }
  for (int c = 0; c < level.num_nodes; ++c) {
    ASSERT_TRUE(children[c] == 1 || children[c] == 2) << "coarse node " << c;
    if (children[c] == 2) {
      EXPECT_TRUE(adjacent.count({members[c][0], members[c][1]})) << "coarse node " << c;
    }
  }
  // Pairs: both directions, distinct, increasing (a, b), sizes and the finer-edge map agree.
  const int num_pairs = static_cast<int>(level.pair_size.size());
  ASSERT_EQ(level.num_edges(), 2 * num_pairs);
  ASSERT_EQ(level.receivers.size(), level.senders.size());
  ASSERT_EQ(level.pair_weight.size(), level.pair_size.size());
  for (int u = 0; u < num_pairs; ++u) {
    EXPECT_LT(level.senders[2 * u], level.receivers[2 * u]);
    EXPECT_EQ(level.senders[2 * u], level.receivers[2 * u + 1]);
    EXPECT_EQ(level.receivers[2 * u], level.senders[2 * u + 1]);
    if (u > 0) {
      EXPECT_LT(std::pair(level.senders[2 * u - 2], level.receivers[2 * u - 2]),
                std::pair(level.senders[2 * u], level.receivers[2 * u]));
    }
  }
  ASSERT_EQ(level.edge_pair.size(), senders.size());
  std::vector<int> merged(num_pairs, 0);
  for (size_t j = 0; j < senders.size(); ++j) {
    const int a = level.parent[senders[j]];
    const int b = level.parent[receivers[j]];
    if (a == b) {
      EXPECT_EQ(level.edge_pair[j], -1) << "edge " << j;
      continue;
    }
    const int u = level.edge_pair[j];
    ASSERT_GE(u, 0);
    ASSERT_LT(u, num_pairs);
    EXPECT_EQ(level.senders[2 * u], std::min(a, b));
    EXPECT_EQ(level.receivers[2 * u], std::max(a, b));
    ++merged[u];
  }
  EXPECT_EQ(merged, level.pair_size);
}

void ExpectValidHierarchy(const Edges& edges, const GraphHierarchy& hierarchy) {
  int finer_nodes = edges.num_nodes;
  const std::vector<int>* senders = &edges.senders;
  const std::vector<int>* receivers = &edges.receivers;
  for (const CoarseLevel& level : hierarchy.levels) {
    ExpectValidLevel(level, finer_nodes, *senders, *receivers);
    EXPECT_LE(4 * level.num_nodes, 3 * finer_nodes);  // the documented minimum reduction
    finer_nodes = level.num_nodes;
    senders = &level.senders;
    receivers = &level.receivers;
  }
}

GraphHierarchy Build(const Edges& edges, int max_num_levels, int min_coarse_nodes) {
  GraphHierarchy hierarchy;
  BuildGraphHierarchy(edges.num_nodes, edges.senders, edges.receivers,
                      {max_num_levels, min_coarse_nodes}, &hierarchy);
  return hierarchy;
}

TEST(GraphHierarchyTest, ChainHalvesOnEveryLevelUntilTheMinimumSize) {
  const Edges chain = ChainEdges(100);
  const GraphHierarchy hierarchy = Build(chain, kUnlimited, 4);
  ExpectValidHierarchy(chain, hierarchy);
  std::vector<int> sizes;
  for (const CoarseLevel& level : hierarchy.levels) sizes.push_back(level.num_nodes);
  // 100 -> 50 -> 25 -> 13 -> 7 -> 4: pairs along the chain, the odd last node alone.
  EXPECT_EQ(sizes, (std::vector<int>{50, 25, 13, 7, 4}));
  // A coarse chain is a chain, with both directions.
  EXPECT_EQ(hierarchy.levels[0].num_edges(), 2 * 49);
  EXPECT_EQ(hierarchy.levels[0].parent[0], 0);
  EXPECT_EQ(hierarchy.levels[0].parent[1], 0);
  EXPECT_EQ(hierarchy.levels[0].parent[2], 1);
}

TEST(GraphHierarchyTest, MaxNumLevelsBoundsTheDepth) {
  const Edges chain = ChainEdges(100);
  EXPECT_EQ(Build(chain, 2, 1).depth(), 2);
  EXPECT_EQ(Build(chain, 0, 1).depth(), 0);
  // A graph at the minimum size is not coarsened.
  EXPECT_EQ(Build(ChainEdges(4), 5, 4).depth(), 0);
}

TEST(GraphHierarchyTest, HeavyEdgeMatchingMakesSquareCellsOnAGrid) {
  const Edges grid = GridEdges(8, 8);
  const GraphHierarchy hierarchy = Build(grid, 2, 1);
  ExpectValidHierarchy(grid, hierarchy);
  ASSERT_EQ(hierarchy.depth(), 2);
  // Level 1 pairs along rows; level 2 then prefers the vertical pairs (two fine edges each, the
  // horizontal ones one), so each level-2 node is a 2x2 cell.
  const CoarseLevel& first = hierarchy.levels[0];
  const CoarseLevel& second = hierarchy.levels[1];
  EXPECT_EQ(second.num_nodes, 16);
  for (int row = 0; row < 8; ++row) {
    for (int column = 0; column < 8; ++column) {
      const int cell = second.parent[first.parent[row * 8 + column]];
      const int top_left = second.parent[first.parent[(row / 2) * 16 + (column / 2) * 2]];
      EXPECT_EQ(cell, top_left) << "node (" << row << ", " << column << ")";
    }
  }
}

TEST(GraphHierarchyTest, RandomMultigraphsWithSelfLoopsGiveValidLevels) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const int n = 5 + static_cast<int>(seed * 7 % 60);
    const Graph graph = MakeRandomGraph(n, 3 * n, 1, 1, seed);
    const Edges edges{n, graph.senders, graph.receivers};
    const GraphHierarchy hierarchy = Build(edges, kUnlimited, 1);
    EXPECT_GE(hierarchy.depth(), 1) << "seed " << seed;  // so the invariants are exercised
    ExpectValidHierarchy(edges, hierarchy);
  }
}

TEST(GraphHierarchyTest, AStarStopsInsteadOfShrinkingByOneNodePerLevel) {
  Edges star{50, {}, {}};
  for (int i = 1; i < 50; ++i) {
    star.senders.push_back(0);
    star.receivers.push_back(i);
  }
  // Only one pair can match (49 of 50 nodes kept): the step is discarded.
  EXPECT_EQ(Build(star, kUnlimited, 1).depth(), 0);
  // Nodes without edges cannot be matched either.
  EXPECT_EQ(Build(Edges{10, {}, {}}, kUnlimited, 1).depth(), 0);
}

TEST(GraphHierarchyTest, SameStructureGivesTheSameHierarchyAndTheCacheFollowsChanges) {
  const Edges grid = GridEdges(7, 5);
  const GraphHierarchy first = Build(grid, 3, 2);
  const GraphHierarchy second = Build(grid, 3, 2);
  ASSERT_EQ(first.depth(), second.depth());
  for (int k = 0; k < first.depth(); ++k) {
    EXPECT_EQ(first.levels[k].parent, second.levels[k].parent);
    EXPECT_EQ(first.levels[k].senders, second.levels[k].senders);
    EXPECT_EQ(first.levels[k].edge_pair, second.levels[k].edge_pair);
  }
  GraphHierarchyCache cache;
  const GraphHierarchy* cached = &cache.Get(grid.num_nodes, grid.senders, grid.receivers, {3, 2});
  EXPECT_EQ(cached->levels[0].parent, first.levels[0].parent);
  // Another structure (a chain of the same size) and other options rebuild it.
  const Edges chain = ChainEdges(grid.num_nodes);
  const GraphHierarchy& rebuilt =
      cache.Get(chain.num_nodes, chain.senders, chain.receivers, {3, 2});
  EXPECT_EQ(rebuilt.levels[0].parent, Build(chain, 3, 2).levels[0].parent);
  EXPECT_EQ(cache.Get(chain.num_nodes, chain.senders, chain.receivers, {1, 2}).depth(), 1);
}

}  // namespace
}  // namespace gnn
