#include "frontel/tsdf/point_cloud.h"

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace frontel::tsdf {

static_assert(sizeof(TsdfPointCloud::Entry) == 6 && offsetof(TsdfPointCloud::Entry, voxel) == 2,
              "a brick's entries are the checkpoint's cloud entries byte for byte");

namespace {

using Entry = TsdfPointCloud::Entry;

auto LocalLess = [](const Entry& e, uint16_t local) { return e.local < local; };

}  // namespace

const Voxel* TsdfPointCloud::Find(const Eigen::Vector3i& k) const {
  const Eigen::Vector3i b = BrickOf(k);
  const auto it = bricks_.find(PackVoxelKey(b));
  if (it == bricks_.end()) return nullptr;
  const uint16_t local = LocalOf(k, b);
  const auto at = std::lower_bound(it->second.begin(), it->second.end(), local, LocalLess);
  return at != it->second.end() && at->local == local ? &at->voxel : nullptr;
}

void TsdfPointCloud::Set(const Eigen::Vector3i& k, const Voxel& voxel) {
  const Eigen::Vector3i b = BrickOf(k);
  Brick& brick = bricks_[PackVoxelKey(b)];
  const uint16_t local = LocalOf(k, b);
  const auto at = std::lower_bound(brick.begin(), brick.end(), local, LocalLess);
  if (at != brick.end() && at->local == local) {
    at->voxel = voxel;
  } else {
    brick.insert(at, Entry{local, voxel});
    ++voxels_;
  }
}

void TsdfPointCloud::Erase(const Eigen::Vector3i& k) {
  const Eigen::Vector3i b = BrickOf(k);
  const auto it = bricks_.find(PackVoxelKey(b));
  if (it == bricks_.end()) return;
  const uint16_t local = LocalOf(k, b);
  Brick& brick = it->second;
  const auto at = std::lower_bound(brick.begin(), brick.end(), local, LocalLess);
  if (at == brick.end() || at->local != local) return;
  brick.erase(at);
  --voxels_;
  if (brick.empty()) bricks_.erase(it);
}

void TsdfPointCloud::EraseBrick(const Eigen::Vector3i& b) {
  const auto it = bricks_.find(PackVoxelKey(b));
  if (it == bricks_.end()) return;
  voxels_ -= it->second.size();
  bricks_.erase(it);
}

void TsdfPointCloud::Merge(const Eigen::Vector3i& b, Brick entries) {
  for (const Entry& e : entries)
    if (e.local >= TsdfVolume::kBlockVoxels)
      throw std::invalid_argument("TsdfPointCloud::Merge: entry " + std::to_string(e.local) + " outside its brick");
  if (entries.empty()) return;
  // In order of local, the last of equal ones kept (as Set() in turn).
  const bool ordered = std::adjacent_find(entries.begin(), entries.end(), [](const Entry& x, const Entry& y) {
                         return x.local >= y.local;
                       }) == entries.end();
  if (!ordered) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const Entry& x, const Entry& y) { return x.local < y.local; });
    size_t n = 0;
    for (size_t i = 0; i < entries.size(); ++i) {
      if (i + 1 < entries.size() && entries[i + 1].local == entries[i].local) continue;
      entries[n++] = entries[i];
    }
    entries.resize(n);
  }
  Brick& brick = bricks_[PackVoxelKey(b)];
  voxels_ -= brick.size();
  if (brick.empty()) {
    brick = std::move(entries);
  } else {
    Brick merged;
    merged.reserve(brick.size() + entries.size());
    size_t i = 0, j = 0;
    while (i < brick.size() || j < entries.size()) {
      if (j == entries.size() || (i < brick.size() && brick[i].local < entries[j].local)) {
        merged.push_back(brick[i++]);
      } else {
        if (i < brick.size() && brick[i].local == entries[j].local) ++i;  // replaced
        merged.push_back(entries[j++]);
      }
    }
    brick = std::move(merged);
  }
  voxels_ += brick.size();
}

}  // namespace frontel::tsdf
