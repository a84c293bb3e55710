#include "frontel/scorer/block_cull.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace frontel::scorer {

std::vector<DiskBlock> SplitIntoCells(DiskBlock block, double cell_m) {
  std::vector<DiskBlock> cells;
  if (!(cell_m > 0) || !std::isfinite(cell_m)) {
    ComputeBounds(&block);
    cells.push_back(std::move(block));
    return cells;
  }
  std::map<std::array<int32_t, 3>, DiskBlock> by_key;
  for (const Disk& d : block.disks) {
    std::array<int32_t, 3> key;
    for (int a = 0; a < 3; ++a) key[a] = static_cast<int32_t>(std::floor(d.p_W[a] / cell_m));
    DiskBlock& cell = by_key[key];
    cell.key = key;
    cell.disks.push_back(d);
  }
  for (auto& [key, cell] : by_key) {
    ComputeBounds(&cell);
    cells.push_back(std::move(cell));
  }
  return cells;
}

double MaxDiskRadius(const std::vector<DiskBlock>& blocks) {
  double r = 0;
  for (const DiskBlock& b : blocks) r = std::max<double>(r, b.max_disk_radius_m);
  return r;
}

BlockCuller::BlockCuller(const PinholeCamera& frustum, const View& view, double max_disk_radius_m)
    : frustum_(frustum), X_CW_(view.X_WC.inverse()) {
  frustum_.min_range_m = 0;
  // The predicted volume grown by the largest disk: every counted hit is inside.
  const double half = view.volume_size_m / 2 + max_disk_radius_m;
  const Eigen::Vector3d eye_W = view.X_WC.translation();
  counted_far_m_ = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d s((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
    counted_far_m_ = std::max(counted_far_m_, (view.volume_center_W + half * s - eye_W).norm());
  }
  // A sub-pixel disk writes its centre's depth at the pixel nearest its
  // centre, whose ray is up to half a pixel off: depth along one ray and
  // distance along another differ by up to that angle.
  counted_far_m_ *= 1 + 1 / std::min(frustum.fx, frustum.fy);
}

bool BlockCuller::MayMatter(const Eigen::Vector3f& center_W, double radius_m, Eigen::Vector3d* center_C) const {
  const Eigen::Vector3d c_C = X_CW_ * center_W.cast<double>();
  if (center_C) *center_C = c_C;
  const double radius = radius_m + Margin(c_C);
  if (c_C.norm() - radius > counted_far_m_) return false;
  return frustum_.SphereMayBeVisible(c_C, radius);
}

}  // namespace frontel::scorer
