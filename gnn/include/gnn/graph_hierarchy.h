// Repeated coarsening of a graph by greedy heavy-edge pairwise matching: the levels the multilevel
// graph network (graph U-Net) restricts to, passes messages on and prolongs back from. It depends
// only on the graph's structure (node count, senders, receivers), so it is built once per
// structure and cached (GraphHierarchyCache).
#ifndef GNN_GRAPH_HIERARCHY_H_
#define GNN_GRAPH_HIERARCHY_H_

#include <cstdint>
#include <vector>

namespace gnn {

/// When coarsening stops.
struct CoarseningOptions {
  int max_num_levels = 0;    ///< Coarse levels at most (0: no coarsening).
  int min_coarse_nodes = 4;  ///< No level is coarsened further once it has at most this many nodes.
};

/// One coarsening step from a finer level (the graph itself, or the previous coarse level) to a
/// coarser one. Coarse edges come in pairs: edge 2u goes a -> b and edge 2u + 1 goes b -> a
/// (a < b) for the u-th pair of coarse nodes joined by at least one finer edge, in increasing
/// (a, b) order. Coarse graphs are thus symmetric whatever the finer graph's direction convention
/// (the rod's graph has one edge per joint), so information travels both ways on coarse levels.
struct CoarseLevel {
  int num_nodes = 0;               ///< Coarse nodes.
  std::vector<int> parent;         ///< Per finer node: its coarse node.
  std::vector<int> num_children;   ///< Per coarse node: 1 (unmatched) or 2 (a matched pair).
  std::vector<int> senders;        ///< 2 * num_pairs coarse edges (see above).
  std::vector<int> receivers;
  std::vector<int> edge_pair;      ///< Per finer edge: its coarse pair u, or -1 inside a pair.
  std::vector<int> pair_size;      ///< Per pair u: finer edges merged into it (>= 1).
  std::vector<int64_t> pair_weight;  ///< Per pair u: edges of the original graph it stands for.

  int num_edges() const { return static_cast<int>(senders.size()); }
};

/// The coarse levels of a graph: levels[0] coarsens the graph, levels[k] coarsens levels[k - 1].
struct GraphHierarchy {
  std::vector<CoarseLevel> levels;
  int depth() const { return static_cast<int>(levels.size()); }
};

/// Coarsens the graph of `num_nodes` nodes and edges senders[j] -> receivers[j] (indices in
/// [0, num_nodes), as ValidateGraphStructure checks; self-loops and repeated edges are allowed)
/// while the current level has more than min_coarse_nodes nodes and fewer than max_num_levels
/// levels exist. One step visits the nodes in index order and matches each unmatched node with
/// its unmatched neighbour (in either edge direction) of the largest weight (edges of the original
/// graph between them; ties: the lower index); unmatched nodes stay alone. A step that would keep
/// more than 3/4 of the nodes (e.g. a star, where only one pair can match) is discarded and ends
/// the hierarchy, so all levels together hold at most 4x the graph's nodes. Deterministic; time
/// and memory linear in nodes plus edges per level (sorting each node's coarse neighbours adds a
/// log of the degree). Replaces *hierarchy.
void BuildGraphHierarchy(int num_nodes, const std::vector<int>& senders,
                         const std::vector<int>& receivers, const CoarseningOptions& options,
                         GraphHierarchy* hierarchy);

/// The hierarchy of the last structure seen, rebuilt only when the node count, the edges or the
/// options change (comparing the edges costs O(edges), far less than one network layer). The rod's
/// graph keeps its structure between steps, so inference coarsens it once. Not thread-safe.
class GraphHierarchyCache {
 public:
  const GraphHierarchy& Get(int num_nodes, const std::vector<int>& senders,
                            const std::vector<int>& receivers, const CoarseningOptions& options);
  /// The hierarchy the last Get returned.
  const GraphHierarchy& hierarchy() const { return hierarchy_; }

 private:
  GraphHierarchy hierarchy_;
  int num_nodes_ = -1;
  std::vector<int> senders_;
  std::vector<int> receivers_;
  CoarseningOptions options_;
};

}  // namespace gnn

#endif  // GNN_GRAPH_HIERARCHY_H_
