#include "services/scorer/cpu_splatter.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

namespace frontel::scorer {
namespace {

// Disks this close to the camera plane are not projected (the GL path's near clip).
constexpr double kNearClipM = 1e-3;

}  // namespace

CpuSplatter::CpuSplatter(const PinholeCamera& camera, int threads) : camera_(camera) {
  camera_.Validate();
  threads_ = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  // The paper's bound uses the horizontal half field of view; the image
  // corner is the worst case, so we use the diagonal one (never smaller).
  sprite_scale_ = 1.0 / std::cos(camera_.HalfFovDiagonal());
}

void CpuSplatter::RenderInto(const std::vector<Disk>& disks, const View& view, ViewImage* image,
                             std::vector<float>* depth) const {
  const int w = camera_.width, h = camera_.height;
  image->width = w;
  image->height = h;
  image->o.assign(static_cast<size_t>(w) * h, 0.0f);
  image->frontel_r.assign(static_cast<size_t>(w) * h, 0.0f);
  depth->assign(static_cast<size_t>(w) * h, std::numeric_limits<float>::infinity());

  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  const Eigen::Matrix3f R_CW = X_CW.linear().cast<float>();
  const Eigen::Vector3f p_CW = X_CW.translation().cast<float>();
  const Eigen::Vector3f center_W = view.volume_center_W.cast<float>();
  const float half_volume = static_cast<float>(view.volume_size_m / 2);
  const float fx = static_cast<float>(camera_.fx), fy = static_cast<float>(camera_.fy);
  const float cx = static_cast<float>(camera_.cx), cy = static_cast<float>(camera_.cy);
  const float min_range = static_cast<float>(camera_.min_range_m),
              max_range = static_cast<float>(camera_.max_range_m);
  const float focal = std::max(fx, fy);

  for (const Disk& disk : disks) {
    const Eigen::Vector3f p = R_CW * disk.p_W + p_CW;
    if (p.z() < kNearClipM) continue;
    const float r = disk.radius_m;
    // Sprite: eq. 9 (l = 2 F r / z) enlarged by 1/cos(HFOV) (eq. 10); the
    // disk may reach nearer than its centre, so size it by its nearest point.
    const float z_near = std::max(static_cast<float>(kNearClipM), p.z() - r);
    const float half = static_cast<float>(sprite_scale_) * focal * r / z_near;
    const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
    const int i0 = std::max(0, static_cast<int>(std::floor(u - half + 0.5f)));
    const int i1 = std::min(w - 1, static_cast<int>(std::floor(u + half + 0.5f)));
    const int j0 = std::max(0, static_cast<int>(std::floor(v - half + 0.5f)));
    const int j1 = std::min(h - 1, static_cast<int>(std::floor(v + half + 0.5f)));
    if (i0 > i1 || j0 > j1) continue;

    const Eigen::Vector3f n = R_CW * disk.n_W;
    const float n_dot_p = n.dot(p);
    const bool inside_volume = (disk.p_W - center_W).cwiseAbs().maxCoeff() <= half_volume;
    auto write = [&](size_t k, float t) {
      if (t >= (*depth)[k]) return;
      (*depth)[k] = t;
      const bool counted = inside_volume && t >= min_range && t <= max_range;
      image->o[k] = !counted ? 0.0f : disk.frontel ? -t : t;
      image->frontel_r[k] = counted && disk.frontel ? r : 0.0f;
    };
    if (2 * focal * r / p.z() < 1.0f) {
      // Smaller than a pixel: the ray test could miss every pixel centre, so
      // the disk takes the pixel of its centre (a 1-px point sprite), and
      // eq. 17 then counts its true area.
      const int i = static_cast<int>(std::floor(u + 0.5f)), j = static_cast<int>(std::floor(v + 0.5f));
      if (i >= 0 && i < w && j >= 0 && j < h) write(static_cast<size_t>(j) * w + i, p.z());
      continue;
    }
    for (int j = j0; j <= j1; ++j) {
      const float dy = (static_cast<float>(j) - cy) / fy;
      for (int i = i0; i <= i1; ++i) {
        const float dx = (static_cast<float>(i) - cx) / fx;
        // Ray t (dx, dy, 1) meets the disk's plane at t = (n.p) / (n.d); t is the depth z.
        const float denom = n.x() * dx + n.y() * dy + n.z();
        if (std::abs(denom) < 1e-12f) continue;
        const float t = n_dot_p / denom;
        if (!(t > 0)) continue;
        const Eigen::Vector3f q(t * dx - p.x(), t * dy - p.y(), t - p.z());
        if (q.squaredNorm() > r * r) continue;
        write(static_cast<size_t>(j) * w + i, t);
      }
    }
  }
}

ViewImage CpuSplatter::Render(const std::vector<Disk>& disks, const View& view) const {
  ViewImage image;
  std::vector<float> depth;
  RenderInto(disks, view, &image, &depth);
  return image;
}

double CpuSplatter::Gain(const ViewImage& image) const {
  // gamma_ij = A_v / max(A_p, 1) = min((z / F)^2, pi r^2) (eq. 15-17); with
  // fx != fy the pixel footprint is z^2 / (fx fy).
  const double pixel_scale = 1.0 / (camera_.fx * camera_.fy);
  double gain = 0;
  for (size_t k = 0; k < image.o.size(); ++k) {
    if (image.o[k] >= 0) continue;
    const double z = -image.o[k];
    const double r = image.frontel_r[k];
    gain += std::min(z * z * pixel_scale, M_PI * r * r);
  }
  return gain;
}

std::vector<float> CpuSplatter::Score(const std::vector<Disk>& disks, const std::vector<View>& views) const {
  std::vector<float> gains(views.size(), 0.0f);
  std::atomic<size_t> next{0};
  auto worker = [&] {
    ViewImage image;
    std::vector<float> depth;
    for (size_t v = next++; v < views.size(); v = next++) {
      RenderInto(disks, views[v], &image, &depth);
      gains[v] = static_cast<float>(Gain(image));
    }
  };
  std::vector<std::thread> pool;
  const int n = std::min<int>(threads_, static_cast<int>(std::max<size_t>(1, views.size())));
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return gains;
}

}  // namespace frontel::scorer
