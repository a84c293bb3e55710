// The sorts that put a map block's elements in position order
// (src/voxel_order_sort.h) against std::stable_sort of the same keys.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "voxel_order_sort.h"

namespace frontel::tsdf::internal {
namespace {

constexpr int kShift = 31;  // as TsdfFusion: the voxel order above a 31-bit rank

// Keys (x, y, z) << kShift | rank, rank the input position (ties of one
// voxel keep their input order in a stable sort).
std::vector<uint64_t> Keys(const std::vector<std::array<int, 3>>& voxels) {
  std::vector<uint64_t> keys;
  for (size_t i = 0; i < voxels.size(); ++i) {
    const uint64_t order = (static_cast<uint64_t>(voxels[i][0]) << 22) | (static_cast<uint64_t>(voxels[i][1]) << 11) |
                           static_cast<uint64_t>(voxels[i][2]);
    keys.push_back((order << kShift) | i);
  }
  return keys;
}

std::vector<uint64_t> Stable(std::vector<uint64_t> keys) {
  std::stable_sort(keys.begin(), keys.end(), [](uint64_t a, uint64_t b) { return (a >> kShift) < (b >> kShift); });
  return keys;
}

TEST(VoxelOrderSort, BothSortsGiveTheStableOrderOfAnyInput) {
  std::mt19937 rng(17);
  std::vector<uint64_t> scratch;
  int z_ordered_inputs = 0, other_inputs = 0;
  for (int trial = 0; trial < 60; ++trial) {
    // Few distinct voxels (ties), a narrow block-like span, or the full 11 bits.
    const int span = trial % 3 == 0 ? 3 : trial % 3 == 1 ? 90 : 2048;
    const size_t n = 64 + rng() % 3000;
    std::uniform_int_distribution<int> coordinate(0, span - 1);
    std::vector<std::array<int, 3>> voxels(n);
    for (auto& v : voxels) v = {coordinate(rng), coordinate(rng), coordinate(rng)};
    // Half the inputs in z order wherever x and y agree, as an extraction
    // gives them (the two-pass path), the others as they come.
    const bool z_ordered = trial % 2 == 0;
    if (z_ordered) {
      std::stable_sort(voxels.begin(), voxels.end(), [](const auto& a, const auto& b) { return a[2] < b[2]; });
      ++z_ordered_inputs;
    } else {
      ++other_inputs;
    }
    const std::vector<uint64_t> keys = Keys(voxels);
    const std::vector<uint64_t> expected = Stable(keys);
    std::vector<uint64_t> two_pass = keys, radix = keys;
    SortByVoxelOrder(&two_pass, &scratch, kShift);
    RadixSort33(&radix, &scratch, kShift);
    EXPECT_EQ(two_pass, expected) << "trial " << trial << ", n " << n << ", span " << span;
    EXPECT_EQ(radix, expected) << "trial " << trial;
  }
  EXPECT_GT(z_ordered_inputs, 0);
  EXPECT_GT(other_inputs, 0);
}

TEST(VoxelOrderSort, AFewValuesAreSortedByTheirOrder) {
  std::mt19937 rng(5);
  std::vector<uint64_t> scratch;
  for (size_t n : {0u, 1u, 2u, 17u, 63u}) {
    std::vector<std::array<int, 3>> voxels(n);
    for (auto& v : voxels) v = {static_cast<int>(rng() % 2048), static_cast<int>(rng() % 2048), static_cast<int>(rng() % 2048)};
    const std::vector<uint64_t> keys = Keys(voxels);  // distinct voxels (with these odds): one sorted order
    std::vector<uint64_t> sorted = keys;
    SortByVoxelOrder(&sorted, &scratch, kShift);
    EXPECT_EQ(sorted, Stable(keys)) << n;
  }
}

}  // namespace
}  // namespace frontel::tsdf::internal
