// Greedy heavy-edge matching and the coarse graphs it gives (see graph_hierarchy.h).
#include "gnn/graph_hierarchy.h"

#include <algorithm>
#include <utility>

namespace gnn {
namespace {

// Undirected adjacency in compressed rows: the neighbours of i are
// neighbours[offsets[i] .. offsets[i + 1]), each with the weight of one directed edge.
struct Adjacency {
  std::vector<int> offsets;
  std::vector<int> neighbours;
  std::vector<int64_t> weights;
};

void BuildAdjacency(int num_nodes, const std::vector<int>& senders,
                    const std::vector<int>& receivers, const std::vector<int64_t>& edge_weights,
                    Adjacency* adjacency) {
  const int num_edges = static_cast<int>(senders.size());
  adjacency->offsets.assign(num_nodes + 1, 0);
  for (int j = 0; j < num_edges; ++j) {
    if (senders[j] == receivers[j]) continue;  // a self-loop joins nothing
    ++adjacency->offsets[senders[j] + 1];
    ++adjacency->offsets[receivers[j] + 1];
  }
  for (int i = 0; i < num_nodes; ++i) adjacency->offsets[i + 1] += adjacency->offsets[i];
  adjacency->neighbours.resize(adjacency->offsets[num_nodes]);
  adjacency->weights.resize(adjacency->offsets[num_nodes]);
  std::vector<int> next(adjacency->offsets.begin(), adjacency->offsets.end() - 1);
  for (int j = 0; j < num_edges; ++j) {
    const int s = senders[j];
    const int r = receivers[j];
    if (s == r) continue;
    adjacency->neighbours[next[s]] = r;
    adjacency->weights[next[s]++] = edge_weights[j];
    adjacency->neighbours[next[r]] = s;
    adjacency->weights[next[r]++] = edge_weights[j];
  }
}

// Matches nodes greedily (see BuildGraphHierarchy) and numbers the coarse nodes in the order of
// their lower member. Returns the number of coarse nodes.
int MatchNodes(int num_nodes, const Adjacency& adjacency, CoarseLevel* level) {
  std::vector<int> partner(num_nodes, -1);
  std::vector<int64_t> weight_to(num_nodes, 0);  // summed weight to each neighbour, per visit
  std::vector<int> touched;
  for (int i = 0; i < num_nodes; ++i) {
    if (partner[i] >= 0) continue;
    touched.clear();
    for (int e = adjacency.offsets[i]; e < adjacency.offsets[i + 1]; ++e) {
      const int neighbour = adjacency.neighbours[e];
      if (partner[neighbour] >= 0) continue;
      if (weight_to[neighbour] == 0) touched.push_back(neighbour);
      // +1 keeps a neighbour seen only through weight-0 edges distinguishable from unseen.
      weight_to[neighbour] += adjacency.weights[e] + 1;
    }
    int best = -1;
    for (int neighbour : touched) {
      if (best < 0 || weight_to[neighbour] > weight_to[best] ||
          (weight_to[neighbour] == weight_to[best] && neighbour < best)) {
        best = neighbour;
      }
    }
    for (int neighbour : touched) weight_to[neighbour] = 0;
    if (best >= 0) {
      partner[i] = best;
      partner[best] = i;
    }
  }
  // A partner always has the higher index (a lower unmatched neighbour would have matched i), so
  // numbering by the first member met keeps the coarse nodes in the order of the finer ones.
  level->parent.assign(num_nodes, -1);
  level->num_children.clear();
  int num_coarse = 0;
  for (int i = 0; i < num_nodes; ++i) {
    if (level->parent[i] >= 0) continue;
    level->parent[i] = num_coarse;
    if (partner[i] >= 0) level->parent[partner[i]] = num_coarse;
    level->num_children.push_back(partner[i] >= 0 ? 2 : 1);
    ++num_coarse;
  }
  level->num_nodes = num_coarse;
  return num_coarse;
}

// Builds the coarse pairs (deduplicated, in (a, b) order) and the finer-edge to pair map.
void BuildCoarseEdges(const std::vector<int>& senders, const std::vector<int>& receivers,
                      const std::vector<int64_t>& edge_weights, CoarseLevel* level) {
  const int num_edges = static_cast<int>(senders.size());
  const int num_coarse = level->num_nodes;
  // Bucket the finer edges between different coarse nodes by their lower coarse node.
  std::vector<int> offsets(num_coarse + 1, 0);
  for (int j = 0; j < num_edges; ++j) {
    const int a = level->parent[senders[j]];
    const int b = level->parent[receivers[j]];
    if (a != b) ++offsets[std::min(a, b) + 1];
  }
  for (int c = 0; c < num_coarse; ++c) offsets[c + 1] += offsets[c];
  std::vector<std::pair<int, int>> bucket(offsets[num_coarse]);  // (higher coarse node, edge)
  std::vector<int> next(offsets.begin(), offsets.end() - 1);
  for (int j = 0; j < num_edges; ++j) {
    const int a = level->parent[senders[j]];
    const int b = level->parent[receivers[j]];
    if (a != b) bucket[next[std::min(a, b)]++] = {std::max(a, b), j};
  }
  level->edge_pair.assign(num_edges, -1);
  level->senders.clear();
  level->receivers.clear();
  level->pair_size.clear();
  level->pair_weight.clear();
  for (int a = 0; a < num_coarse; ++a) {
    std::sort(bucket.begin() + offsets[a], bucket.begin() + offsets[a + 1]);
    for (int e = offsets[a]; e < offsets[a + 1]; ++e) {
      const auto [b, j] = bucket[e];
      if (e == offsets[a] || bucket[e - 1].first != b) {
        level->senders.insert(level->senders.end(), {a, b});
        level->receivers.insert(level->receivers.end(), {b, a});
        level->pair_size.push_back(0);
        level->pair_weight.push_back(0);
      }
      const int u = static_cast<int>(level->pair_size.size()) - 1;
      level->edge_pair[j] = u;
      ++level->pair_size[u];
      level->pair_weight[u] += edge_weights[j];
    }
  }
}

}  // namespace

void BuildGraphHierarchy(int num_nodes, const std::vector<int>& senders,
                         const std::vector<int>& receivers, const CoarseningOptions& options,
                         GraphHierarchy* hierarchy) {
  hierarchy->levels.clear();
  // Weights count edges of the original graph. On coarse levels the pair's weight rides on its
  // a -> b edge (the b -> a edge has weight 0), so the undirected sum counts it once.
  std::vector<int64_t> weights(senders.size(), 1);
  const std::vector<int>* level_senders = &senders;
  const std::vector<int>* level_receivers = &receivers;
  int level_nodes = num_nodes;
  Adjacency adjacency;
  while (hierarchy->depth() < options.max_num_levels && level_nodes > options.min_coarse_nodes) {
    BuildAdjacency(level_nodes, *level_senders, *level_receivers, weights, &adjacency);
    CoarseLevel level;
    const int num_coarse = MatchNodes(level_nodes, adjacency, &level);
    if (4LL * num_coarse > 3LL * level_nodes) break;
    BuildCoarseEdges(*level_senders, *level_receivers, weights, &level);
    weights.assign(level.senders.size(), 0);
    for (size_t u = 0; u < level.pair_weight.size(); ++u) weights[2 * u] = level.pair_weight[u];
    level_nodes = num_coarse;
    hierarchy->levels.push_back(std::move(level));
    level_senders = &hierarchy->levels.back().senders;
    level_receivers = &hierarchy->levels.back().receivers;
  }
}

const GraphHierarchy& GraphHierarchyCache::Get(int num_nodes, const std::vector<int>& senders,
                                               const std::vector<int>& receivers,
                                               const CoarseningOptions& options) {
  if (num_nodes == num_nodes_ && options.max_num_levels == options_.max_num_levels &&
      options.min_coarse_nodes == options_.min_coarse_nodes && senders == senders_ &&
      receivers == receivers_) {
    return hierarchy_;
  }
  BuildGraphHierarchy(num_nodes, senders, receivers, options, &hierarchy_);
  num_nodes_ = num_nodes;
  senders_ = senders;
  receivers_ = receivers;
  options_ = options;
  return hierarchy_;
}

}  // namespace gnn
