#pragma once
// The posed depth frame the tsdf bus tests publish: a plane at kPlaneZ seen
// from a camera looking straight down from (x, 0, kCameraZ), 80x60 pixels.

#include <cmath>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/geometry.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"

namespace frontel::tsdf {

constexpr double kPlaneZ = 0.3;
constexpr double kCameraZ = 0.8;

inline depth_frame_t PlaneFrame(int64_t id, double x = 0) {
  PinholeCamera camera;
  camera.width = 80;
  camera.height = 60;
  camera.fx = camera.fy = 60;
  camera.cx = 39.5;
  camera.cy = 29.5;
  camera.min_range_m = 0.1;
  camera.max_range_m = 3.0;
  const cv::Mat depth(camera.height, camera.width, CV_16UC1,
                      cv::Scalar(static_cast<int>(std::lround((kCameraZ - kPlaneZ) * 1000))));
  depth_frame_t f{};
  f.image = EncodeDepth(depth, camera, depth_image_t::ENCODING_RAW_U16, 0.001f);
  f.utime = f.image.utime = f.image.sensor_utime = NowUtime();
  f.image.camera_id = "test";
  f.image.sequence = id;
  f.frame_id = id;
  f.X_WC = PoseToLcm(MakePose(Eigen::Vector3d(x, 0, kCameraZ), Eigen::Vector4d(0, 1, 0, 0)));
  f.pose_source = depth_frame_t::POSE_SOURCE_GROUND_TRUTH;
  f.arm_at_rest = true;
  return f;
}

}  // namespace frontel::tsdf
