#pragma once
// Parameters of frontel-tsdf (config/system.yaml, services.frontel-tsdf).

#include "frontel/common/config.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

struct TsdfParams {
  VolumeParams volume;
  /// Depth beyond this is no measurement (Open3D's depth_trunc), m.
  double max_depth_m = 3.0;
  /// Depth nearer than this is no measurement, m.
  double min_depth_m = 0.0;

  template <class V>
  void Visit(V& v) {
    v("volume", volume, "TSDF volume (paper: 512 voxels of 2.9 mm, v_max 3 cm)");
    v("max_depth_m", max_depth_m, "depth beyond this is ignored, m", config::Positive<double>());
    v("min_depth_m", min_depth_m, "depth nearer than this is ignored, m", config::NonNegative<double>());
  }
};

}  // namespace frontel::tsdf
