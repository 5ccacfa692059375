// Keyed blocks of unknowns and their remapping between systems (see unknown_layout.h).
#include "warmstart/unknown_layout.h"

#include <algorithm>
#include <unordered_set>

namespace warmstart {

bool UnknownLayout::IsValid(int n, std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "layout: " + message;
    return false;
  };
  if (block_offsets.size() != block_keys.size() + 1) {
    return fail(std::to_string(block_offsets.size()) + " offsets for " +
                std::to_string(block_keys.size()) + " blocks (need one more offset than blocks)");
  }
  if (block_offsets.front() != 0 || block_offsets.back() != n) {
    return fail("offsets must run from 0 to " + std::to_string(n) + ", got " +
                std::to_string(block_offsets.front()) + " .. " +
                std::to_string(block_offsets.back()));
  }
  for (size_t b = 0; b + 1 < block_offsets.size(); ++b) {
    if (block_offsets[b + 1] <= block_offsets[b]) {
      return fail("block " + std::to_string(b) + " is empty or offsets decrease");
    }
  }
  std::unordered_set<std::uint64_t> seen(block_keys.begin(), block_keys.end());
  if (seen.size() != block_keys.size()) return fail("keys are not unique");
  return true;
}

bool UnknownLayout::SameBlocks(const UnknownLayout& other) const {
  return block_keys == other.block_keys && block_offsets == other.block_offsets;
}

int LayoutMap::Remap(const UnknownLayout& from, const Vector& from_values,
                     const UnknownLayout& to, Vector* to_values) {
  to_values->setZero(to.size());
  sorted_.resize(from.block_keys.size());
  for (int b = 0; b < from.num_blocks(); ++b) sorted_[b] = {from.block_keys[b], b};
  std::sort(sorted_.begin(), sorted_.end());
  int matched = 0;
  for (int b = 0; b < to.num_blocks(); ++b) {
    const std::uint64_t key = to.block_keys[b];
    const auto it = std::lower_bound(sorted_.begin(), sorted_.end(),
                                     std::pair<std::uint64_t, int>{key, -1});
    if (it == sorted_.end() || it->first != key) continue;
    const int source = it->second;
    const int size = to.block_size(b);
    if (from.block_size(source) != size) continue;
    to_values->segment(to.block_offsets[b], size) =
        from_values.segment(from.block_offsets[source], size);
    ++matched;
  }
  return matched;
}

void KeyedSolution::Assign(const Vector& solution, const UnknownLayout* system_layout) {
  values = solution;
  has_layout = system_layout != nullptr;
  if (has_layout) {
    layout.block_offsets = system_layout->block_offsets;
    layout.block_keys = system_layout->block_keys;
  } else {
    layout.Clear();
  }
}

const Vector* RecallSolution(const KeyedSolution& stored, const UnknownLayout* layout, int size,
                             LayoutMap* map, Vector* scratch, int* num_matched) {
  auto result = [&](const Vector* vector, int matched) {
    if (num_matched != nullptr) *num_matched = matched;
    return vector;
  };
  if (layout != nullptr && stored.has_layout) {
    if (stored.layout.SameBlocks(*layout)) return result(&stored.values, layout->num_blocks());
    const int matched = map->Remap(stored.layout, stored.values, *layout, scratch);
    return result(scratch, matched);
  }
  if (stored.values.size() == size) {
    return result(&stored.values, layout != nullptr ? layout->num_blocks() : 0);
  }
  return result(nullptr, 0);
}

}  // namespace warmstart
