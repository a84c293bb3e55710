#include "frontel/tsdf/ray_cast.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>

#include "parallel.h"

namespace frontel::tsdf {
namespace {

// March step along the ray, in voxels: half a voxel rarely skips one.
constexpr double kStepVoxels = 0.5;

}  // namespace

RayCaster::RayCaster(const TsdfVolume& volume, bool skip_empty_blocks)
    : volume_(volume),
      skip_empty_blocks_(skip_empty_blocks),
      visited_(static_cast<size_t>(volume.resolution()) * volume.resolution() * volume.resolution()) {}

RayCastScore RayCaster::Score(const PinholeCamera& camera, const Isometry3& X_WC) {
  camera.Validate();
  if (!IsFinite(X_WC)) throw std::invalid_argument("RayCaster::Score: pose X_WC is not finite");
  std::fill(visited_.begin(), visited_.end(), 0);
  // Blocks whose voxels are all known empty: a ray crosses them in one step.
  const int nb = volume_.blocks_per_edge();
  std::vector<uint8_t> empty_block(static_cast<size_t>(nb) * nb * nb, 0);
  if (skip_empty_blocks_) {
    internal::ParallelFor(
        static_cast<int64_t>(empty_block.size()), 64, volume_.threads(), [&](int64_t b0, int64_t b1, int) {
          for (int64_t b = b0; b < b1; ++b) {
            const Voxel* block = &volume_.at(0, 0, 0) + b * TsdfVolume::kBlockVoxels;
            empty_block[b] = std::all_of(block, block + TsdfVolume::kBlockVoxels,
                                         [](const Voxel& v) { return v.w > 0 && v.v >= 0; });
          }
        });
  }
  const double e = volume_.voxel_m();
  const int n = volume_.resolution();
  const Eigen::Vector3d origin_W = volume_.origin_k().cast<double>() * e;
  const Eigen::Vector3d eye_V = (X_WC.translation() - origin_W) / e;  // in voxel units, volume frame
  const double F = camera.fx;
  std::atomic<int64_t> voxels{0}, pixels{0};
  std::atomic<double> gain{0};
  internal::ParallelFor(camera.height, 4, volume_.threads(), [&](int64_t v0, int64_t v1, int) {
    double my_gain = 0;
    int64_t my_voxels = 0, my_pixels = 0;
    for (int v = static_cast<int>(v0); v < v1; ++v)
      for (int u = 0; u < camera.width; ++u) {
        // Ray in voxel units per metre of depth z_C.
        const Eigen::Vector3d ray_V = X_WC.linear() * camera.Unproject(u, v, 1.0) / e;
        const double dz = kStepVoxels / ray_V.norm();  // depth step for half a voxel of ray
        // Slab test against the interior [1, n - 1)³: march only inside it.
        double z_in = camera.min_range_m, z_out = camera.max_range_m;
        for (int a = 0; a < 3 && z_in <= z_out; ++a) {
          if (std::abs(ray_V[a]) < 1e-12) {
            if (eye_V[a] < 1 || eye_V[a] >= n - 1) z_out = -1;
            continue;
          }
          double t0 = (1 - eye_V[a]) / ray_V[a], t1 = (n - 1 - eye_V[a]) / ray_V[a];
          if (t0 > t1) std::swap(t0, t1);
          z_in = std::max(z_in, t0);
          z_out = std::min(z_out, t1);
        }
        for (double z = z_in; z < z_out; z += dz) {
          const Eigen::Vector3d p = eye_V + z * ray_V;
          const int x = std::clamp(static_cast<int>(std::floor(p.x())), 1, n - 2);
          const int y = std::clamp(static_cast<int>(std::floor(p.y())), 1, n - 2);
          const int k = std::clamp(static_cast<int>(std::floor(p.z())), 1, n - 2);
          if (skip_empty_blocks_ &&
              empty_block[(static_cast<size_t>(k >> 3) * nb + (y >> 3)) * nb + (x >> 3)]) {
            // Jump to where the ray leaves this block, less a step.
            double exit = z_out;
            const Eigen::Vector3i b = Eigen::Vector3i(x >> 3, y >> 3, k >> 3) * kBlockEdge;
            for (int a = 0; a < 3; ++a) {
              if (std::abs(ray_V[a]) < 1e-12) continue;
              const double bound = ray_V[a] > 0 ? b[a] + kBlockEdge : b[a];
              exit = std::min(exit, (bound - eye_V[a]) / ray_V[a]);
            }
            z = std::max(z, exit - dz);
            continue;
          }
          const Voxel& voxel = volume_.at(x, y, k);
          if (voxel.w > 0 && voxel.v >= 0) continue;  // empty: go on
          if (voxel.w == 0) {
            my_gain += (z / F) * (z / F);
            ++my_pixels;
            std::atomic_ref<uint8_t> bit(visited_[volume_.Index(x, y, k)]);
            if (bit.exchange(1) == 0) ++my_voxels;
          }
          break;  // first non-empty voxel
        }
      }
    gain.fetch_add(my_gain);
    voxels += my_voxels;
    pixels += my_pixels;
  });
  return {gain.load(), voxels.load(), pixels.load()};
}

}  // namespace frontel::tsdf
