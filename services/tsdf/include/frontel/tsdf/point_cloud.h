#pragma once
// The TSDF point cloud of KinFu LS (DESIGN.md §2): the voxels of the surface
// band (w > 0, v < v_max) that left the volume; its known-empty voxels go to
// Ω. Kept by 8³ brick, the volume's blocks: a shift moves whole blocks out
// and in (volume origins are multiples of kBlockEdge), so it finds what
// comes back by brick, where a hash map of single voxels was scanned whole
// on every shift (10.8 M voxels after the default demo: 0.5-0.7 s a shift).

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "frontel/common/voxel_key.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

class TsdfPointCloud {
 public:
  /// One voxel of a brick; local = x + 8 y + 64 z inside the brick. The
  /// checkpoint's cloud entries have this layout (2 + 4 bytes).
  struct Entry {
    uint16_t local;
    Voxel voxel;
  };
  /// A brick's voxels in increasing `local`, none twice, never empty.
  using Brick = std::vector<Entry>;

  /// The brick holding voxel k (floor division by kBlockEdge).
  static Eigen::Vector3i BrickOf(const Eigen::Vector3i& k) {
    return {FloorDiv(k.x()), FloorDiv(k.y()), FloorDiv(k.z())};
  }
  /// Voxel index of entry `local` of brick b.
  static Eigen::Vector3i IndexOf(const Eigen::Vector3i& b, uint16_t local) {
    return b * kBlockEdge + Eigen::Vector3i(local & 7, (local >> 3) & 7, local >> 6);
  }

  size_t size() const { return voxels_; }
  size_t brick_count() const { return bricks_.size(); }

  /// The voxel at global index k, or nullptr.
  const Voxel* Find(const Eigen::Vector3i& k) const;
  /// Adds the voxel at k or replaces the one there.
  void Set(const Eigen::Vector3i& k, const Voxel& voxel);
  /// Removes the voxel at k (nothing when there is none).
  void Erase(const Eigen::Vector3i& k);
  /// Removes every voxel of brick b.
  void EraseBrick(const Eigen::Vector3i& b);
  /// Sets the voxels `entries` names in brick b (any order; of two with
  /// one `local` the later wins), keeping its others: what Set() of each in
  /// turn would do. Entries with local >= kBlockVoxels throw
  /// std::invalid_argument.
  void Merge(const Eigen::Vector3i& b, Brick entries);

  /// fn(b, brick) for every brick, in no particular order.
  template <class Fn>
  void ForEachBrick(Fn&& fn) const {
    for (const auto& [key, brick] : bricks_) fn(UnpackVoxelKey(key), brick);
  }
  /// fn(k, voxel) for every voxel, in no particular order.
  template <class Fn>
  void ForEachVoxel(Fn&& fn) const {
    for (const auto& [key, brick] : bricks_) {
      const Eigen::Vector3i b = UnpackVoxelKey(key);
      for (const Entry& e : brick) fn(IndexOf(b, e.local), e.voxel);
    }
  }
  /// Removes every voxel with lo <= k <= hi, calling fn(k, voxel) for each:
  /// one test per brick (bricks the box holds whole go at once).
  template <class Fn>
  void TakeBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, Fn&& fn) {
    for (auto it = bricks_.begin(); it != bricks_.end();) {
      const Eigen::Vector3i b = UnpackVoxelKey(it->first);
      const Eigen::Vector3i b_lo = b * kBlockEdge, b_hi = b_lo + Eigen::Vector3i::Constant(kBlockEdge - 1);
      if ((b_hi.array() < lo.array()).any() || (b_lo.array() > hi.array()).any()) {
        ++it;
        continue;
      }
      Brick& brick = it->second;
      if ((b_lo.array() >= lo.array()).all() && (b_hi.array() <= hi.array()).all()) {
        for (const Entry& e : brick) fn(IndexOf(b, e.local), e.voxel);
        voxels_ -= brick.size();
        it = bricks_.erase(it);
        continue;
      }
      // Part of the brick in the box (not on the volume's grid): voxel by voxel.
      size_t kept = 0;
      for (const Entry& e : brick) {
        const Eigen::Vector3i k = IndexOf(b, e.local);
        if ((k.array() >= lo.array()).all() && (k.array() <= hi.array()).all()) {
          fn(k, e.voxel);
        } else {
          brick[kept++] = e;
        }
      }
      voxels_ -= brick.size() - kept;
      brick.resize(kept);
      it = kept == 0 ? bricks_.erase(it) : std::next(it);
    }
  }
  void Clear() {
    bricks_.clear();
    voxels_ = 0;
  }

 private:
  static int FloorDiv(int v) { return v >= 0 ? v / kBlockEdge : -((-v + kBlockEdge - 1) / kBlockEdge); }
  static uint16_t LocalOf(const Eigen::Vector3i& k, const Eigen::Vector3i& b) {
    const Eigen::Vector3i l = k - b * kBlockEdge;
    return static_cast<uint16_t>((l.z() * kBlockEdge + l.y()) * kBlockEdge + l.x());
  }

  std::unordered_map<uint64_t, Brick> bricks_;  // PackVoxelKey(brick index)
  size_t voxels_ = 0;
};

}  // namespace frontel::tsdf
