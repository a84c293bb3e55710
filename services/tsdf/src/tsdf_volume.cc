#include "frontel/tsdf/tsdf_volume.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

#include "parallel.h"

namespace frontel::tsdf {
namespace {

// Pixels per tile of the depth max map used to cull blocks behind surfaces.
constexpr int kTile = 16;
// Blocks per work chunk: small enough to balance two cores, large enough that
// the atomic counter costs nothing.
constexpr int64_t kBlocksPerChunk = 64;
// Depth step of the integration's uint16 depth copy, m.
constexpr double kDepthQuantumM = 1e-4;

// Max valid depth per kTile×kTile tile (0: no measurement in the tile).
struct DepthTiles {
  int tiles_x = 0, tiles_y = 0;
  std::vector<float> max_m;

  DepthTiles(const cv::Mat& depth_m) {
    tiles_x = (depth_m.cols + kTile - 1) / kTile;
    tiles_y = (depth_m.rows + kTile - 1) / kTile;
    max_m.assign(static_cast<size_t>(tiles_x) * tiles_y, 0.0f);
    for (int v = 0; v < depth_m.rows; ++v) {
      const float* row = depth_m.ptr<float>(v);
      float* tile_row = &max_m[static_cast<size_t>(v / kTile) * tiles_x];
      for (int u = 0; u < depth_m.cols; ++u) tile_row[u / kTile] = std::max(tile_row[u / kTile], row[u]);
    }
  }
  // Max depth over the tiles covering pixels [u0, u1] x [v0, v1] (inclusive).
  float Max(int u0, int u1, int v0, int v1) const {
    float best = 0.0f;
    for (int ty = v0 / kTile; ty <= v1 / kTile; ++ty) {
      const float* row = &max_m[static_cast<size_t>(ty) * tiles_x];
      for (int tx = u0 / kTile; tx <= u1 / kTile; ++tx) best = std::max(best, row[tx]);
    }
    return best;
  }
};

}  // namespace

BlockKind ClassifyBlock(const Voxel* block) {
  bool unknown = false, empty = false;
  for (int i = 0; i < TsdfVolume::kBlockVoxels; ++i) {
    const Voxel& v = block[i];
    if (v.w == 0) {
      unknown = true;
    } else if (v.v >= 0) {
      empty = true;
    } else {
      return BlockKind::kMixed;  // occupied
    }
    if (unknown && empty) return BlockKind::kMixed;
  }
  return unknown ? BlockKind::kUnknown : BlockKind::kEmpty;
}

void VolumeParams::Validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("tsdf VolumeParams: " + what); };
  if (resolution < 2 * kBlockEdge || resolution > 2048 || resolution % kBlockEdge != 0)
    fail("resolution must be a multiple of 8 in [16, 2048], got " + std::to_string(resolution));
  if (!(std::isfinite(voxel_m) && voxel_m > 0)) fail("voxel_m must be > 0");
  if (!(std::isfinite(truncation_m) && truncation_m > 0)) fail("truncation_m must be > 0");
  if (max_weight < 1 || max_weight > 65535) fail("max_weight must be in [1, 65535]");
  if (threads < 0) fail("threads must be >= 0");
}

cv::Mat DepthToMetres(const cv::Mat& depth_u16, double depth_unit_m) {
  if (depth_u16.type() != CV_16UC1) throw std::invalid_argument("DepthToMetres: expected a CV_16UC1 image");
  if (!(std::isfinite(depth_unit_m) && depth_unit_m > 0))
    throw std::invalid_argument("DepthToMetres: depth unit must be > 0");
  cv::Mat depth_m;
  depth_u16.convertTo(depth_m, CV_32FC1, depth_unit_m);
  return depth_m;
}

TsdfVolume::TsdfVolume(const VolumeParams& params, const Eigen::Vector3i& origin_k)
    : params_(params), n_(params.resolution), nb_(params.resolution / kBlockEdge), origin_k_(origin_k) {
  params_.Validate();
  threads_ = params_.threads > 0 ? params_.threads : std::max(1u, std::thread::hardware_concurrency());
  voxels_.assign(static_cast<size_t>(n_) * n_ * n_, Voxel{});
  touched_.assign(static_cast<size_t>(nb_) * nb_ * nb_, 0);
  kinds_.assign(touched_.size(), static_cast<uint8_t>(BlockKind::kUnknown));
}

