// Hierarchical spatial hashing of boxes and the brute-force reference (spatial_hash.h).
#include "rod/spatial_hash.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace rod {
namespace {

// Cell coordinates are clamped to this magnitude before the integer conversion, so that boxes
// far out (or tiny cells) never overflow int64; such boxes then share the outermost cells,
// which costs box tests, never pairs.
constexpr double kMaxCellCoordinate = 4e18;
// c_0 = this times the smallest box extent. With 1 a box of that size touches 8 cells on
// average, with 2 about 3.4 for the same number of box tests per box (about 20 in the benchmark
// scene), which measured 10-30% faster (docs/contacts.md).
constexpr double kCellToExtentRatio = 2.0;

std::int64_t CellCoordinate(double value, double inverse_cell_size) {
  const double scaled = std::floor(value * inverse_cell_size);
  return static_cast<std::int64_t>(std::clamp(scaled, -kMaxCellCoordinate, kMaxCellCoordinate));
}

// SplitMix64 finaliser: a cheap full-avalanche mix of the 64-bit cell key.
std::uint64_t Mix(std::uint64_t value) {
  value += 0x9e3779b97f4a7c15ULL;
  value = (value ^ (value >> 30)) * 0xbf58476d1ce4e5b9ULL;
  value = (value ^ (value >> 27)) * 0x94d049bb133111ebULL;
  return value ^ (value >> 31);
}

bool IsUsable(const Aabb& box) {
  return box.IsFinite() && (box.min.array() <= box.max.array()).all();
}

}  // namespace

bool IsExcludedPair(const BroadPhaseInput& input, int i, int j) {
  if (input.fixed[i] != 0 && input.fixed[j] != 0) return true;
  return input.groups[i] == input.groups[j] && std::abs(i - j) <= 1;
}

void FindCandidatePairsBruteForce(const BroadPhaseInput& input, std::vector<CandidatePair>* pairs) {
  pairs->clear();
  if (!input.IsConsistent()) return;
  const int n = input.size();
  std::vector<std::uint8_t> usable(n);
  for (int i = 0; i < n; ++i) usable[i] = IsUsable(input.boxes[i]) ? 1 : 0;
  for (int i = 0; i < n; ++i) {
    if (usable[i] == 0) continue;
    for (int j = i + 1; j < n; ++j) {
      if (usable[j] != 0 && input.boxes[i].Overlaps(input.boxes[j]) &&
          !IsExcludedPair(input, i, j)) {
        pairs->push_back({i, j});
      }
    }
  }
}

SpatialHash::CellRange SpatialHash::RangeOf(const Aabb& box, int level) const {
  CellRange range;
  const double inverse = inverse_cell_sizes_[level];
  for (int axis = 0; axis < 3; ++axis) {
    range.low[axis] = CellCoordinate(box.min[axis], inverse);
    range.high[axis] = CellCoordinate(box.max[axis], inverse);
  }
  return range;
}

std::uint64_t SpatialHash::BucketOf(int level, std::int64_t x, std::int64_t y,
                                    std::int64_t z) const {
  std::uint64_t key = Mix(static_cast<std::uint64_t>(x));
  key = Mix(key ^ static_cast<std::uint64_t>(y));
  key = Mix(key ^ static_cast<std::uint64_t>(z));
  key = Mix(key ^ static_cast<std::uint64_t>(level));
  return key & bucket_mask_;
}

