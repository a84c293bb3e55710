#pragma once
// Sorting 64-bit keys by a 33-bit voxel order (x, y, z: 11 bits each, z
// lowest) held in their bits [shift, shift + 33): how TsdfFusion puts a map
// block's elements in position order (src/fusion.cc).

#include <cstdint>
#include <vector>

namespace frontel::tsdf::internal {

inline constexpr int kVoxelOrderDigitBits = 11;

/// Sorts values by their bits [shift, shift + 33): three stable 11-bit
/// radix passes (z, y, x) from 64 values on; below that std::sort of those
/// bits. scratch is working memory.
void RadixSort33(std::vector<uint64_t>* values, std::vector<uint64_t>* scratch, int shift);

/// RadixSort33's result, in two passes of its three where the values come
/// in z order wherever x and y agree (a map block's elements of an
/// extraction: blocks, and voxels in a block, in z-major order): sorted by
/// y, then x, a run of one (x, y) keeps the input's order, so it is sorted
/// by z already; a run that is not is then sorted by z (stably: the same
/// result for any input).
void SortByVoxelOrder(std::vector<uint64_t>* values, std::vector<uint64_t>* scratch, int shift);

}  // namespace frontel::tsdf::internal