Eigen::AlignedBox3d TsdfVolume::Bounds_W() const {
  const Eigen::Vector3d lo = origin_k_.cast<double>() * params_.voxel_m;
  return {lo, lo + Eigen::Vector3d::Constant(n_ * params_.voxel_m)};
}

Eigen::Vector3d TsdfVolume::Center_W() const { return Bounds_W().center(); }

void TsdfVolume::Reset() {
  std::fill(voxels_.begin(), voxels_.end(), Voxel{});
  std::fill(touched_.begin(), touched_.end(), 0);
  std::fill(kinds_.begin(), kinds_.end(), static_cast<uint8_t>(BlockKind::kUnknown));
}

void TsdfVolume::UpdateBlockKinds() {
  internal::ParallelFor(
      static_cast<int64_t>(kinds_.size()), 4096, threads_, [&](int64_t b0, int64_t b1, int) {
        for (int64_t b = b0; b < b1; ++b)
          if (kinds_[b] == kStaleKind)
            kinds_[b] = static_cast<uint8_t>(ClassifyBlock(&voxels_[static_cast<size_t>(b) * kBlockVoxels]));
      });
}

void TsdfVolume::Move(const Eigen::Vector3i& origin_k) {
  const Eigen::Vector3i d = origin_k - origin_k_;
  if (d.isZero()) return;
  std::vector<Voxel> moved(voxels_.size());
  std::vector<uint8_t> touched(touched_.size(), 0);
  std::vector<uint8_t> kinds(kinds_.size(), static_cast<uint8_t>(BlockKind::kUnknown));
  const bool block_aligned = (d.array().unaryExpr([](int v) { return v % kBlockEdge; }) == 0).all();
  if ((d.array().abs() < n_).all() && block_aligned) {
    // Whole blocks move: one contiguous copy each, touched flags with them.
    const Eigen::Vector3i db = d / kBlockEdge;
    internal::ParallelFor(nb_, 1, threads_, [&](int64_t z0, int64_t z1, int) {
      for (int bz = static_cast<int>(z0); bz < z1; ++bz)
        for (int by = 0; by < nb_; ++by)
          for (int bx = 0; bx < nb_; ++bx) {
            const Eigen::Vector3i o(bx + db.x(), by + db.y(), bz + db.z());
            if ((o.array() < 0).any() || (o.array() >= nb_).any()) continue;
            const size_t from = (static_cast<size_t>(o.z()) * nb_ + o.y()) * nb_ + o.x();
            const size_t to = (static_cast<size_t>(bz) * nb_ + by) * nb_ + bx;
            std::copy_n(&voxels_[from * kBlockVoxels], kBlockVoxels, &moved[to * kBlockVoxels]);
            touched[to] = touched_[from];
            kinds[to] = kinds_[from];
          }
    });
  } else if ((d.array().abs() < n_).all()) {
    internal::ParallelFor(n_, 1, threads_, [&](int64_t z0, int64_t z1, int) {
      for (int z = static_cast<int>(z0); z < z1; ++z) {
        const int oz = z + d.z();
        if (oz < 0 || oz >= n_) continue;
        for (int y = 0; y < n_; ++y) {
          const int oy = y + d.y();
          if (oy < 0 || oy >= n_) continue;
          for (int x = 0; x < n_; ++x) {
            const int ox = x + d.x();
            if (ox < 0 || ox >= n_) continue;
            const Voxel voxel = voxels_[Index(ox, oy, oz)];
            moved[Index(x, y, z)] = voxel;
          }
        }
      }
    });
    for (int bz = 0; bz < nb_; ++bz)
      for (int by = 0; by < nb_; ++by)
        for (int bx = 0; bx < nb_; ++bx) {
          const size_t b = (static_cast<size_t>(bz) * nb_ + by) * nb_ + bx;
          const Voxel* block = &moved[b * kBlockVoxels];
          touched[b] = std::any_of(block, block + kBlockVoxels, [](const Voxel& v) { return v.w > 0; });
          kinds[b] = kStaleKind;
        }
  }
  voxels_.swap(moved);
  touched_.swap(touched);
  kinds_.swap(kinds);
  origin_k_ = origin_k;
  UpdateBlockKinds();
}

