#include "frontel/sim/depth_noise.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace frontel::sim {
namespace {

void CheckImage(const cv::Mat& depth, const PinholeCamera& camera) {
  if (depth.type() != CV_32FC1) throw std::invalid_argument("depth noise: expected a CV_32FC1 image");
  if (depth.cols != camera.width || depth.rows != camera.height) {
    throw std::invalid_argument("depth noise: image size differs from the camera's");
  }
}

}  // namespace

DepthNoise::DepthNoise(const DepthNoiseParams& params)
    : params_(params), random_(static_cast<uint64_t>(params.seed)) {}

double DepthNoise::AxialSigma(double z) const {
  const double d = z - params_.axial_c_m;
  return params_.axial_a_m + params_.axial_b_per_m * d * d;
}

double DepthNoise::QuantizationStep(double z) const {
  return z * z / (params_.focal_px * params_.baseline_m * params_.subpixel);
}

double DepthNoise::Quantize(double z) const {
  const double fb = params_.focal_px * params_.baseline_m;
  const double level = std::round(fb / z * params_.subpixel);
  return level > 0 ? fb * params_.subpixel / level : 0.0;
}

cv::Mat DepthNoise::MissingMask(const cv::Mat& depth, const PinholeCamera& camera) const {
  CheckImage(depth, camera);
  cv::Mat missing(depth.size(), CV_8UC1, cv::Scalar(0));
  const double cos_max = std::cos(params_.grazing_max_deg * std::numbers::pi / 180);
  const double jump = params_.edge_jump_fraction;
  const int w = depth.cols, h = depth.rows;
  // Ray direction per column and row (z = 1): p_C = z (ray_x[u], ray_y[v], 1).
  std::vector<double> ray_x(w), ray_y(h);
  for (int u = 0; u < w; ++u) ray_x[u] = (u - camera.cx) / camera.fx;
  for (int v = 0; v < h; ++v) ray_y[v] = (v - camera.cy) / camera.fy;
  auto z_at = [&](int u, int v) -> double {
    return (u < 0 || v < 0 || u >= w || v >= h) ? 0.0 : depth.ptr<float>(v)[u];
  };
  auto point = [&](int u, int v) {
    const double z = z_at(u, v);
    return Eigen::Vector3d(z * ray_x[u], z * ray_y[v], z);
  };
  // Tangent along (du, dv): central difference where both neighbours
  // return, else one-sided; false when neither does.
  auto tangent = [&](int u, int v, int du, int dv, Eigen::Vector3d& t) {
    const bool fwd = z_at(u + du, v + dv) > 0, back = z_at(u - du, v - dv) > 0;
    if (fwd && back) {
      t = point(u + du, v + dv) - point(u - du, v - dv);
    } else if (fwd) {
      t = point(u + du, v + dv) - point(u, v);
    } else if (back) {
      t = point(u, v) - point(u - du, v - dv);
    } else {
      return false;
    }
    return true;
  };
  for (int v = 0; v < h; ++v) {
    const float* row = depth.ptr<float>(v);
    uint8_t* missing_row = missing.ptr<uint8_t>(v);
    for (int u = 0; u < w; ++u) {
      const double z = row[u];
      if (!(z > 0)) continue;
      bool drop = false;
      if (jump > 0) {
        for (const double zn : {z_at(u + 1, v), z_at(u - 1, v), z_at(u, v + 1), z_at(u, v - 1)}) {
          if (zn > 0 && std::abs(zn - z) > jump * std::min(z, zn)) drop = true;
        }
      }
      Eigen::Vector3d t_u, t_v;
      if (!drop && tangent(u, v, 1, 0, t_u) && tangent(u, v, 0, 1, t_v)) {
        const Eigen::Vector3d n = t_u.cross(t_v);
        const Eigen::Vector3d ray(ray_x[u], ray_y[v], 1.0);
        const double denominator = n.norm() * ray.norm();
        if (denominator > 0 && std::abs(n.dot(ray)) < cos_max * denominator) drop = true;
      }
      if (drop) missing_row[u] = 255;
    }
  }
  return missing;
}

cv::Mat DepthNoise::Apply(const cv::Mat& depth, const PinholeCamera& camera) {
  CheckImage(depth, camera);
  if (!params_.enabled) return depth.clone();
  return ApplyWithMask(depth, MissingMask(depth, camera), camera);
}

cv::Mat DepthNoise::ApplyWithMask(const cv::Mat& depth, const cv::Mat& missing, const PinholeCamera& camera) {
  CheckImage(depth, camera);
  if (missing.type() != CV_8UC1 || missing.size() != depth.size())
    throw std::invalid_argument("depth noise: the missing mask must be CV_8UC1 of the image's size");
  if (!params_.enabled) return depth.clone();
  cv::Mat out(depth.size(), CV_32FC1, cv::Scalar(0));
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int v = 0; v < depth.rows; ++v) {
    const float* in_row = depth.ptr<float>(v);
    const uint8_t* missing_row = missing.ptr<uint8_t>(v);
    float* out_row = out.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const double z = in_row[u];
      if (!(z > 0) || missing_row[u]) continue;
      double noisy = z + AxialSigma(z) * normal(random_);
      if (params_.quantize && noisy > 0) noisy = Quantize(noisy);
      out_row[u] =
          (noisy >= camera.min_range_m && noisy <= camera.max_range_m) ? static_cast<float>(noisy) : 0.0f;
    }
  }
  return out;
}

cv::Mat DepthToMillimetres(const cv::Mat& depth_m) {
  if (depth_m.type() != CV_32FC1) throw std::invalid_argument("DepthToMillimetres: expected CV_32FC1");
  cv::Mat mm(depth_m.size(), CV_16UC1, cv::Scalar(0));
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      const double z_mm = std::round(static_cast<double>(depth_m.at<float>(v, u)) * 1000.0);
      if (std::isfinite(z_mm) && z_mm > 0 && z_mm <= 65535)
        mm.at<uint16_t>(v, u) = static_cast<uint16_t>(z_mm);
    }
  }
  return mm;
}

}  // namespace frontel::sim
