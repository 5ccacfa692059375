// Keyed layouts of unknowns: validity, remapping by key, and the recall of stored solutions that
// the history-based warm starts rely on.
#include "warmstart/unknown_layout.h"

#include <gtest/gtest.h>

namespace warmstart {
namespace {

UnknownLayout Layout(std::vector<int> sizes, std::vector<std::uint64_t> keys) {
  UnknownLayout layout;
  layout.block_offsets.push_back(0);
  for (int size : sizes) layout.block_offsets.push_back(layout.block_offsets.back() + size);
  layout.block_keys = std::move(keys);
  return layout;
}

TEST(UnknownLayoutTest, IsValidNamesWhatIsInconsistent) {
  std::string error;
  EXPECT_TRUE(Layout({2, 1}, {7, 9}).IsValid(3, &error)) << error;
  EXPECT_FALSE(Layout({2, 1}, {7, 9}).IsValid(4, &error));
  EXPECT_NE(error.find("0 .. 3"), std::string::npos) << error;
  EXPECT_FALSE(Layout({2, 1}, {7, 7}).IsValid(3, &error));
  EXPECT_NE(error.find("unique"), std::string::npos) << error;
  EXPECT_FALSE(Layout({2, 0}, {7, 8}).IsValid(2, &error));
  EXPECT_NE(error.find("empty"), std::string::npos) << error;
}

TEST(UnknownLayoutTest, RemapCarriesBlocksByKeyAndZeroesNewOnes) {
  const UnknownLayout from = Layout({2, 1, 3}, {10, 20, 30});
  Vector values(6);
  values << 1, 2, 3, 4, 5, 6;
  // 30 moved to the front, 20 gone, 40 new, 10 kept but now of size 1 (no longer the same rows).
  const UnknownLayout to = Layout({3, 2, 1}, {30, 40, 10});
  LayoutMap map;
  Vector out;
  EXPECT_EQ(map.Remap(from, values, to, &out), 1);
  Vector expected(6);
  expected << 4, 5, 6, 0, 0, 0;
  EXPECT_EQ(out, expected);
  const UnknownLayout same_sizes = Layout({1, 2}, {20, 10});
  EXPECT_EQ(map.Remap(from, values, same_sizes, &out), 2);
  Vector swapped(3);
  swapped << 3, 1, 2;
  EXPECT_EQ(out, swapped);
}

TEST(UnknownLayoutTest, RecallUsesTheStoredVectorWhenTheBlocksAgree) {
  KeyedSolution stored;
  const UnknownLayout layout = Layout({2, 2}, {1, 2});
  stored.Assign(Vector::Constant(4, 3.0), &layout);
  LayoutMap map;
  Vector scratch;
  int matched = -1;
  const Vector* recalled = RecallSolution(stored, &layout, 4, &map, &scratch, &matched);
  EXPECT_EQ(recalled, &stored.values) << "no copy when nothing moved";
  EXPECT_EQ(matched, 2);
  const UnknownLayout other = Layout({2, 2}, {2, 5});
  recalled = RecallSolution(stored, &other, 4, &map, &scratch, &matched);
  EXPECT_EQ(recalled, &scratch);
  EXPECT_EQ(matched, 1);
  // Without keys only the size decides.
  KeyedSolution plain;
  plain.Assign(Vector::Ones(3), nullptr);
  EXPECT_EQ(RecallSolution(plain, nullptr, 3, &map, &scratch), &plain.values);
  EXPECT_EQ(RecallSolution(plain, nullptr, 4, &map, &scratch), nullptr);
}

}  // namespace
}  // namespace warmstart
