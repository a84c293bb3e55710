#pragma once
// Open3D's UniformTSDFVolume on the frames we fuse: the reference of the
// speed benchmark and of the surface-agreement test.

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>

#include <cstring>
#include <memory>
#include <opencv2/core.hpp>

#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"

namespace frontel::tsdf::test {

/// An RGBD image for Open3D from a CV_16UC1 depth (mm) and a blank intensity,
/// depth beyond max_depth_m dropped as Open3D's depth_trunc does.
inline std::shared_ptr<open3d::geometry::RGBDImage> Open3dRgbd(const cv::Mat& depth_mm, double max_depth_m) {
  open3d::geometry::Image depth, color;
  depth.Prepare(depth_mm.cols, depth_mm.rows, 1, 2);
  for (int v = 0; v < depth_mm.rows; ++v)
    std::memcpy(depth.data_.data() + static_cast<size_t>(v) * depth_mm.cols * 2, depth_mm.ptr(v),
                depth_mm.cols * 2);
  color.Prepare(depth_mm.cols, depth_mm.rows, 1, 1);
  return open3d::geometry::RGBDImage::CreateFromColorAndDepth(color, depth, 1000.0, max_depth_m, true);
}

inline open3d::camera::PinholeCameraIntrinsic Open3dIntrinsic(const PinholeCamera& camera) {
  return open3d::camera::PinholeCameraIntrinsic(camera.width, camera.height, camera.fx, camera.fy, camera.cx,
                                                camera.cy);
}

/// Open3D's extrinsic is the world-to-camera transform X_CW.
inline Eigen::Matrix4d Open3dExtrinsic(const Isometry3& X_WC) { return X_WC.inverse().matrix(); }

}  // namespace frontel::tsdf::test
