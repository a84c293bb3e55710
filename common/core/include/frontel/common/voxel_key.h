#pragma once
// One 64-bit key for a voxel (or bucket) index: 21 bits per axis, each
// offset by 2^20, so indices in [-2^20, 2^20) on every axis pack without
// collision (x in the high bits: keys sort by x, then y, then z).

#include <Eigen/Core>
#include <cstdint>

namespace frontel {

/// Index range PackVoxelKey holds on each axis: [-kVoxelKeyHalfRange, kVoxelKeyHalfRange).
inline constexpr int kVoxelKeyHalfRange = 1 << 20;

inline uint64_t PackVoxelKey(const Eigen::Vector3i& k) {
  auto part = [](int v) { return static_cast<uint64_t>(static_cast<uint32_t>(v + kVoxelKeyHalfRange) & 0x1FFFFF); };
  return (part(k.x()) << 42) | (part(k.y()) << 21) | part(k.z());
}

inline Eigen::Vector3i UnpackVoxelKey(uint64_t key) {
  return {static_cast<int>((key >> 42) & 0x1FFFFF) - kVoxelKeyHalfRange,
          static_cast<int>((key >> 21) & 0x1FFFFF) - kVoxelKeyHalfRange,
          static_cast<int>(key & 0x1FFFFF) - kVoxelKeyHalfRange};
}

}  // namespace frontel
