#include "frontel/common/lcm_conversions.h"

namespace frontel {

Isometry3 PoseFromLcm(const pose_t& pose) {
  return MakePose(
      Eigen::Vector3d(pose.position[0], pose.position[1], pose.position[2]),
      Eigen::Vector4d(pose.orientation[0], pose.orientation[1], pose.orientation[2], pose.orientation[3]));
}

pose_t PoseToLcm(const Isometry3& X) {
  pose_t pose{};
  const Eigen::Quaterniond q(X.rotation());
  for (int i = 0; i < 3; ++i) pose.position[i] = X.translation()[i];
  pose.orientation[0] = q.w();
  pose.orientation[1] = q.x();
  pose.orientation[2] = q.y();
  pose.orientation[3] = q.z();
  return pose;
}

PinholeCamera CameraFromLcm(const camera_intrinsics_t& m) {
  PinholeCamera camera{m.width, m.height, m.fx, m.fy, m.cx, m.cy, m.min_range_m, m.max_range_m};
  camera.Validate();
  return camera;
}

camera_intrinsics_t CameraToLcm(const PinholeCamera& c) {
  camera_intrinsics_t m{};
  m.width = c.width;
  m.height = c.height;
  m.fx = c.fx;
  m.fy = c.fy;
  m.cx = c.cx;
  m.cy = c.cy;
  m.min_range_m = static_cast<float>(c.min_range_m);
  m.max_range_m = static_cast<float>(c.max_range_m);
  return m;
}

}  // namespace frontel
