#include "frontel/tsdf/extraction.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "parallel.h"

namespace frontel::tsdf {
namespace {

constexpr std::array<std::array<int, 3>, 6> kN6 = {
    {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}};

// Runs fn(x, y, z, out) for the voxels in the local box [lo, hi] (inclusive;
// the interior, 1 .. n-2, at most) of every touched block, over chunks of
// blocks in parallel, and concatenates the per-chunk outputs in block order
// (deterministic whatever the thread timing).
// A mixed block and the one-voxel shell around it, copied once (each voxel
// of a mixed block reads 6 or 26 neighbours, a third of them in other
// blocks, far apart in the volume's storage). Local coordinates -1 .. 8.
struct Halo {
  static constexpr int kEdge = kBlockEdge + 2;
  static int Index(int lx, int ly, int lz) { return ((lz + 1) * kEdge + (ly + 1)) * kEdge + (lx + 1); }
  std::array<Voxel, kEdge * kEdge * kEdge> voxels;
  std::array<uint8_t, kEdge * kEdge * kEdge> empty;  // 1: known empty (w > 0, v >= 0)

  // Voxels outside the volume read as unknown (no extracted voxel reads them:
  // the padding is not extracted).
  void Fill(const TsdfVolume& volume, int bx, int by, int bz) {
    const int n = volume.resolution();
    const int x0 = bx * kBlockEdge, y0 = by * kBlockEdge, z0 = bz * kBlockEdge;
    const Voxel* block = volume.block_data(bx, by, bz);
    for (int lz = -1; lz <= kBlockEdge; ++lz)
      for (int ly = -1; ly <= kBlockEdge; ++ly) {
        Voxel* row = &voxels[Index(-1, ly, lz)];
        const int y = y0 + ly, z = z0 + lz;
        if (ly >= 0 && ly < kBlockEdge && lz >= 0 && lz < kBlockEdge) {
          std::copy_n(block + (lz * kBlockEdge + ly) * kBlockEdge, kBlockEdge, row + 1);
          row[0] = x0 > 0 ? volume.at(x0 - 1, y, z) : Voxel{};
          row[kEdge - 1] = x0 + kBlockEdge < n ? volume.at(x0 + kBlockEdge, y, z) : Voxel{};
          continue;
        }
        const bool row_inside = y >= 0 && y < n && z >= 0 && z < n;
        for (int lx = -1; lx <= kBlockEdge; ++lx) {
          const int x = x0 + lx;
          row[lx + 1] = row_inside && x >= 0 && x < n ? volume.at(x, y, z) : Voxel{};
        }
      }
  }
};

// A neighbour offset with where it lies from a voxel in a block's storage
// (x-fastest) and in a Halo, and its direction.
struct Offset {
  int dx, dy, dz;
  int block, halo;
  Eigen::Vector3f dir;  // eq. 3: (dx, dy, dz); eq. 4-5: the same, normalised
};
Offset MakeOffset(int dx, int dy, int dz, bool unit) {
  const Eigen::Vector3f dir(dx, dy, dz);
  return {dx, dy, dz, dx + kBlockEdge * (dy + kBlockEdge * dz), dx + Halo::kEdge * (dy + Halo::kEdge * dz),
          unit ? Eigen::Vector3f(dir.normalized()) : dir};
}
const std::array<Offset, 6> kN6Offsets = [] {
  std::array<Offset, 6> offsets{};
  for (size_t i = 0; i < kN6.size(); ++i) offsets[i] = MakeOffset(kN6[i][0], kN6[i][1], kN6[i][2], false);
  return offsets;
}();
// The N26 offsets in the order eq. 4-5's sum takes them (z, y, x from -1),
// normalised once (the same floats as normalising each time: a frontel's
// normal summed 26 square roots and divisions).
const std::array<Offset, 26> kN26 = [] {
  std::array<Offset, 26> offsets{};
  int i = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dx || dy || dz) offsets[i++] = MakeOffset(dx, dy, dz, true);
  return offsets;
}();

template <class T, class Fn>
std::vector<T> ForTouchedBlocks(const TsdfVolume& volume, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                                bool with_halo, Fn&& fn) {
  const int nb = volume.blocks_per_edge();
  constexpr int64_t kChunk = 64;
  const int n = volume.resolution();
  const Eigen::Vector3i from = lo.cwiseMax(Eigen::Vector3i::Ones());
  const Eigen::Vector3i to = (hi + Eigen::Vector3i::Ones()).cwiseMin(Eigen::Vector3i::Constant(n - 1));  // exclusive
  if ((from.array() >= to.array()).any()) return {};
  // Only the blocks the box meets (a shift's slab is a third of the volume
  // or less), in block order: the same output as visiting them all.
  const Eigen::Vector3i b_lo = from / kBlockEdge, b_n = (to - Eigen::Vector3i::Ones()) / kBlockEdge - b_lo + Eigen::Vector3i::Ones();
  const int64_t blocks = static_cast<int64_t>(b_n.x()) * b_n.y() * b_n.z();
  const int64_t chunks = (blocks + kChunk - 1) / kChunk;
  std::vector<std::vector<T>> out(chunks);
  std::vector<std::unique_ptr<Halo>> halos(volume.threads());
  internal::ParallelFor(chunks, 1, volume.threads(), [&](int64_t c0, int64_t c1, int worker) {
    if (with_halo && !halos[worker]) halos[worker] = std::make_unique<Halo>();
    for (int64_t c = c0; c < c1; ++c) {
      for (int64_t i = c * kChunk; i < std::min(blocks, (c + 1) * kChunk); ++i) {
        const int bx = b_lo.x() + static_cast<int>(i % b_n.x()), by = b_lo.y() + static_cast<int>((i / b_n.x()) % b_n.y()),
                  bz = b_lo.z() + static_cast<int>(i / (static_cast<int64_t>(b_n.x()) * b_n.y()));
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
        const int x0 = std::max(from.x(), b0.x()), x1 = std::min(to.x(), b1.x() + 1);  // [x0, x1)
        const Halo* halo = nullptr;
        if (with_halo && kind == BlockKind::kMixed) {
          // Elements only: fn sees only the known empty voxels with a
          // neighbour that is not (the others hold no element), picked here
          // without a branch per voxel, in the same order.
          Halo& h = *halos[worker];
          h.Fill(volume, bx, by, bz);
          for (size_t i = 0; i < h.voxels.size(); ++i) h.empty[i] = h.voxels[i].w > 0 && h.voxels[i].v >= 0;
          for (int z = std::max(from.z(), b0.z()); z < std::min(to.z(), b1.z() + 1); ++z)
            for (int y = std::max(from.y(), b0.y()); y < std::min(to.y(), b1.y() + 1); ++y) {
              uint8_t candidate[kBlockEdge];
              const int row = Halo::Index(0, y & 7, z & 7);
              for (int lx = 0; lx < kBlockEdge; ++lx) {
                const int i = row + lx;
                const uint8_t* e = h.empty.data();
                candidate[lx] = e[i] & ~(e[i - 1] & e[i + 1] & e[i - Halo::kEdge] & e[i + Halo::kEdge] &
                                         e[i - Halo::kEdge * Halo::kEdge] & e[i + Halo::kEdge * Halo::kEdge]);
              }
              for (int x = x0; x < x1; ++x)
                if (candidate[x & 7]) fn(x, y, z, &h, out[c]);
            }
          continue;
        }
        for (int z = std::max(from.z(), b0.z()); z < std::min(to.z(), b1.z() + 1); ++z)
          for (int y = std::max(from.y(), b0.y()); y < std::min(to.y(), b1.y() + 1); ++y) {
            if (all_faces || (face[2] && y == b0.y()) || (face[3] && y == b1.y()) || (face[4] && z == b0.z()) ||
                (face[5] && z == b1.z())) {
              for (int x = x0; x < x1; ++x) fn(x, y, z, halo, out[c]);  // halo: none here
              continue;
            }
            // A row of an empty block off its y/z faces: only its x ends, in
            // x order as the whole row would give them.
            const bool first = face[0] && x0 == b0.x() && x0 < x1;
            if (first) fn(x0, y, z, halo, out[c]);
            if (face[1] && x1 == b1.x() + 1 && x1 > x0 && !(first && x1 - 1 == x0)) fn(x1 - 1, y, z, halo, out[c]);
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
      ForTouchedBlocks<Tagged>(volume, box.lo - origin, box.hi - origin, true, [&](int x, int y, int z, const Halo* halo, std::vector<Tagged>& out) {
        const Voxel* in_halo = halo ? &halo->voxels[Halo::Index(x & 7, y & 7, z & 7)] : nullptr;
        const Voxel& c = in_halo ? *in_halo : volume.at(x, y, z);
        if (!(c.w > 0 && c.v >= 0)) return;  // only empty voxels carry elements
        // A mixed block's voxels read their neighbours from its halo; away
        // from its block's faces a voxel's neighbours are at fixed offsets in
        // the block's storage; else each is looked up.
        const bool inside_block = ((x + 1) & 7) > 1 && ((y + 1) & 7) > 1 && ((z + 1) & 7) > 1;
        const auto at = [&](const Offset& d) -> const Voxel& {
          return in_halo ? in_halo[d.halo] : inside_block ? (&c)[d.block] : volume.at(x + d.dx, y + d.dy, z + d.dz);
        };
        bool surfel = false, frontel = false;
        for (const Offset& d : kN6Offsets) {
          const Voxel& nb = at(d);
          surfel |= nb.w > 0 && nb.v < 0;
          frontel |= nb.w == 0;
        }
        if (!surfel && !frontel) return;  // most empty voxels: all six neighbours known empty
        const Eigen::Vector3i k = origin + Eigen::Vector3i(x, y, z);
        if (surfel) {
          Eigen::Vector3f gradient = Eigen::Vector3f::Zero();
          for (const Offset& d : kN6Offsets) {
            const Voxel& nb = at(d);
            // eq. 3; an unknown neighbour holds v = 0 (as KinFu stores it).
            const float v = nb.w > 0 ? static_cast<float>(nb.v) : 0.0f;
            gradient += v * d.dir;
          }
          const float norm = gradient.norm();
          out.push_back({{k, norm > 0 ? Eigen::Vector3f(gradient / norm) : Eigen::Vector3f::UnitZ()}, false});
        }
        if (frontel) {
          // eq. 4-5 over N26: points from unknown (-1) towards known (+1).
          Eigen::Vector3f normal = Eigen::Vector3f::Zero();
          for (const Offset& d : kN26) normal += (at(d).w > 0 ? 1.0f : -1.0f) * d.dir;
          if (normal.squaredNorm() < 1e-12f) {
            // Symmetric neighbourhood: fall back to the away-from-unknown N6 sum.
            for (const Offset& d : kN6Offsets)
              if (at(d).w == 0) normal -= d.dir;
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
      volume, Eigen::Vector3i::Ones(), Eigen::Vector3i::Constant(volume.resolution() - 2), false,
      [&](int x, int y, int z, const Halo*, std::vector<Eigen::Vector3d>& out) {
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
