// Broad phase of rod-rod contacts: all pairs of overlapping boxes (the swept capsules of segments)
// minus the pairs that must never collide, in expected linear time by hierarchical spatial
// hashing, plus the O(n^2) brute force that defines the expected output.
//
// Design note. Hierarchical spatial hashing in the spirit of Eitz & Lixu (2007), as the paper uses:
// level L has cubic cells of edge c_L = c_0 2^L, where c_0 is twice the smallest box extent (the
// largest edge of a box), floored at max extent / 2^(kMaxNumLevels - 1). Each box lives on the
// finest level whose cell edge is >= its own extent, so it touches at most 2 cells per axis (8
// cells, about 3.4 on average for the smallest boxes) there, whatever the mix of capsule sizes
// (segments of 1 mm and 1 m in one scene do not put thousands of small boxes in one coarse cell).
// Cells of all levels share one hash table of 2^k >= 2 * (number of cell entries) buckets, filled
// by a counting sort (linear time, no per-cell allocation, deterministic). A box then queries the
// cells it overlaps on its own level (partners with a larger index) and on every occupied coarser
// level (partners of that level); a pair is reported only from the cell that holds the minimum
// corner of the intersection of the two boxes, so shared cells do not repeat it. Hash collisions
// only cost box tests. The output is sorted (first, second) with first < second: the same as the
// brute force, and independent of the hash table size.
//
// Exclusions (both functions): two items of the same group whose indices differ by at most 1
// (neighbouring segments of one rod: they touch at their joint by construction) and two fixed
// items (neither can move). Items with a non-finite or empty box never pair.
#pragma once

#include <cstdint>
#include <vector>

#include "rod/contact_geometry.h"

namespace rod {

/// A candidate pair of item (segment) indices, first < second.
struct CandidatePair {
  int first = 0;
  int second = 0;
  friend bool operator==(const CandidatePair& x, const CandidatePair& y) {
    return x.first == y.first && x.second == y.second;
  }
  friend bool operator<(const CandidatePair& x, const CandidatePair& y) {
    return x.first != y.first ? x.first < y.first : x.second < y.second;
  }
};

/// The items of one broad-phase query. All three arrays have one entry per item.
struct BroadPhaseInput {
  std::vector<Aabb> boxes;           ///< World-frame boxes, m.
  std::vector<int> groups;           ///< Rod index of each item.
  std::vector<std::uint8_t> fixed;   ///< 1 for fixed items.
  int size() const { return static_cast<int>(boxes.size()); }
  /// True if the three arrays have the same size.
  bool IsConsistent() const {
    return groups.size() == boxes.size() && fixed.size() == boxes.size();
  }
};

/// True if items i and j may never pair (same group and |i - j| <= 1, or both fixed).
bool IsExcludedPair(const BroadPhaseInput& input, int i, int j);

/// The reference: tests every pair. Writes the sorted candidate pairs into `pairs` (cleared
/// first). O(n^2); for tests and benchmarks. An inconsistent input gives no pairs.
void FindCandidatePairsBruteForce(const BroadPhaseInput& input, std::vector<CandidatePair>* pairs);

/// Hierarchical spatial hash. Keeps its scratch buffers between calls (no allocation once they
/// have grown); not thread-safe.
class SpatialHash {
 public:
  /// Up to this many levels (cell edges c_0 ... c_0 2^(kMaxNumLevels - 1)).
  static constexpr int kMaxNumLevels = 24;

  /// Writes the same pairs as FindCandidatePairsBruteForce into `pairs` (cleared first), in
  /// expected O(n + number of pairs) time plus a sort of the pairs. An inconsistent input gives
  /// no pairs.
  void FindCandidatePairs(const BroadPhaseInput& input, std::vector<CandidatePair>* pairs);

  /// Of the last call: c_0 in m (0 if no box was valid), the number of occupied levels, the
  /// number of (item, cell) entries and the number of box overlap tests made.
  double base_cell_size() const { return base_cell_size_; }
  int num_occupied_levels() const { return static_cast<int>(occupied_levels_.size()); }
  std::int64_t num_cell_entries() const { return static_cast<std::int64_t>(entry_items_.size()); }
  std::int64_t num_box_tests() const { return num_box_tests_; }

 private:
  struct CellRange {
    std::int64_t low[3];
    std::int64_t high[3];
  };
  CellRange RangeOf(const Aabb& box, int level) const;
  std::uint64_t BucketOf(int level, std::int64_t x, std::int64_t y, std::int64_t z) const;

  double base_cell_size_ = 0;
  std::vector<double> inverse_cell_sizes_;   // per level, 1/m
  std::vector<int> levels_;                  // per item; -1 for an invalid box
  std::vector<int> occupied_levels_;         // ascending
  std::uint64_t bucket_mask_ = 0;
  std::vector<std::uint32_t> entry_buckets_;  // per (item, cell) entry
  std::vector<int> entry_items_;
  // Bucket b holds bucket_items_[bucket_starts_[b], bucket_starts_[b + 1]).
  std::vector<std::uint32_t> bucket_starts_;
  std::vector<int> bucket_items_;
  std::int64_t num_box_tests_ = 0;
};

}  // namespace rod
