#pragma once
// Pinhole camera with a valid depth range. Camera frame C: x right, y down,
// z forward. Pixel (u, v) = (fx x/z + cx, fy y/z + cy); the centre of pixel
// (0, 0) is at (0, 0), so the image spans [-0.5, width - 0.5).

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>

namespace frontel {

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 528.0;
  double fy = 528.0;
  double cx = 319.5;
  double cy = 239.5;
  double min_range_m = 0.5;  ///< nearest valid depth (z)
  double max_range_m = 4.0;  ///< farthest valid depth (z)

  /// Throws std::invalid_argument naming the first bad field (sizes > 0,
  /// focal lengths > 0, finite principal point, 0 <= min < max, all finite).
  void Validate() const;

  /// Pixel of p_C, or nothing when p_C is behind the camera (z <= 0).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const;

  /// Point at depth z (along the optical axis) through pixel (u, v).
  Eigen::Vector3d Unproject(double u, double v, double z) const;

  /// True when p_C projects inside the image and its depth is in range.
  bool Sees(const Eigen::Vector3d& p_C) const;

  /// True when a sphere may intersect the viewing frustum (conservative:
  /// never false for a sphere that does; used for culling).
  bool SphereMayBeVisible(const Eigen::Vector3d& center_C, double radius) const;

  /// Half field of view along x, radians (paper: about 30° for a Kinect).
  double HalfFovX() const;
  /// Half field of view along y, radians.
  double HalfFovY() const;
  /// Half angle between the optical axis and the image corner ray, radians.
  double HalfFovDiagonal() const;
};

}  // namespace frontel
