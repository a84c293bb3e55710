#include "services/scorer/block_cull.h"

#include <algorithm>

namespace frontel::scorer {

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
}

bool BlockCuller::MayMatter(const Eigen::Vector3f& center_W, double radius_m, Eigen::Vector3d* center_C) const {
  const Eigen::Vector3d c_C = X_CW_ * center_W.cast<double>();
  if (center_C) *center_C = c_C;
  const double radius = radius_m + Margin(c_C);
  if (c_C.norm() - radius > counted_far_m_) return false;
  return frustum_.SphereMayBeVisible(c_C, radius);
}

}  // namespace frontel::scorer
