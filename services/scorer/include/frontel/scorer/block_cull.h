#pragma once
// Which map blocks a view has to draw, for both renderer backends: a block
// is skipped when its bounding sphere lies outside the view's frustum, beyond
// its maximum range, or wholly farther from the camera than every point the
// view can count. The last is exact: only disks centred inside the predicted
// volume are counted, so every counted hit lies within the volume grown by
// the largest disk radius; a block wholly farther than that region meets each
// ray behind every counted hit, where it can neither win nor occlude a
// counted pixel (o_ij there is 0 with or without it). Nearer than the
// minimum range is never culled: such disks occlude.

#include <Eigen/Geometry>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

// Bounding spheres are enlarged by this (plus this fraction of their
// distance) before culling: a float hit a hair outside the sphere.
inline constexpr double kCullMarginM = 1e-3;
inline constexpr double kCullMarginRelative = 1e-4;

/// The block's disks split into cells of edge cell_m (cell index
/// floor(p / cell_m) as key), in order of their keys, each with its bounds
/// (ComputeBounds), disks in their order within a cell; cell_m <= 0 or not
/// finite: the block whole. Smaller cells cull more finely (the benchmark
/// map: 0.125 m cells about 1.4x faster than 0.25 m blocks, 0.0625 m slower
/// again by the per-cell cost).
std::vector<DiskBlock> SplitIntoCells(DiskBlock block, double cell_m);

/// The largest disk radius of the map, m (0 for none).
double MaxDiskRadius(const std::vector<DiskBlock>& blocks);

class BlockCuller {
 public:
  /// frustum: the render's camera (a roll group's big image for roll sharing);
  /// its minimum range is ignored.
  BlockCuller(const PinholeCamera& frustum, const View& view, double max_disk_radius_m);

  /// Whether the block may write a pixel the view counts or one in front of
  /// such a pixel; center_C: the block's centre in the camera frame.
  bool MayMatter(const Eigen::Vector3f& center_W, double radius_m, Eigen::Vector3d* center_C) const;
  bool MayMatter(const DiskBlock& block, Eigen::Vector3d* center_C) const {
    return MayMatter(block.center_W, block.radius_m, center_C);
  }
  /// Half edge of the counted box (the predicted volume grown by the largest
  /// disk radius and half a pixel's angle at its farthest corner), m, and
  /// whether the eye lies inside it: then the hull of the eye and the box is
  /// the box, and a disk whose sphere lies outside the box neither counts nor
  /// occludes a counted hit (the per-disk form of the hull test of MayMatter).
  double counted_box_half_m() const { return box_half_m_; }
  bool eye_in_counted_box() const {
    return ((eye_W_ - box_center_W_).cwiseAbs().array() < box_half_m_).all();
  }
  /// Margin added to a bounding sphere at camera-frame centre c_C, m.
  static double Margin(const Eigen::Vector3d& c_C) { return kCullMarginM + kCullMarginRelative * c_C.norm(); }

 private:
  PinholeCamera frustum_;
  Eigen::Isometry3d X_CW_;
  double counted_far_m_;  ///< farthest distance from the camera of a counted hit
  /// A lower bound of the distance from c_W to the convex hull of the eye and
  /// the counted box (every segment from the eye to a counted hit lies in it).
  double HullDistanceLowerBound(const Eigen::Vector3d& c_W) const;
  Eigen::Vector3d eye_W_, box_center_W_;
  double box_half_m_ = 0;        ///< the counted box's half edge (grown), m
  double inv_focal_ = 0;         ///< half a pixel's angle, twice (rad)
  double hull_lipschitz_m_ = 0;  ///< bounds the hull distance's change per unit of the search parameter
};

}  // namespace frontel::scorer
