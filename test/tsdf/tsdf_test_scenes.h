#pragma once
// Analytic scenes for the TSDF tests: exact depth images of a plane and a
// sphere seen by a pinhole camera.

#include <cmath>
#include <opencv2/core.hpp>

#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"

namespace frontel::tsdf::test {

/// A small camera (fast tests) with the Kinect's field of view.
inline PinholeCamera SmallCamera() {
  PinholeCamera camera;
  camera.width = 160;
  camera.height = 120;
  camera.fx = camera.fy = 525.0 / 4;
  camera.cx = 79.5;
  camera.cy = 59.5;
  camera.min_range_m = 0.05;
  camera.max_range_m = 4.0;
  return camera;
}

/// Depth (z_C) of the plane {p_W : n_W·p_W = offset} per pixel, 0 where the
/// ray misses it (behind the camera or parallel).
inline cv::Mat PlaneDepth(const PinholeCamera& camera, const Isometry3& X_WC, const Eigen::Vector3d& n_W,
                          double offset) {
  cv::Mat depth(camera.height, camera.width, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray_W = X_WC.linear() * camera.Unproject(u, v, 1.0);  // z_C = 1
      const double denom = n_W.dot(ray_W);
      if (std::abs(denom) < 1e-9) continue;
      const double z = (offset - n_W.dot(X_WC.translation())) / denom;
      if (z > 0) depth.at<float>(v, u) = static_cast<float>(z);
    }
  return depth;
}

/// Depth (z_C) of the nearer intersection with a sphere, 0 where the ray misses.
inline cv::Mat SphereDepth(const PinholeCamera& camera, const Isometry3& X_WC, const Eigen::Vector3d& c_W,
                           double radius) {
  cv::Mat depth(camera.height, camera.width, CV_32FC1, cv::Scalar(0));
  const Eigen::Vector3d o = X_WC.translation();
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray_W = X_WC.linear() * camera.Unproject(u, v, 1.0);
      // |o + z ray - c|² = r²
      const double a = ray_W.squaredNorm(), b = 2 * ray_W.dot(o - c_W),
                   c = (o - c_W).squaredNorm() - radius * radius;
      const double disc = b * b - 4 * a * c;
      if (disc < 0) continue;
      const double z = (-b - std::sqrt(disc)) / (2 * a);
      if (z > 0) depth.at<float>(v, u) = static_cast<float>(z);
    }
  return depth;
}

/// The camera at eye_W with the identity orientation (looking along +z_W).
inline Isometry3 CameraAt(const Eigen::Vector3d& eye_W) {
  Isometry3 X_WC = Isometry3::Identity();
  X_WC.translation() = eye_W;
  return X_WC;
}

}  // namespace frontel::tsdf::test
