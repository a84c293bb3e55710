#pragma once
// The ray-casting baselines of Sec. IV-A, on the TSDF volume: per view, every
// pixel ray is marched until its first non-empty voxel. RCP: the gain of
// eq. 14, Σ (|o_ij| / F)² over pixels whose first non-empty voxel is unknown
// (frontier). RCV: the number of unique unknown voxels hit (a visited-bit
// volume, cleared per view). Rays leaving the volume's interior score 0.
//
// Missing (issue 5): the simulated shift (a volume centred on each view's POI
// built from the point cloud and Ω) — views are scored on the current volume.

#include <cstdint>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

struct RayCastScore {
  double rcp_gain_m2 = 0;          ///< eq. 14 on the ray-cast image
  int64_t rcv_unknown_voxels = 0;  ///< unique unknown voxels hit
  int64_t frontier_pixels = 0;
};

class RayCaster {
 public:
  /// skip_empty_blocks: cross blocks of known-empty voxels in one step (the
  /// result is the same; false is the brute-force oracle of the tests).
  explicit RayCaster(const TsdfVolume& volume, bool skip_empty_blocks = true);
  /// Scores one view X_WC; rays run from the camera's min to max range.
  /// Throws std::invalid_argument for a bad camera or pose.
  RayCastScore Score(const PinholeCamera& camera, const Isometry3& X_WC);

 private:
  const TsdfVolume& volume_;
  bool skip_empty_blocks_;
  std::vector<uint8_t> visited_;  // per voxel, for RCV
};

}  // namespace frontel::tsdf
