#pragma once
// Where frontel-tsdf puts its TSDF volume when it centres it on a point: the
// one rule that frontel-tsdf and whoever predicts its volume (the executive's
// SCORE_REQUEST and OBSERVE) must share (DESIGN.md §5). frontel-tsdf places
// its volume with it and announces the grid's numbers in TSDF_STATUS
// (tsdf_status_t); a predictor applies the same functions to the announced
// numbers, never to the tsdf's config. No LCM in here.

#include <Eigen/Core>
#include <string>

namespace frontel {

/// A cube of voxels³ voxels of edge voxel_m on the global voxel grid (voxel
/// k covers [k e, (k + 1) e), DESIGN.md §6) whose local voxel 0, its origin,
/// is a global voxel index that is a multiple of snap_voxels on each axis
/// (frontel-tsdf: 8, so the volume's blocks coincide with the octree's bricks).
/// The centres such a volume can take are (origin + voxels/2) voxel_m: a grid
/// of step snap_voxels voxel_m, offset by half a voxel when voxels is odd.
struct VolumeGrid {
  /// The faces' voxels a view is not predicted in (the executive's SRP volume):
  /// the frontels on the volume's faces bound what lies outside it, which no
  /// view can observe.
  static constexpr int kPredictionMarginVoxels = 2;

  int voxels = 0;       ///< voxels per edge (c_max)
  double voxel_m = 0;   ///< voxel edge e, m
  int snap_voxels = 1;  ///< the origin is a multiple of this on each axis, voxels

  /// Throws std::invalid_argument naming the first bad field: voxels and
  /// snap_voxels in [1, 2^20], voxel_m finite and in (0, 1000] m.
  void Validate() const;

  /// The volume's edge, m.
  double Edge() const { return voxels * voxel_m; }
  /// The edge a view is predicted in: kPredictionMarginVoxels off each face, m.
  double PredictedEdge() const { return (voxels - 2 * kPredictionMarginVoxels) * voxel_m; }

  /// The origin of the volume centred on center_W: on each axis the multiple
  /// of snap_voxels nearest to center/voxel_m - voxels/2 (a tie goes to the
  /// one farther from zero). Throws std::invalid_argument for a centre that
  /// is not finite or whose origin does not fit in ±2^30 voxels.
  Eigen::Vector3i OriginFor(const Eigen::Vector3d& center_W) const;
  /// The centre of the volume whose local voxel 0 is origin_k, m.
  Eigen::Vector3d CenterOf(const Eigen::Vector3i& origin_k) const;
  /// The centre the volume takes when centred on center_W, m.
  Eigen::Vector3d SnappedCenter(const Eigen::Vector3d& center_W) const {
    return CenterOf(OriginFor(center_W));
  }
  /// Whether center_W is a centre the volume can take (SnappedCenter of
  /// itself within a thousandth of a voxel on each axis).
  bool IsSnappedCenter(const Eigen::Vector3d& center_W) const;

  /// "512 voxels of 0.0029 m (1.4848 m), origin on multiples of 8 voxels".
  std::string ToString() const;
};

}  // namespace frontel