int64_t TsdfVolume::ClearSphere(const Eigen::Vector3d& center_W, double radius_m) {
  if (!center_W.allFinite() || !(std::isfinite(radius_m) && radius_m >= 0))
    throw std::invalid_argument("TsdfVolume::ClearSphere: centre and radius must be finite, radius >= 0");
  const double e = params_.voxel_m;
  const Eigen::Vector3d c = center_W / e - origin_k_.cast<double>() - Eigen::Vector3d::Constant(0.5);
  const double r = radius_m / e;
  int64_t cleared = 0;
  const int z0 = std::max(0, static_cast<int>(std::floor(c.z() - r)));
  const int z1 = std::min(n_ - 1, static_cast<int>(std::ceil(c.z() + r)));
  for (int z = z0; z <= z1; ++z)
    for (int y = std::max(0, static_cast<int>(std::floor(c.y() - r)));
         y <= std::min(n_ - 1, static_cast<int>(std::ceil(c.y() + r))); ++y)
      for (int x = std::max(0, static_cast<int>(std::floor(c.x() - r)));
           x <= std::min(n_ - 1, static_cast<int>(std::ceil(c.x() + r))); ++x) {
        if ((Eigen::Vector3d(x, y, z) - c).squaredNorm() > r * r) continue;
        voxels_[Index(x, y, z)] = Voxel{};
        kinds_[(static_cast<size_t>(z >> 3) * nb_ + (y >> 3)) * nb_ + (x >> 3)] = kStaleKind;
        ++cleared;
      }
  UpdateBlockKinds();
  return cleared;
}

int64_t TsdfVolume::CountUnknownInSphere(const Eigen::Vector3d& center_W, double radius_m) const {
  const double e = params_.voxel_m;
  const Eigen::Vector3d c = center_W / e - origin_k_.cast<double>() - Eigen::Vector3d::Constant(0.5);
  const double r = radius_m / e;
  int64_t unknown = 0;
  for (int z = std::max(0, static_cast<int>(std::floor(c.z() - r)));
       z <= std::min(n_ - 1, static_cast<int>(std::ceil(c.z() + r))); ++z)
    for (int y = std::max(0, static_cast<int>(std::floor(c.y() - r)));
         y <= std::min(n_ - 1, static_cast<int>(std::ceil(c.y() + r))); ++y)
      for (int x = std::max(0, static_cast<int>(std::floor(c.x() - r)));
           x <= std::min(n_ - 1, static_cast<int>(std::ceil(c.x() + r))); ++x)
        if ((Eigen::Vector3d(x, y, z) - c).squaredNorm() <= r * r && at(x, y, z).w == 0) ++unknown;
  return unknown;
}

