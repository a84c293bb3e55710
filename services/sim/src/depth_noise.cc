#include "frontel/sim/depth_noise.h"

#include <Eigen/Geometry>
#include <algorithm>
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
  const double cos_max2 = cos_max * cos_max;
  const double jump = params_.edge_jump_fraction;
  const int w = depth.cols, h = depth.rows;
  // Ray direction per column and row (z = 1): p_C = z (ray_x[u], ray_y[v], 1).
  std::vector<double> ray_x(w), ray_y(h);
  for (int u = 0; u < w; ++u) ray_x[u] = (u - camera.cx) / camera.fx;
  for (int v = 0; v < h; ++v) ray_y[v] = (v - camera.cy) / camera.fy;
  // Rows padded by one zero each side, and a zero row above and below: a
  // neighbour outside the image is "no return", without a bounds test.
  std::vector<float> zero_row(static_cast<size_t>(w) + 2, 0.0f);
  std::vector<float> padded(static_cast<size_t>(h) * (w + 2), 0.0f);
  for (int v = 0; v < h; ++v) std::copy_n(depth.ptr<float>(v), w, &padded[static_cast<size_t>(v) * (w + 2) + 1]);
  auto row_at = [&](int v) -> const float* {
    return (v < 0 || v >= h) ? zero_row.data() + 1 : &padded[static_cast<size_t>(v) * (w + 2) + 1];
  };
  for (int v = 0; v < h; ++v) {
    const float *up = row_at(v - 1), *row = row_at(v), *down = row_at(v + 1);
    const double ry = ray_y[v];
    const double ry_up = v > 0 ? ray_y[v - 1] : 0.0, ry_down = v + 1 < h ? ray_y[v + 1] : 0.0;
    uint8_t* missing_row = missing.ptr<uint8_t>(v);
    for (int u = 0; u < w; ++u) {
      const double z = row[u];
      if (!(z > 0)) continue;
      const double zl = row[u - 1], zr = row[u + 1], zu = up[u], zd = down[u];
      bool drop = false;
      if (jump > 0) {
        for (const double zn : {zr, zl, zd, zu}) {
          if (zn > 0 && std::abs(zn - z) > jump * std::min(z, zn)) drop = true;
        }
      }
      if (drop) {
        missing_row[u] = 255;
        continue;
      }
      // Tangents along u and v: central differences where both neighbours
      // return, else one-sided; none when neither does.
      const double rx = ray_x[u];
      const double rx_l = u > 0 ? ray_x[u - 1] : 0.0, rx_r = u + 1 < w ? ray_x[u + 1] : 0.0;
      const bool has_r = zr > 0, has_l = zl > 0, has_d = zd > 0, has_u = zu > 0;
      if (!(has_r || has_l) || !(has_d || has_u)) continue;
      // p = z (rx, ry, 1); t_u from the row, t_v from the column.
      const double ax = has_r ? zr * rx_r : z * rx, ay = has_r ? zr * ry : z * ry, az = has_r ? zr : z;
      const double bx = has_l ? zl * rx_l : z * rx, by = has_l ? zl * ry : z * ry, bz = has_l ? zl : z;
      const double tux = ax - bx, tuy = ay - by, tuz = az - bz;
      const double cx = has_d ? zd * rx : z * rx, cy = has_d ? zd * ry_down : z * ry, cz = has_d ? zd : z;
      const double dx = has_u ? zu * rx : z * rx, dy = has_u ? zu * ry_up : z * ry, dz = has_u ? zu : z;
      const double tvx = cx - dx, tvy = cy - dy, tvz = cz - dz;
      const double nx = tuy * tvz - tuz * tvy, ny = tuz * tvx - tux * tvz, nz = tux * tvy - tuy * tvx;
      // |n·ray| < cos_max |n| |ray|, squared (both sides >= 0).
      const double dot = nx * rx + ny * ry + nz;
      const double n2 = nx * nx + ny * ny + nz * nz, r2 = rx * rx + ry * ry + 1.0;
      if (n2 > 0 && dot * dot < cos_max2 * n2 * r2) missing_row[u] = 255;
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
  for (int v = 0; v < depth.rows; ++v) {
    const float* in_row = depth.ptr<float>(v);
    const uint8_t* missing_row = missing.ptr<uint8_t>(v);
    float* out_row = out.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const double z = in_row[u];
      if (!(z > 0) || missing_row[u]) continue;
      double noisy = z + AxialSigma(z) * random_.NextNormal();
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
    const float* in = depth_m.ptr<float>(v);
    uint16_t* out = mm.ptr<uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double z_mm = std::round(static_cast<double>(in[u]) * 1000.0);
      if (std::isfinite(z_mm) && z_mm > 0 && z_mm <= 65535) out[u] = static_cast<uint16_t>(z_mm);
    }
  }
  return mm;
}

}  // namespace frontel::sim
