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
  // The hull of the eye and the counted box (see MayMatter): the box grown
  // by the same half-pixel angle at its farthest corner.
  eye_W_ = eye_W;
  box_center_W_ = view.volume_center_W;
  inv_focal_ = 1 / std::min(frustum.fx, frustum.fy);
  box_half_m_ = half + counted_far_m_ * inv_focal_;
  hull_lipschitz_m_ = counted_far_m_ + box_half_m_;
}

namespace {

// Distance from c to the axis-aligned cube of centre m and half edge h.
double CubeDistance(const Eigen::Vector3d& c, const Eigen::Vector3d& m, double h) {
  const Eigen::Vector3d d = ((c - m).cwiseAbs().array() - h).cwiseMax(0.0).matrix();
  return d.norm();
}

// Ternary-search steps for the hull distance: the bracket shrinks to
// (2/3)^kHullSteps of [0, 1] (about 1e-7).
constexpr int kHullSteps = 40;

}  // namespace

double BlockCuller::HullDistanceLowerBound(const Eigen::Vector3d& c_W) const {
  // The hull is the union over l in [0, 1] of the cubes of centre
  // e + l (m - e) and half edge l h; the distance to the cube at l is convex
  // in l (the hull is convex and the distance jointly convex), so a ternary
  // search finds its minimum; moving l by dl moves every point of the cube by
  // at most dl (|m - e| + sqrt(3) h) <= dl * hull_lipschitz_m_ * 2, which
  // bounds how far the bracket's best value can lie above the minimum.
  const Eigen::Vector3d axis = box_center_W_ - eye_W_;
  auto f = [&](double l) { return CubeDistance(c_W, eye_W_ + l * axis, l * box_half_m_); };
  double lo = 0, hi = 1;
  for (int step = 0; step < kHullSteps; ++step) {
    const double a = lo + (hi - lo) / 3, b = hi - (hi - lo) / 3;
    if (f(a) <= f(b)) {
      hi = b;
    } else {
      lo = a;
    }
  }
  const double best = std::min({f(lo), f(hi), f((lo + hi) / 2)});
  return best - (hi - lo) * 2 * hull_lipschitz_m_;
}

bool BlockCuller::MayMatter(const Eigen::Vector3f& center_W, double radius_m, Eigen::Vector3d* center_C) const {
  const Eigen::Vector3d c_C = X_CW_ * center_W.cast<double>();
  if (center_C) *center_C = c_C;
  const double radius = radius_m + Margin(c_C);
  if (c_C.norm() - radius > counted_far_m_) return false;
  if (!frustum_.SphereMayBeVisible(c_C, radius)) return false;
  // Outside the hull of the eye and the counted box: every disk of the block
  // is centred outside the volume (uncounted), and none lies on a segment
  // from the eye to a counted hit, so it neither counts nor occludes what
  // counts (a sub-pixel disk writes its depth up to half a pixel off its
  // ray: the sphere grown by that angle, as the box is).
  const Eigen::Vector3d c_W = center_W.cast<double>();
  const double grown = radius + c_C.norm() * inv_focal_;
  if (CubeDistance(c_W, box_center_W_, box_half_m_) <= grown) return true;
  return HullDistanceLowerBound(c_W) <= grown;
}

}  // namespace frontel::scorer
