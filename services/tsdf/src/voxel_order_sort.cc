#include "voxel_order_sort.h"

#include <algorithm>
#include <utility>

namespace frontel::tsdf::internal {
namespace {

// Stable LSD passes over the 11-bit digits first_digit .. 2 of the bits
// [shift, shift + 33) (digit 0 is z, the lowest), least significant first:
// branch-free, where a comparison sort of these keys mispredicted about
// every other step.
void RadixPasses(std::vector<uint64_t>* values, std::vector<uint64_t>* scratch, int shift, int first_digit) {
  constexpr int kBuckets = 1 << kVoxelOrderDigitBits;
  const size_t n = values->size();
  scratch->resize(n);
  uint64_t* from = values->data();
  uint64_t* to = scratch->data();
  for (int pass = first_digit; pass < 3; ++pass) {
    const int s = shift + pass * kVoxelOrderDigitBits;
    uint32_t start[kBuckets] = {};
    for (size_t i = 0; i < n; ++i) ++start[(from[i] >> s) & (kBuckets - 1)];
    uint32_t sum = 0;
    for (int d = 0; d < kBuckets; ++d) sum += std::exchange(start[d], sum);
    for (size_t i = 0; i < n; ++i) to[start[(from[i] >> s) & (kBuckets - 1)]++] = from[i];
    std::swap(from, to);
  }
  if (from != values->data()) std::copy_n(from, n, values->data());
}

}  // namespace

void RadixSort33(std::vector<uint64_t>* values, std::vector<uint64_t>* scratch, int shift) {
  if (values->size() < 64) {
    std::sort(values->begin(), values->end(), [&](uint64_t a, uint64_t b) { return (a >> shift) < (b >> shift); });
    return;
  }
  RadixPasses(values, scratch, shift, 0);
}

void SortByVoxelOrder(std::vector<uint64_t>* values, std::vector<uint64_t>* scratch, int shift) {
  const size_t n = values->size();
  if (n < 64) {
    RadixSort33(values, scratch, shift);
    return;
  }
  RadixPasses(values, scratch, shift, 1);
  uint64_t* v = values->data();
  const int xy_shift = shift + kVoxelOrderDigitBits;
  for (size_t i = 0; i < n;) {
    size_t j = i + 1;
    bool in_order = true;
    for (; j < n && (v[j] >> xy_shift) == (v[i] >> xy_shift); ++j) in_order &= (v[j - 1] >> shift) <= (v[j] >> shift);
    if (!in_order)
      std::stable_sort(v + i, v + j, [&](uint64_t a, uint64_t b) { return (a >> shift) < (b >> shift); });
    i = j;
  }
}

}  // namespace frontel::tsdf::internal