void SpatialHash::FindCandidatePairs(const BroadPhaseInput& input,
                                     std::vector<CandidatePair>* pairs) {
  pairs->clear();
  num_box_tests_ = 0;
  base_cell_size_ = 0;
  occupied_levels_.clear();
  entry_buckets_.clear();
  entry_items_.clear();
  if (!input.IsConsistent()) return;
  const int n = input.size();

  // Level of each box: the finest cell edge c_0 2^L >= its extent.
  double min_extent = std::numeric_limits<double>::infinity();
  double max_extent = 0;
  for (const Aabb& box : input.boxes) {
    if (!IsUsable(box)) continue;
    const double extent = box.MaxExtent();
    min_extent = std::min(min_extent, extent);
    max_extent = std::max(max_extent, extent);
  }
  if (!(max_extent >= 0) || !std::isfinite(min_extent)) return;
  if (max_extent == 0) max_extent = 1.0;  // only points: any cell edge works
  base_cell_size_ =
      std::max(kCellToExtentRatio * min_extent, std::ldexp(max_extent, -(kMaxNumLevels - 1)));
  inverse_cell_sizes_.resize(kMaxNumLevels);
  for (int level = 0; level < kMaxNumLevels; ++level) {
    inverse_cell_sizes_[level] = 1.0 / std::ldexp(base_cell_size_, level);
  }
  levels_.assign(n, -1);
  bool occupied[kMaxNumLevels] = {};
  for (int i = 0; i < n; ++i) {
    if (!IsUsable(input.boxes[i])) continue;
    const double extent = input.boxes[i].MaxExtent();
    int level = 0;
    while (level + 1 < kMaxNumLevels && std::ldexp(base_cell_size_, level) < extent) ++level;
    levels_[i] = level;
    occupied[level] = true;
  }
  for (int level = 0; level < kMaxNumLevels; ++level) {
    if (occupied[level]) occupied_levels_.push_back(level);
  }

  // Entries (item, cell) on each item's own level; first count them to size the table.
  std::int64_t num_entries = 0;
  for (int i = 0; i < n; ++i) {
    if (levels_[i] < 0) continue;
    const CellRange range = RangeOf(input.boxes[i], levels_[i]);
    num_entries += (range.high[0] - range.low[0] + 1) * (range.high[1] - range.low[1] + 1) *
                   (range.high[2] - range.low[2] + 1);
  }
  std::uint64_t num_buckets = 1;
  while (num_buckets < static_cast<std::uint64_t>(2 * num_entries)) num_buckets <<= 1;
  bucket_mask_ = num_buckets - 1;
  entry_buckets_.reserve(num_entries);
  entry_items_.reserve(num_entries);
  for (int i = 0; i < n; ++i) {
    if (levels_[i] < 0) continue;
    const CellRange range = RangeOf(input.boxes[i], levels_[i]);
    for (std::int64_t x = range.low[0]; x <= range.high[0]; ++x) {
      for (std::int64_t y = range.low[1]; y <= range.high[1]; ++y) {
        for (std::int64_t z = range.low[2]; z <= range.high[2]; ++z) {
          entry_buckets_.push_back(static_cast<std::uint32_t>(BucketOf(levels_[i], x, y, z)));
          entry_items_.push_back(i);
        }
      }
    }
  }
  // Counting sort of the entries by bucket (stable: items stay in index order per bucket).
  bucket_starts_.assign(num_buckets + 1, 0);
  for (std::uint32_t bucket : entry_buckets_) ++bucket_starts_[bucket + 1];
  for (std::uint64_t b = 0; b < num_buckets; ++b) bucket_starts_[b + 1] += bucket_starts_[b];
  bucket_items_.resize(entry_items_.size());
  // Scatter with bucket_starts_[b] as the cursor of bucket b; afterwards it holds the end of b,
  // which is the start of b + 1, so shift the array by one.
  for (std::size_t e = 0; e < entry_items_.size(); ++e) {
    bucket_items_[bucket_starts_[entry_buckets_[e]]++] = entry_items_[e];
  }
  for (std::uint64_t b = num_buckets; b > 0; --b) bucket_starts_[b] = bucket_starts_[b - 1];
  bucket_starts_[0] = 0;

  // Queries: own level (partners with a larger index) and every occupied coarser level.
  for (int a = 0; a < n; ++a) {
    const int level_a = levels_[a];
    if (level_a < 0) continue;
    const Aabb& box_a = input.boxes[a];
    for (int level : occupied_levels_) {
      if (level < level_a) continue;
      const CellRange range = RangeOf(box_a, level);
      const double inverse = inverse_cell_sizes_[level];
      for (std::int64_t x = range.low[0]; x <= range.high[0]; ++x) {
        for (std::int64_t y = range.low[1]; y <= range.high[1]; ++y) {
          for (std::int64_t z = range.low[2]; z <= range.high[2]; ++z) {
            const std::uint64_t bucket = BucketOf(level, x, y, z);
            for (std::uint32_t k = bucket_starts_[bucket]; k < bucket_starts_[bucket + 1]; ++k) {
              const int b = bucket_items_[k];
              if (levels_[b] != level || (level == level_a && b <= a)) continue;
              ++num_box_tests_;
              const Aabb& box_b = input.boxes[b];
              if (!box_a.Overlaps(box_b)) continue;
              // Report from the cell holding the minimum corner of the intersection only.
              const Vector3 corner = box_a.min.cwiseMax(box_b.min);
              if (CellCoordinate(corner.x(), inverse) != x ||
                  CellCoordinate(corner.y(), inverse) != y ||
                  CellCoordinate(corner.z(), inverse) != z) {
                continue;
              }
              if (IsExcludedPair(input, a, b)) continue;
              pairs->push_back(a < b ? CandidatePair{a, b} : CandidatePair{b, a});
            }
          }
        }
      }
    }
  }
  // Hash collisions can put one item twice into a bucket; sorting also fixes the order.
  std::sort(pairs->begin(), pairs->end());
  pairs->erase(std::unique(pairs->begin(), pairs->end()), pairs->end());
}

}  // namespace rod
