#include "frontel/common/camera.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace frontel {
namespace {

void Require(bool ok, const char* field, const std::string& why, double value) {
  if (!ok) {
    std::ostringstream message;
    message << "camera " << field << " = " << value << ": " << why;
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

void PinholeCamera::Validate() const {
  Require(width > 0, "width", "must be > 0", width);
  Require(height > 0, "height", "must be > 0", height);
  Require(std::isfinite(fx) && fx > 0, "fx", "must be finite and > 0", fx);
  Require(std::isfinite(fy) && fy > 0, "fy", "must be finite and > 0", fy);
  Require(std::isfinite(cx), "cx", "must be finite", cx);
  Require(std::isfinite(cy), "cy", "must be finite", cy);
  Require(std::isfinite(min_range_m) && min_range_m >= 0, "min_range_m", "must be finite and >= 0",
          min_range_m);
  Require(std::isfinite(max_range_m) && max_range_m > min_range_m, "max_range_m",
          "must be finite and > min_range_m", max_range_m);
}

std::optional<Eigen::Vector2d> PinholeCamera::Project(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() > 0)) return std::nullopt;
  return Eigen::Vector2d(fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy);
}

Eigen::Vector3d PinholeCamera::Unproject(double u, double v, double z) const {
  return Eigen::Vector3d((u - cx) * z / fx, (v - cy) * z / fy, z);
}

bool PinholeCamera::Sees(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() >= min_range_m && p_C.z() <= max_range_m)) return false;
  const auto uv = Project(p_C);
  return uv && uv->x() >= -0.5 && uv->x() < width - 0.5 && uv->y() >= -0.5 && uv->y() < height - 0.5;
}

bool PinholeCamera::SphereMayBeVisible(const Eigen::Vector3d& center_C, double radius) const {
  if (center_C.z() + radius < min_range_m || center_C.z() - radius > max_range_m) return false;
  // Side planes through the optical centre and the image borders; inward unit normals.
  const double left = -0.5 - cx, right = width - 0.5 - cx;
  const double top = -0.5 - cy, bottom = height - 0.5 - cy;
  const std::array<Eigen::Vector3d, 4> normals = {
      Eigen::Vector3d(fx, 0, -left).normalized(), Eigen::Vector3d(-fx, 0, right).normalized(),
      Eigen::Vector3d(0, fy, -top).normalized(), Eigen::Vector3d(0, -fy, bottom).normalized()};
  for (const auto& n : normals) {
    if (n.dot(center_C) < -radius) return false;
  }
  return true;
}

double PinholeCamera::HalfFovX() const {
  return std::max(std::atan((cx + 0.5) / fx), std::atan((width - 0.5 - cx) / fx));
}

double PinholeCamera::HalfFovY() const {
  return std::max(std::atan((cy + 0.5) / fy), std::atan((height - 0.5 - cy) / fy));
}

double PinholeCamera::HalfFovDiagonal() const {
  const double dx = std::max(cx + 0.5, width - 0.5 - cx) / fx;
  const double dy = std::max(cy + 0.5, height - 0.5 - cy) / fy;
  return std::atan(std::sqrt(dx * dx + dy * dy));
}

}  // namespace frontel
