#include "frontel/tsdf/extraction.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "parallel.h"

namespace frontel::tsdf {
namespace {

constexpr std::array<std::array<int, 3>, 6> kN6 = {
    {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}};

// Runs fn(x, y, z, out) for the voxels in the local box [lo, hi] (inclusive;
// the interior, 1 .. n-2, at most) of every touched block, over chunks of
// blocks in parallel, and concatenates the per-chunk outputs in block order
// (deterministic whatever the thread timing).
template <class T, class Fn>
std::vector<T> ForTouchedBlocks(const TsdfVolume& volume, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                                Fn&& fn) {
  const int nb = volume.blocks_per_edge();
  const int64_t blocks = static_cast<int64_t>(nb) * nb * nb;
  constexpr int64_t kChunk = 64;
  const int64_t chunks = (blocks + kChunk - 1) / kChunk;
  std::vector<std::vector<T>> out(chunks);
  const int n = volume.resolution();
  const Eigen::Vector3i from = lo.cwiseMax(Eigen::Vector3i::Ones());
  const Eigen::Vector3i to = (hi + Eigen::Vector3i::Ones()).cwiseMin(Eigen::Vector3i::Constant(n - 1));  // exclusive
  internal::ParallelFor(chunks, 1, volume.threads(), [&](int64_t c0, int64_t c1, int) {
    for (int64_t c = c0; c < c1; ++c) {
      for (int64_t bi = c * kChunk; bi < std::min(blocks, (c + 1) * kChunk); ++bi) {
        const int bx = static_cast<int>(bi % nb), by = static_cast<int>((bi / nb) % nb),
                  bz = static_cast<int>(bi / (static_cast<int64_t>(nb) * nb));
        if (!volume.BlockTouched(bx, by, bz)) continue;
        const BlockKind kind = volume.block_kind(bx, by, bz);
        if (kind == BlockKind::kUnknown) continue;  // no known voxel: nothing to find
        // A block of known empty voxels holds something only on a face whose
        // neighbour block is not all known empty (every N6 neighbour of its
        // other voxels is known empty): only those faces are visited.
        std::array<bool, 6> face{true, true, true, true, true, true};  // -x +x -y +y -z +z
        bool all_faces = true;
        if (kind == BlockKind::kEmpty) {
          const Eigen::Vector3i b(bx, by, bz);
          for (int f = 0; f < 6; ++f) {
            Eigen::Vector3i nbk = b;
            nbk[f / 2] += f % 2 ? 1 : -1;
            const bool inside = (nbk.array() >= 0).all() && (nbk.array() < nb).all();
            // Outside the volume: only padding voxels border it, which are not extracted.
            face[f] = inside && volume.block_kind(nbk.x(), nbk.y(), nbk.z()) != BlockKind::kEmpty;
          }
          all_faces = false;
          if (std::none_of(face.begin(), face.end(), [](bool f) { return f; })) continue;
        }
        const Eigen::Vector3i b0 = Eigen::Vector3i(bx, by, bz) * kBlockEdge;
        const Eigen::Vector3i b1 = b0 + Eigen::Vector3i::Constant(kBlockEdge - 1);
        for (int z = std::max(from.z(), b0.z()); z < std::min(to.z(), b1.z() + 1); ++z)
          for (int y = std::max(from.y(), b0.y()); y < std::min(to.y(), b1.y() + 1); ++y)
            for (int x = std::max(from.x(), b0.x()); x < std::min(to.x(), b1.x() + 1); ++x) {
              if (!all_faces && !((face[0] && x == b0.x()) || (face[1] && x == b1.x()) ||
                                  (face[2] && y == b0.y()) || (face[3] && y == b1.y()) ||
                                  (face[4] && z == b0.z()) || (face[5] && z == b1.z()))) {
                continue;
              }
              fn(x, y, z, out[c]);
            }
      }
    }
  });
  std::vector<T> all;
  size_t total = 0;
  for (const auto& part : out) total += part.size();
  all.reserve(total);
  for (auto& part : out) all.insert(all.end(), part.begin(), part.end());
  return all;
}

}  // namespace

VoxelBox InteriorBox(const TsdfVolume& volume) {
  return {volume.origin_k() + Eigen::Vector3i::Ones(),
          volume.origin_k() + Eigen::Vector3i::Constant(volume.resolution() - 2)};
}

Extraction Extract(const TsdfVolume& volume) { return ExtractBox(volume, InteriorBox(volume)); }

Extraction ExtractBox(const TsdfVolume& volume, const VoxelBox& box) {
  struct Tagged {
    Element element;
    bool frontel;
  };
  const Eigen::Vector3i origin = volume.origin_k();
  std::vector<Tagged> found =
      ForTouchedBlocks<Tagged>(volume, box.lo - origin, box.hi - origin, [&](int x, int y, int z, std::vector<Tagged>& out) {
        const Voxel& c = volume.at(x, y, z);
        if (!(c.w > 0 && c.v >= 0)) return;  // only empty voxels carry elements
        bool surfel = false, frontel = false;
        Eigen::Vector3f gradient = Eigen::Vector3f::Zero();
        for (const auto& d : kN6) {
          const Voxel& nb = volume.at(x + d[0], y + d[1], z + d[2]);
          if (nb.w > 0 && nb.v < 0) surfel = true;
          if (nb.w == 0) frontel = true;
          // eq. 3; an unknown neighbour holds v = 0 (as KinFu stores it).
          const float v = nb.w > 0 ? static_cast<float>(nb.v) : 0.0f;
          gradient += v * Eigen::Vector3f(d[0], d[1], d[2]);
        }
        const Eigen::Vector3i k = origin + Eigen::Vector3i(x, y, z);
        if (surfel) {
          const float norm = gradient.norm();
          out.push_back({{k, norm > 0 ? Eigen::Vector3f(gradient / norm) : Eigen::Vector3f::UnitZ()}, false});
        }
        if (frontel) {
          // eq. 4-5 over N26: points from unknown (-1) towards known (+1).
          Eigen::Vector3f normal = Eigen::Vector3f::Zero();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (!dx && !dy && !dz) continue;
                const float sign = volume.at(x + dx, y + dy, z + dz).w > 0 ? 1.0f : -1.0f;
                normal += sign * Eigen::Vector3f(dx, dy, dz).normalized();
              }
          if (normal.squaredNorm() < 1e-12f) {
            // Symmetric neighbourhood: fall back to the away-from-unknown N6 sum.
            for (const auto& d : kN6)
              if (volume.at(x + d[0], y + d[1], z + d[2]).w == 0) normal -= Eigen::Vector3f(d[0], d[1], d[2]);
          }
          const float norm = normal.norm();
          out.push_back({{k, norm > 0 ? Eigen::Vector3f(normal / norm) : Eigen::Vector3f::UnitZ()}, true});
        }
      });
  Extraction extraction;
  const VoxelBox interior = InteriorBox(volume);
  extraction.region = {box.lo.cwiseMax(interior.lo), box.hi.cwiseMin(interior.hi)};
  for (const Tagged& t : found) (t.frontel ? extraction.frontels : extraction.surfels).push_back(t.element);
  return extraction;
}

