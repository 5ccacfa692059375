// Keyed blocks of unknowns: the identity of each group of rows (one joint's six multipliers, one
// contact's normal row) that outlives a single system, so that a warm start can carry values from
// one system to the next while rows appear, vanish or move (contacts, changing active sets).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "warmstart/types.h"

namespace warmstart {

/// The unknowns 0..n-1 as consecutive blocks, each with a key unique within the layout.
struct UnknownLayout {
  std::vector<int> block_offsets;          ///< num_blocks() + 1 ascending offsets: 0 .. n.
  std::vector<std::uint64_t> block_keys;   ///< num_blocks() unique keys.

  int num_blocks() const { return static_cast<int>(block_keys.size()); }
  int size() const { return block_offsets.empty() ? 0 : block_offsets.back(); }
  int block_size(int block) const { return block_offsets[block + 1] - block_offsets[block]; }
  /// False with the problem in *error unless offsets and keys are consistent for n unknowns.
  bool IsValid(int n, std::string* error) const;
  /// The same keys with the same sizes in the same order (values carry over unchanged).
  bool SameBlocks(const UnknownLayout& other) const;
  void Clear() { block_offsets.clear(), block_keys.clear(); }
  /// Appends a block of `size` unknowns keyed `key` after the last one (the offsets start at 0
  /// on an empty layout).
  void AppendBlock(std::uint64_t key, int size) {
    if (block_offsets.empty()) block_offsets.push_back(0);
    block_keys.push_back(key);
    block_offsets.push_back(block_offsets.back() + size);
  }
};

/// Carries a vector from one layout to another by key. Keeps its lookup table between calls, so
/// remapping allocates nothing once the sizes repeat.
class LayoutMap {
 public:
  /// Writes into *to_values (resized to to.size()) the values of `from_values` (laid out by
  /// `from`) block by block: a block of `to` whose key is in `from` with the same size gets that
  /// block's values, every other block zero. Returns the number of blocks of `to` matched.
  int Remap(const UnknownLayout& from, const Vector& from_values, const UnknownLayout& to,
            Vector* to_values);

 private:
  std::vector<std::pair<std::uint64_t, int>> sorted_;  // (key, block) of `from`, by key
};

/// A solution remembered together with the layout of its system (has_layout false when the system
/// gave none: then only its size tells whether it fits a later system).
struct KeyedSolution {
  Vector values;
  UnknownLayout layout;
  bool has_layout = false;
  /// Stores `solution` with `layout` (null: none), reusing the storage.
  void Assign(const Vector& solution, const UnknownLayout* system_layout);
};

/// The view of a stored solution in the unknowns of another system: the stored vector itself when
/// the layouts agree (no copy), a remapped copy in `scratch` when both have keys, nullptr when it
/// cannot be carried over (sizes differ and there are no keys). `num_matched` (if given) receives
/// the number of blocks carried over (all of them for a direct fit; 0 for nullptr).
const Vector* RecallSolution(const KeyedSolution& stored, const UnknownLayout* layout, int size,
                             LayoutMap* map, Vector* scratch, int* num_matched = nullptr);

}  // namespace warmstart
