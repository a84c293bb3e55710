#pragma once
// Offline inputs and outputs of frontel-tsdf: an Open3D-style dataset folder
// (trajectory.log of camera-to-world 4x4 matrices, depth/*.png in mm,
// camera_intrinsics.json) and Σ/Φ written as PLY point clouds with normals.

#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"
#include "frontel/tsdf/extraction.h"

namespace frontel::tsdf {

struct DatasetFrame {
  std::string depth_path;
  Isometry3 X_WC;
};

struct Dataset {
  PinholeCamera camera;
  double depth_unit_m = 0.001;
  std::vector<DatasetFrame> frames;
};

/// Reads DIR/trajectory.log (per frame a "id id id" header line, then 4 rows
/// of X_WC), DIR/camera_intrinsics.json and the sorted DIR/depth/*.png.
/// Throws std::runtime_error naming the file and line of any problem
/// (missing file, non-finite or non-rigid pose, frame count mismatch).
Dataset LoadOpen3dDataset(const std::string& dir);

/// Writes elements as a binary little-endian PLY: x y z nx ny nz radius
/// (float32, world frame, m). Throws std::runtime_error if it cannot write.
void WritePly(const std::string& path, const std::vector<Element>& elements, double voxel_m);

}  // namespace frontel::tsdf