std::vector<Eigen::Vector3d> ZeroCrossings_W(const TsdfVolume& volume) {
  return ForTouchedBlocks<Eigen::Vector3d>(
      volume, Eigen::Vector3i::Ones(), Eigen::Vector3i::Constant(volume.resolution() - 2), [&](int x, int y, int z, std::vector<Eigen::Vector3d>& out) {
        const Voxel& c = volume.at(x, y, z);
        if (c.w == 0) return;
        for (int axis = 0; axis < 3; ++axis) {
          Eigen::Vector3i k(x, y, z);
          k[axis] += 1;
          const Voxel& nb = volume.at(k.x(), k.y(), k.z());
          if (nb.w == 0 || (c.v < 0) == (nb.v < 0) || c.v == nb.v) continue;
          // Skip jumps between +v_max and -v_max: no surface between them (a
          // truncation artefact at silhouettes).
          if (std::abs(static_cast<int>(c.v) - nb.v) > kTsdfScale) continue;
          const double t = static_cast<double>(c.v) / (static_cast<double>(c.v) - nb.v);
          Eigen::Vector3d p = volume.VoxelCenter_W(x, y, z);
          p[axis] += t * volume.voxel_m();
          out.push_back(p);
        }
      });
}

}  // namespace frontel::tsdf
