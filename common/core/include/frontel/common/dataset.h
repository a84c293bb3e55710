#pragma once
// Recorded RGB-D datasets as posed depth frames, in two layouts:
//  - Open3D: depth/*.png, trajectory.log (per frame a header line, then the
//    4x4 camera-to-world matrix X_WC), camera_intrinsics.json; depth in mm.
//  - TUM RGB-D: depth.txt ("timestamp file"), groundtruth.txt ("timestamp tx
//    ty tz qx qy qz qw", camera-to-world), depth scale 5000 per metre; the
//    camera model is given (TUM ships none in the folder).

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "frontel/common/camera.h"

namespace frontel {

struct DatasetFrame {
  std::string depth_path;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  double timestamp_s = 0;  ///< from the dataset; index / 30 Hz where it has none
};

struct Dataset {
  std::string layout;  ///< "open3d" or "tum"
  PinholeCamera camera;
  float depth_unit_m = 0.001f;
  std::vector<DatasetFrame> frames;
};

/// Reads the folder's layout; throws std::runtime_error naming the file and
/// line of any problem (missing file, bad matrix, frames without poses).
Dataset LoadDataset(const std::string& folder, const PinholeCamera& tum_camera = PinholeCamera());
Dataset LoadOpen3dDataset(const std::string& folder);
Dataset LoadTumDataset(const std::string& folder, const PinholeCamera& camera);

}  // namespace frontel