namespace {

// What one frame's integration needs, by value so the hot loop keeps it in
// registers (captures by reference get reloaded after every voxel store).
struct Frame {
  const uint16_t* depth_q;  // depth in units of depth_unit_m, 0: none
  float depth_unit_m;
  int width, height;
  float fx, fy, cx, cy;
  float trunc, inv_trunc;
  int max_weight;
  Eigen::Matrix3f A;  // p_C = A * (x, y, z) + b for local voxel indices
  Eigen::Vector3f b;
};

// Fuses the voxels of one block with x in [x_begin, x_end) (local to the
// block) and global y, z in [lo, hi]. Voxels at z_C >= z_cut (the deepest
// depth under the block plus v_max) cannot change. Returns the number updated.
int64_t IntegrateBlock(const Frame& f, int bx, int by, int bz, int lo, int hi, float z_cut, Voxel* block) {
  const int width = f.width;
  const float fx = f.fx, fy = f.fy, cx = f.cx, cy = f.cy;
  const float u_hi = f.width - 0.5f, v_hi = f.height - 0.5f;
  const float trunc = f.trunc, inv_trunc = f.inv_trunc, unit = f.depth_unit_m;
  const int max_weight = f.max_weight;
  const uint16_t* depth_q = f.depth_q;
  const Eigen::Vector3f step = f.A.col(0);
  const int x_begin = std::max(lo, bx * kBlockEdge) - bx * kBlockEdge;
  const int x_end = std::min(hi, bx * kBlockEdge + kBlockEdge - 1) - bx * kBlockEdge + 1;
  int64_t updated = 0;
  for (int lz = 0; lz < kBlockEdge; ++lz) {
    const int z = bz * kBlockEdge + lz;
    if (z < lo || z > hi) continue;
    for (int ly = 0; ly < kBlockEdge; ++ly) {
      const int y = by * kBlockEdge + ly;
      if (y < lo || y > hi) continue;
      Voxel* row = block + (lz * kBlockEdge + ly) * kBlockEdge;
      Eigen::Vector3f p_C = f.A * Eigen::Vector3f(static_cast<float>(bx * kBlockEdge + x_begin),
                                                  static_cast<float>(y), static_cast<float>(z)) +
                            f.b;
      for (int lx = x_begin; lx < x_end; ++lx, p_C += step) {
        if (p_C.z() <= 0.0f || p_C.z() >= z_cut) continue;
        const float inv_z = 1.0f / p_C.z();
        const float u = fx * p_C.x() * inv_z + cx, v = fy * p_C.y() * inv_z + cy;
        if (!(u >= -0.5f && u < u_hi && v >= -0.5f && v < v_hi)) continue;
        const uint16_t dq = depth_q[static_cast<int>(v + 0.5f) * width + static_cast<int>(u + 0.5f)];
        if (dq == 0) continue;
        // Along the voxel's own ray: |p_C| / z per unit of depth.
        const float sdf = (dq * unit - p_C.z()) * (p_C.norm() * inv_z);
        if (sdf <= -trunc) continue;
        const float tsdf = std::min(1.0f, sdf * inv_trunc);
        Voxel& voxel = row[lx];
        const float w = voxel.w;
        const float fused = (voxel.v * (1.0f / kTsdfScale) * w + tsdf) / (w + 1.0f);
        // Round half away from zero without a libm call in the hot loop.
        voxel.v = static_cast<int16_t>(fused * kTsdfScale + (fused >= 0.0f ? 0.5f : -0.5f));
        voxel.w = static_cast<uint16_t>(std::min<int>(voxel.w + 1, max_weight));
        ++updated;
      }
    }
  }
  return updated;
}

}  // namespace

