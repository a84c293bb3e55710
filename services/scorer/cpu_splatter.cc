#include "services/scorer/cpu_splatter.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

namespace frontel::scorer {
namespace {

// Disks this close to the camera plane are not projected (the GL path's near clip).
constexpr double kNearClipM = 1e-3;
// Bounding spheres are enlarged by this (plus this fraction of their distance) before culling.
constexpr double kCullMarginM = 1e-3;
constexpr double kCullMarginRelative = 1e-4;

}  // namespace

CpuSplatter::CpuSplatter(const PinholeCamera& camera, int threads) : camera_(camera) {
  camera_.Validate();
  threads_ = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  // The paper's bound uses the horizontal half field of view; the image
  // corner is the worst case, so we use the diagonal one (never smaller).
  sprite_scale_ = 1.0 / std::cos(camera_.HalfFovDiagonal());
  // Culling keeps everything nearer than the minimum range: it occludes.
  cull_camera_ = camera_;
  cull_camera_.min_range_m = 0;
}

namespace {

// A view's transform and camera constants, shared by every disk it draws.
struct Frame {
  Eigen::Matrix3f R_CW;
  Eigen::Vector3f p_CW;
  Eigen::Vector3f center_W;
  float half_volume, fx, fy, cx, cy, min_range, max_range, focal, sprite_scale;
  int w, h;
};

Frame MakeFrame(const PinholeCamera& camera, double sprite_scale, const View& view) {
  Frame f;
  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  f.R_CW = X_CW.linear().cast<float>();
  f.p_CW = X_CW.translation().cast<float>();
  f.center_W = view.volume_center_W.cast<float>();
  f.half_volume = static_cast<float>(view.volume_size_m / 2);
  f.fx = static_cast<float>(camera.fx);
  f.fy = static_cast<float>(camera.fy);
  f.cx = static_cast<float>(camera.cx);
  f.cy = static_cast<float>(camera.cy);
  f.min_range = static_cast<float>(camera.min_range_m);
  f.max_range = static_cast<float>(camera.max_range_m);
  f.focal = std::max(f.fx, f.fy);
  f.sprite_scale = static_cast<float>(sprite_scale);
  f.w = camera.width;
  f.h = camera.height;
  return f;
}

void ResetImage(const PinholeCamera& camera, ViewImage* image, std::vector<float>* depth) {
  const size_t n = static_cast<size_t>(camera.width) * camera.height;
  image->width = camera.width;
  image->height = camera.height;
  image->o.assign(n, 0.0f);
  image->frontel_r.assign(n, 0.0f);
  depth->assign(n, std::numeric_limits<float>::infinity());
}

inline void SplatDisk(const Disk& disk, const Frame& f, ViewImage* image, std::vector<float>* depth) {
  const int w = f.w, h = f.h;
  const Eigen::Vector3f p = f.R_CW * disk.p_W + f.p_CW;
  if (p.z() < kNearClipM) return;
  const float r = disk.radius_m;
  // Sprite: eq. 9 (l = 2 F r / z) enlarged by 1/cos(HFOV) (eq. 10); the
  // disk may reach nearer than its centre, so size it by its nearest point.
  const float z_near = std::max(static_cast<float>(kNearClipM), p.z() - r);
  const float half = f.sprite_scale * f.focal * r / z_near;
  const float u = f.fx * p.x() / p.z() + f.cx, v = f.fy * p.y() / p.z() + f.cy;
  const int i0 = std::max(0, static_cast<int>(std::floor(u - half + 0.5f)));
  const int i1 = std::min(w - 1, static_cast<int>(std::floor(u + half + 0.5f)));
  const int j0 = std::max(0, static_cast<int>(std::floor(v - half + 0.5f)));
  const int j1 = std::min(h - 1, static_cast<int>(std::floor(v + half + 0.5f)));
  if (i0 > i1 || j0 > j1) return;

  const Eigen::Vector3f n = f.R_CW * disk.n_W;
  const float n_dot_p = n.dot(p);
  const bool inside_volume = (disk.p_W - f.center_W).cwiseAbs().maxCoeff() <= f.half_volume;
  auto write = [&](size_t k, float t) {
    if (t >= (*depth)[k]) return;
    (*depth)[k] = t;
    const bool counted = inside_volume && t >= f.min_range && t <= f.max_range;
    image->o[k] = !counted ? 0.0f : disk.frontel ? -t : t;
    image->frontel_r[k] = counted && disk.frontel ? r : 0.0f;
  };
  if (2 * f.focal * r / p.z() < 1.0f) {
    // Smaller than a pixel: the ray test could miss every pixel centre, so
    // the disk takes the pixel of its centre (a 1-px point sprite), and
    // eq. 17 then counts its true area.
    const int i = static_cast<int>(std::floor(u + 0.5f)), j = static_cast<int>(std::floor(v + 0.5f));
    if (i >= 0 && i < w && j >= 0 && j < h) write(static_cast<size_t>(j) * w + i, p.z());
    return;
  }
  for (int j = j0; j <= j1; ++j) {
    const float dy = (static_cast<float>(j) - f.cy) / f.fy;
    for (int i = i0; i <= i1; ++i) {
      const float dx = (static_cast<float>(i) - f.cx) / f.fx;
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

}  // namespace

void ComputeBounds(DiskBlock* block) {
  if (block->disks.empty()) {
    block->radius_m = 0;
    return;
  }
  Eigen::Vector3f lo = block->disks.front().p_W, hi = lo;
  for (const Disk& d : block->disks) {
    lo = lo.cwiseMin(d.p_W);
    hi = hi.cwiseMax(d.p_W);
  }
  block->center_W = (lo + hi) / 2;
  float radius = 0;
  for (const Disk& d : block->disks) radius = std::max(radius, (d.p_W - block->center_W).norm() + d.radius_m);
  block->radius_m = radius;
}

void CpuSplatter::RenderInto(const std::vector<Disk>& disks, const View& view, ViewImage* image,
                             std::vector<float>* depth) const {
  ResetImage(camera_, image, depth);
  const Frame frame = MakeFrame(camera_, sprite_scale_, view);
  for (const Disk& disk : disks) SplatDisk(disk, frame, image, depth);
}

int64_t CpuSplatter::RenderBlocksInto(const std::vector<DiskBlock>& blocks, const View& view, bool cull,
                                      ViewImage* image, std::vector<float>* depth) const {
  ResetImage(camera_, image, depth);
  const Frame frame = MakeFrame(camera_, sprite_scale_, view);
  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  int64_t culled = 0;
  for (const DiskBlock& block : blocks) {
    if (cull) {
      const Eigen::Vector3d c_C = X_CW * block.center_W.cast<double>();
      // Margin for the float arithmetic of the splat (a hit a hair outside the sphere).
      const double margin = kCullMarginM + kCullMarginRelative * c_C.norm();
      if (!cull_camera_.SphereMayBeVisible(c_C, block.radius_m + margin)) {
        ++culled;
        continue;
      }
    }
    for (const Disk& disk : block.disks) SplatDisk(disk, frame, image, depth);
  }
  return culled;
}

ViewImage CpuSplatter::Render(const std::vector<Disk>& disks, const View& view) const {
  ViewImage image;
  std::vector<float> depth;
  RenderInto(disks, view, &image, &depth);
  return image;
}

ViewImage CpuSplatter::Render(const std::vector<DiskBlock>& blocks, const View& view, bool cull) const {
  ViewImage image;
  std::vector<float> depth;
  RenderBlocksInto(blocks, view, cull, &image, &depth);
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

template <class RenderFn>
std::vector<float> CpuSplatter::ScoreWith(size_t num_views, const RenderFn& render, CullStats* stats) const {
  std::vector<float> gains(num_views, 0.0f);
  std::atomic<size_t> next{0};
  std::atomic<int64_t> render_ns{0}, reduce_ns{0};
  auto worker = [&] {
    ViewImage image;
    std::vector<float> depth;
    int64_t my_render_ns = 0, my_reduce_ns = 0;
    for (size_t v = next++; v < num_views; v = next++) {
      const auto t0 = std::chrono::steady_clock::now();
      render(v, &image, &depth);
      const auto t1 = std::chrono::steady_clock::now();
      gains[v] = static_cast<float>(Gain(image));
      const auto t2 = std::chrono::steady_clock::now();
      my_render_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
      my_reduce_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(t2 - t1).count();
    }
    render_ns += my_render_ns;
    reduce_ns += my_reduce_ns;
  };
  std::vector<std::thread> pool;
  const int n = std::min<int>(threads_, static_cast<int>(std::max<size_t>(1, num_views)));
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (stats) {
    stats->render_s = static_cast<double>(render_ns.load()) * 1e-9;
    stats->reduce_s = static_cast<double>(reduce_ns.load()) * 1e-9;
  }
  return gains;
}

std::vector<float> CpuSplatter::Score(const std::vector<Disk>& disks, const std::vector<View>& views) const {
  return ScoreWith(
      views.size(),
      [&](size_t v, ViewImage* image, std::vector<float>* depth) {
        RenderInto(disks, views[v], image, depth);
      },
      nullptr);
}

std::vector<float> CpuSplatter::Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                                      bool cull, CullStats* stats) const {
  std::atomic<int64_t> culled{0};
  auto gains = ScoreWith(
      views.size(),
      [&](size_t v, ViewImage* image, std::vector<float>* depth) {
        culled += RenderBlocksInto(blocks, views[v], cull, image, depth);
      },
      stats);
  if (stats) {
    stats->blocks_culled = culled;
    stats->blocks_drawn = static_cast<int64_t>(blocks.size() * views.size()) - culled;
  }
  return gains;
}

}  // namespace frontel::scorer