IntegrationStats TsdfVolume::Integrate(const cv::Mat& depth_m, const PinholeCamera& camera,
                                       const Isometry3& X_WC) {
  camera.Validate();
  if (depth_m.type() != CV_32FC1)
    throw std::invalid_argument("TsdfVolume::Integrate: depth must be CV_32FC1 metres");
  if (depth_m.cols != camera.width || depth_m.rows != camera.height)
    throw std::invalid_argument("TsdfVolume::Integrate: depth image is " + std::to_string(depth_m.cols) +
                                "x" + std::to_string(depth_m.rows) + ", camera is " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height));
  if (!IsFinite(X_WC)) throw std::invalid_argument("TsdfVolume::Integrate: pose X_WC is not finite");

  const int width = camera.width, height = camera.height;
  // Range-gated depth as uint16 (0.1 mm steps up to 6.5 m): half the bytes of
  // float, so a 640x480 frame stays in L2 while blocks gather from it.
  const float unit = static_cast<float>(std::max(kDepthQuantumM, camera.max_range_m / 65535.0));
  const float inv_unit = 1.0f / unit;
  const float min_range = static_cast<float>(camera.min_range_m);
  const float max_range = static_cast<float>(camera.max_range_m);
  depth_q_.resize(static_cast<size_t>(width) * height);
  cv::Mat depth(height, width, CV_32FC1);
  float frame_max = 0.0f;
  for (int v = 0; v < height; ++v) {
    const float* in = depth_m.ptr<float>(v);
    float* out = depth.ptr<float>(v);
    uint16_t* q = &depth_q_[static_cast<size_t>(v) * width];
    for (int u = 0; u < width; ++u) {
      const float d = in[u];
      const bool valid = std::isfinite(d) && d > 0.0f && d >= min_range && d <= max_range;
      const uint16_t dq = valid ? static_cast<uint16_t>(std::min(65535.0f, d * inv_unit + 0.5f)) : 0;
      q[u] = dq;
      out[u] = dq ? dq * unit : 0.0f;
      frame_max = std::max(frame_max, out[u]);
    }
  }
  IntegrationStats stats;
  stats.blocks_total = static_cast<int64_t>(nb_) * nb_ * nb_;
  if (frame_max == 0.0f) return stats;
  const DepthTiles tiles(depth);

  const double e = params_.voxel_m;
  const Isometry3 X_CW = X_WC.inverse();
  Frame f;
  f.depth_q = depth_q_.data();
  f.depth_unit_m = unit;
  f.width = width;
  f.height = height;
  f.fx = static_cast<float>(camera.fx), f.fy = static_cast<float>(camera.fy);
  f.cx = static_cast<float>(camera.cx), f.cy = static_cast<float>(camera.cy);
  f.trunc = static_cast<float>(params_.truncation_m);
  f.inv_trunc = 1.0f / f.trunc;
  f.max_weight = params_.max_weight;
  const Eigen::Matrix3d A = X_CW.linear() * e;
  const Eigen::Vector3d b = X_CW * ((origin_k_.cast<double>() + Eigen::Vector3d::Constant(0.5)) * e);
  f.A = A.cast<float>();
  f.b = b.cast<float>();
  const int lo = 1, hi = n_ - 2;  // one-voxel padding is never updated
  // A block as a sphere: centre of its voxel centres, radius to its corners
  // plus half a voxel so a centre's pixel footprint is inside.
  const double block_radius = (std::sqrt(3.0) * kBlockEdge / 2.0 + 0.5) * e;
  const double trunc = params_.truncation_m;
  const double fxd = camera.fx, fyd = camera.fy, cxd = camera.cx, cyd = camera.cy;

  std::atomic<int64_t> blocks_updated{0}, voxels_updated{0};
  internal::ParallelFor(stats.blocks_total, kBlocksPerChunk, threads_, [&](int64_t begin, int64_t end, int) {
    int64_t my_blocks = 0, my_voxels = 0;
    for (int64_t bi = begin; bi < end; ++bi) {
      const int bx = static_cast<int>(bi % nb_), by = static_cast<int>((bi / nb_) % nb_),
                bz = static_cast<int>(bi / (static_cast<int64_t>(nb_) * nb_));
      const Eigen::Vector3d c_C =
          A * Eigen::Vector3d((bx + 0.5) * kBlockEdge - 0.5, (by + 0.5) * kBlockEdge - 0.5,
                              (bz + 0.5) * kBlockEdge - 0.5) +
          b;
      const double z_min = c_C.z() - block_radius;
      if (c_C.z() + block_radius <= 0 || z_min >= frame_max + trunc) continue;
      int u0 = 0, u1 = width - 1, v0 = 0, v1 = height - 1;
      if (z_min > 1e-3) {
        // Footprint of the sphere's bounding box: x/z and y/z over a box
        // with z > 0 take their extremes at its corners.
        const double z_hi = c_C.z() + block_radius;
        const double x_lo = c_C.x() - block_radius, x_hi = c_C.x() + block_radius;
        const double y_lo = c_C.y() - block_radius, y_hi = c_C.y() + block_radius;
        const double u_lo = fxd * std::min(x_lo / z_min, x_lo / z_hi) + cxd;
        const double u_up = fxd * std::max(x_hi / z_min, x_hi / z_hi) + cxd;
        const double v_lo = fyd * std::min(y_lo / z_min, y_lo / z_hi) + cyd;
        const double v_up = fyd * std::max(y_hi / z_min, y_hi / z_hi) + cyd;
        if (u_up < -0.5 || v_up < -0.5 || u_lo >= width - 0.5 || v_lo >= height - 0.5) continue;
        u0 = std::max(0, static_cast<int>(std::floor(u_lo)));
        u1 = std::min(width - 1, static_cast<int>(std::ceil(u_up)));
        v0 = std::max(0, static_cast<int>(std::floor(v_lo)));
        v1 = std::min(height - 1, static_cast<int>(std::ceil(v_up)));
      }
      const float block_max = tiles.Max(u0, u1, v0, v1);
      if (block_max == 0.0f || z_min >= block_max + trunc) continue;
      ++my_blocks;
      Voxel* block = &voxels_[static_cast<size_t>(bi) * kBlockVoxels];
      const int64_t n = IntegrateBlock(f, bx, by, bz, lo, hi, block_max + f.trunc, block);
      if (n > 0) {
        touched_[bi] = 1;
        // The block is in cache: its kind costs little here (the ray caster's
        // skipping needs it).
        kinds_[bi] = static_cast<uint8_t>(ClassifyBlock(block));
      }
      my_voxels += n;
    }
    blocks_updated += my_blocks;
    voxels_updated += my_voxels;
  });
  stats.blocks_updated = blocks_updated;
  stats.voxels_updated = voxels_updated;
  return stats;
}

}  // namespace frontel::tsdf
