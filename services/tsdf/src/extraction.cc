#include "frontel/tsdf/extraction.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>  // every x86-64
#endif

#include "parallel.h"

namespace frontel::tsdf {
namespace {

constexpr std::array<std::array<int, 3>, 6> kN6 = {
    {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}};

// A block and the one-voxel shell around it, copied once (each voxel of a
// block with elements reads 6 or 26 neighbours, a third of them in other
// blocks, far apart in the volume's storage). Local coordinates -1 .. 8.
struct Halo {
  static constexpr int kEdge = kBlockEdge + 2;
  static int Index(int lx, int ly, int lz) { return ((lz + 1) * kEdge + (ly + 1)) * kEdge + (lx + 1); }
  std::array<Voxel, kEdge * kEdge * kEdge> voxels;
  std::array<uint8_t, kEdge * kEdge * kEdge> empty;  // 1: known empty (w > 0, v >= 0)

  // Voxels outside the volume read as unknown (no extracted voxel reads them:
  // the padding is not extracted). Rows of 8 are copied from the block and
  // its 6 face neighbours (pointers to all 26 found once), not looked up
  // voxel by voxel. The shell's voxels in the 12 edge and 8 corner
  // neighbours are left as they were (only eq. 4-5's 26 neighbours of a
  // frontel on an edge of the block read them: FillDiagonals; they were
  // ~60 lines a block, read from memory without a prefetch).
  void Fill(const TsdfVolume& volume, int bx, int by, int bz) {
    const int nb = volume.blocks_per_edge();
    for (int sz = 0; sz < 3; ++sz)
      for (int sy = 0; sy < 3; ++sy)
        for (int sx = 0; sx < 3; ++sx) {
          const int x = bx + sx - 1, y = by + sy - 1, z = bz + sz - 1;
          const bool inside = x >= 0 && y >= 0 && z >= 0 && x < nb && y < nb && z < nb;
          around[(sz * 3 + sy) * 3 + sx] = inside ? volume.block_data(x, y, z) : nullptr;
        }
    for (int lz = -1; lz <= kBlockEdge; ++lz) {
      const int sz = lz < 0 ? 0 : lz < kBlockEdge ? 1 : 2, z = lz & (kBlockEdge - 1);
      for (int ly = -1; ly <= kBlockEdge; ++ly) {
        const int sy = ly < 0 ? 0 : ly < kBlockEdge ? 1 : 2, y = ly & (kBlockEdge - 1);
        if (sy != 1 && sz != 1) continue;  // a row of the (±y, ±z) edge and corner neighbours
        const int row = (z * kBlockEdge + y) * kBlockEdge;
        const Voxel* const* in = &around[(sz * 3 + sy) * 3];
        Voxel* out = &voxels[Index(-1, ly, lz)];
        if (in[1]) {
          std::memcpy(out + 1, in[1] + row, sizeof(Voxel) * kBlockEdge);  // a constant size: inlined
        } else {
          std::fill_n(out + 1, kBlockEdge, Voxel{});
        }
        if (sy != 1 || sz != 1) continue;  // the row's x ends lie in edge neighbours
        out[0] = in[0] ? in[0][row + kBlockEdge - 1] : Voxel{};
        out[kEdge - 1] = in[2] ? in[2][row] : Voxel{};
      }
    }
    // The flags of the edge and corner voxels are stale too: no candidate
    // test reads them (6 neighbours of the block's voxels only).
    for (size_t i = 0; i < voxels.size(); ++i) empty[i] = voxels[i].w > 0 && voxels[i].v >= 0;
  }

  // The edge and corner neighbours (bit (sz * 3 + sy) * 3 + sx, 0..2 on
  // each axis as `around`) whose voxels of the shell eq. 4-5 reads around
  // the block's voxel (x, y, z) (0..7; none unless it lies on an edge).
  static uint32_t DiagonalsAround(int x, int y, int z) {
    const int l[3] = {x, y, z};
    int lo[3], hi[3], ends = 0;
    for (int a = 0; a < 3; ++a) {
      lo[a] = l[a] == 0 ? 0 : 1;
      hi[a] = l[a] == kBlockEdge - 1 ? 2 : 1;
      ends += lo[a] != hi[a];
    }
    if (ends < 2) return 0;
    uint32_t mask = 0;
    for (int sz = lo[2]; sz <= hi[2]; ++sz)
      for (int sy = lo[1]; sy <= hi[1]; ++sy)
        for (int sx = lo[0]; sx <= hi[0]; ++sx)
          if ((sx != 1) + (sy != 1) + (sz != 1) >= 2) mask |= 1u << ((sz * 3 + sy) * 3 + sx);
    return mask;
  }

  // The shell's voxels in the edge and corner neighbours of `mask` (of the
  // block Fill last copied).
  void FillDiagonals(uint32_t mask) {
    for (; mask != 0; mask &= mask - 1) {
      const int bit = __builtin_ctz(mask), sx = bit % 3, sy = (bit / 3) % 3, sz = bit / 9;
      const Voxel* in = around[bit];
      auto range = [](int s, int* lo, int* hi) {
        *lo = s == 0 ? -1 : s == 1 ? 0 : kBlockEdge;
        *hi = s == 0 ? -1 : s == 1 ? kBlockEdge - 1 : kBlockEdge;
      };
      int x0, x1, y0, y1, z0, z1;
      range(sx, &x0, &x1);
      range(sy, &y0, &y1);
      range(sz, &z0, &z1);
      for (int lz = z0; lz <= z1; ++lz)
        for (int ly = y0; ly <= y1; ++ly)
          for (int lx = x0; lx <= x1; ++lx)
            voxels[Index(lx, ly, lz)] =
                in ? in[((lz & (kBlockEdge - 1)) * kBlockEdge + (ly & (kBlockEdge - 1))) * kBlockEdge +
                        (lx & (kBlockEdge - 1))]
                   : Voxel{};
    }
  }

  const Voxel* around[27] = {};  // Fill's block's neighbours, (sx, sy, sz) in 0..2: block bx + sx - 1, ...

  // Asks for the lines Fill of block (bx, by, bz) reads: the block and its
  // two x neighbours (a voxel of each row: every line), the y/z face rows.
  // The y/z neighbours lie 2 KB * nb and 2 KB * nb² away: without this each
  // Fill waited on ~100 lines from memory, a few at a time.
  static void Prefetch(const TsdfVolume& volume, int bx, int by, int bz) {
    const int nb = volume.blocks_per_edge();
    constexpr int kBlockBytes = TsdfVolume::kBlockVoxels * sizeof(Voxel), kRowBytes = kBlockEdge * sizeof(Voxel);
    for (int x = std::max(0, bx - 1); x <= std::min(nb - 1, bx + 1); ++x) {
      const char* block = reinterpret_cast<const char*>(volume.block_data(x, by, bz));
      for (int line = 0; line < kBlockBytes; line += 64) __builtin_prefetch(block + line);
    }
    for (int f = 0; f < 4; ++f) {
      const int y = by + (f == 0 ? -1 : f == 1 ? 1 : 0), z = bz + (f == 2 ? -1 : f == 3 ? 1 : 0);
      if (y < 0 || z < 0 || y >= nb || z >= nb) continue;
      const char* block = reinterpret_cast<const char*>(volume.block_data(bx, y, z));
      if (f < 2) {  // the row y = 7 (-y) or 0 (+y) of each z
        const int ly = f == 0 ? kBlockEdge - 1 : 0;
        for (int lz = 0; lz < kBlockEdge; ++lz) __builtin_prefetch(block + (lz * kBlockEdge + ly) * kRowBytes);
      } else {  // the plane z = 7 (-z) or 0 (+z): 256 bytes
        const int lz = f == 2 ? kBlockEdge - 1 : 0;
        for (int line = 0; line < kBlockEdge * kRowBytes; line += 64)
          __builtin_prefetch(block + lz * kBlockEdge * kRowBytes + line);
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

// eq. 4-5: the normal of the frontel at each halo index, summed over N26 in
// kN26's order (from unknown, -1, towards known, +1), four frontels per SSE
// vector: lane i adds ±dir to its sum exactly as the plain sum adds
// (±1) * dir (the sign flip is the product's exact value), so the same
// floats; then normalised as ever (and the N6 fallback of a symmetric
// neighbourhood), in order.
void FrontelNormals(const Halo& h, const std::vector<std::pair<int, Eigen::Vector3i>>& at,
                    std::vector<Element>* out) {
  const Voxel* voxels = h.voxels.data();
  for (size_t f0 = 0; f0 < at.size(); f0 += 4) {
    const int lanes = static_cast<int>(std::min<size_t>(4, at.size() - f0));
    int index[4];
    for (int i = 0; i < 4; ++i) index[i] = at[f0 + std::min(i, lanes - 1)].first;
    alignas(16) float x[4], y[4], z[4];
#if defined(__SSE2__)
    __m128 nx = _mm_setzero_ps(), ny = _mm_setzero_ps(), nz = _mm_setzero_ps();
    const __m128i zero = _mm_setzero_si128(), sign = _mm_set1_epi32(static_cast<int>(0x80000000u));
    for (const Offset& d : kN26) {
      const __m128i w = _mm_setr_epi32(voxels[index[0] + d.halo].w, voxels[index[1] + d.halo].w,
                                       voxels[index[2] + d.halo].w, voxels[index[3] + d.halo].w);
      const __m128 flip = _mm_castsi128_ps(_mm_and_si128(_mm_cmpeq_epi32(w, zero), sign));  // unknown: -dir
      nx = _mm_add_ps(nx, _mm_xor_ps(_mm_set1_ps(d.dir.x()), flip));
      ny = _mm_add_ps(ny, _mm_xor_ps(_mm_set1_ps(d.dir.y()), flip));
      nz = _mm_add_ps(nz, _mm_xor_ps(_mm_set1_ps(d.dir.z()), flip));
    }
    _mm_store_ps(x, nx);
    _mm_store_ps(y, ny);
    _mm_store_ps(z, nz);
#else
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (const Offset& d : kN26) sum += (voxels[index[i] + d.halo].w > 0 ? 1.0f : -1.0f) * d.dir;
      x[i] = sum.x(), y[i] = sum.y(), z[i] = sum.z();
    }
#endif
    for (int i = 0; i < lanes; ++i) {
      Eigen::Vector3f normal(x[i], y[i], z[i]);
      if (normal.squaredNorm() < 1e-12f) {
        // Symmetric neighbourhood: fall back to the away-from-unknown N6 sum.
        for (const Offset& d : kN6Offsets)
          if (voxels[index[i] + d.halo].w == 0) normal -= d.dir;
      }
      const float norm = normal.norm();
      out->push_back({at[f0 + i].second, norm > 0 ? Eigen::Vector3f(normal / norm) : Eigen::Vector3f::UnitZ()});
    }
  }
}

// Eight bytes as one word (little-endian: byte i is bits 8i..8i+7).
inline uint64_t Bytes8(const uint8_t* p) {
  uint64_t word;
  std::memcpy(&word, p, sizeof(word));
  return word;
}

// Whether the layer of a neighbour block that faces face f (-x +x -y +y
// -z +z) of the block beside it holds a voxel that is not known empty
// (unknown, or w > 0 and v < 0).
bool FacingLayerHasNonEmpty(const Voxel* neighbour, int f) {
  const int axis = f / 2, layer = f % 2 ? 0 : kBlockEdge - 1;  // beyond +x: the neighbour's x = 0
  bool found = false;
  for (int j = 0; j < kBlockEdge; ++j)
    for (int i = 0; i < kBlockEdge; ++i) {
      const int x = axis == 0 ? layer : i, y = axis == 1 ? layer : axis == 0 ? i : j, z = axis == 2 ? layer : j;
      const Voxel& v = neighbour[(z * kBlockEdge + y) * kBlockEdge + x];
      found |= !(v.w > 0 && v.v >= 0);
    }
  return found;
}

// Runs fn(x, y, z, nullptr, out) for the voxels in the local box [lo, hi]
// (inclusive; the interior, 1 .. n-2, at most) of every touched block (of a
// known empty block only those on a face next to a block that is not), over
// chunks of blocks in parallel, and concatenates the per-chunk outputs in
// block order (deterministic whatever the thread timing).
template <class T, class Fn>
std::vector<T> ForTouchedBlocks(const TsdfVolume& volume, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                                Fn&& fn) {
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
  internal::ParallelFor(chunks, 1, volume.threads(), [&](int64_t c0, int64_t c1, int) {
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
        const void* halo = nullptr;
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
  const Eigen::Vector3i origin = volume.origin_k();
  const int n = volume.resolution(), nb = volume.blocks_per_edge();
  Extraction extraction;
  const VoxelBox interior = InteriorBox(volume);
  extraction.region = {box.lo.cwiseMax(interior.lo), box.hi.cwiseMin(interior.hi)};
  // Local voxels [from, to) of the box, clipped to the interior.
  const Eigen::Vector3i from = (box.lo - origin).cwiseMax(Eigen::Vector3i::Ones());
  const Eigen::Vector3i to = (box.hi - origin + Eigen::Vector3i::Ones()).cwiseMin(Eigen::Vector3i::Constant(n - 1));
  if ((from.array() >= to.array()).any()) return extraction;
  // Only the blocks the box meets (a shift's slab is a third of the volume
  // or less), in block order, in chunks over the threads; each chunk's
  // elements go to its own lists, joined in chunk order (deterministic).
  const Eigen::Vector3i b_lo = from / kBlockEdge;
  const Eigen::Vector3i b_n = (to - Eigen::Vector3i::Ones()) / kBlockEdge - b_lo + Eigen::Vector3i::Ones();
  const int64_t blocks = static_cast<int64_t>(b_n.x()) * b_n.y() * b_n.z();
  constexpr int64_t kChunk = 64;
  const int64_t chunks = (blocks + kChunk - 1) / kChunk;
  struct Part {
    std::vector<Element> surfels, frontels;
  };
  std::vector<Part> parts(chunks);
  std::vector<std::unique_ptr<Halo>> halos(volume.threads());
  internal::ParallelFor(chunks, 1, volume.threads(), [&](int64_t c0, int64_t c1, int worker) {
    if (!halos[worker]) halos[worker] = std::make_unique<Halo>();
    Halo& h = *halos[worker];
    std::vector<Eigen::Vector3i> todo;
    std::vector<std::pair<int, Eigen::Vector3i>> frontel_at;  // a block's frontels: halo index, voxel
    for (int64_t c = c0; c < c1; ++c) {
      Part& out = parts[c];
      // The chunk's blocks that can hold elements first, so the next one's
      // lines are asked for while this one is read.
      todo.clear();
      for (int64_t i = c * kChunk; i < std::min(blocks, (c + 1) * kChunk); ++i) {
        const int bx = b_lo.x() + static_cast<int>(i % b_n.x());
        const int by = b_lo.y() + static_cast<int>((i / b_n.x()) % b_n.y());
        const int bz = b_lo.z() + static_cast<int>(i / (static_cast<int64_t>(b_n.x()) * b_n.y()));
        if (!volume.BlockTouched(bx, by, bz)) continue;
        const BlockKind kind = volume.block_kind(bx, by, bz);
        if (kind == BlockKind::kUnknown) continue;  // no known voxel: nothing to find
        if (kind == BlockKind::kEmpty) {
          // A block of known empty voxels holds something only on a face
          // whose neighbour block is not all known empty (every N6
          // neighbour of its other voxels is known empty). Outside the
          // volume only padding voxels border it, which are not extracted.
          // Only a voxel of such a face next to one that is not known
          // empty can: the facing layer of each such neighbour is read
          // first (4 to 32 lines), and a block none of whose layers holds
          // one is skipped without its copy (~120 lines and the 26
          // neighbours' edges; in a shift's slab 9 in 10 of these blocks
          // held nothing).
          bool any_face = false;
          for (int f = 0; f < 6 && !any_face; ++f) {
            Eigen::Vector3i nbk(bx, by, bz);
            nbk[f / 2] += f % 2 ? 1 : -1;
            const bool inside = (nbk.array() >= 0).all() && (nbk.array() < nb).all();
            any_face = inside && volume.block_kind(nbk.x(), nbk.y(), nbk.z()) != BlockKind::kEmpty &&
                       FacingLayerHasNonEmpty(volume.block_data(nbk.x(), nbk.y(), nbk.z()), f);
          }
          if (!any_face) continue;
        }
        todo.emplace_back(bx, by, bz);
      }
      for (size_t t = 0; t < std::min<size_t>(2, todo.size()); ++t) Halo::Prefetch(volume, todo[t].x(), todo[t].y(), todo[t].z());
      for (size_t t = 0; t < todo.size(); ++t) {
        const int bx = todo[t].x(), by = todo[t].y(), bz = todo[t].z();
        if (t + 2 < todo.size()) Halo::Prefetch(volume, todo[t + 2].x(), todo[t + 2].y(), todo[t + 2].z());
        // The block and its one-voxel shell, copied (its voxels read 6 or
        // 26 neighbours, a third of them in blocks far apart in memory);
        // only its known empty voxels with a neighbour that is not can hold
        // an element (eq. 1, 2): picked without a branch per voxel, in
        // z, y, x order. In an empty block those lie on the faces above.
        h.Fill(volume, bx, by, bz);
        const Eigen::Vector3i b0 = Eigen::Vector3i(bx, by, bz) * kBlockEdge;
        const Eigen::Vector3i lo = from.cwiseMax(b0);
        const Eigen::Vector3i hi = to.cwiseMin(b0 + Eigen::Vector3i::Constant(kBlockEdge));  // exclusive
        frontel_at.clear();
        uint32_t diagonals = 0;  // the edge and corner neighbours its frontels' normals read
        const uint8_t* e = h.empty.data();
        // Bytes lx of a row inside [lo.x, hi.x) (a byte per voxel, 0 or 1).
        uint64_t x_bytes = 0;
        for (int x = lo.x(); x < hi.x(); ++x) x_bytes |= uint64_t{1} << (8 * (x & 7));
        for (int z = lo.z(); z < hi.z(); ++z)
          for (int y = lo.y(); y < hi.y(); ++y) {
            const int row = Halo::Index(0, y & 7, z & 7);
            // A row's 8 candidates at once: empty and not all six neighbours empty.
            uint64_t candidates = Bytes8(e + row) &
                                  ~(Bytes8(e + row - 1) & Bytes8(e + row + 1) & Bytes8(e + row - Halo::kEdge) &
                                    Bytes8(e + row + Halo::kEdge) & Bytes8(e + row - Halo::kEdge * Halo::kEdge) &
                                    Bytes8(e + row + Halo::kEdge * Halo::kEdge)) &
                                  x_bytes;
            for (; candidates != 0; candidates &= candidates - 1) {
              const int x = (b0.x() | (__builtin_ctzll(candidates) >> 3));
              const Voxel* c = &h.voxels[row + (x & 7)];
              bool surfel = false, frontel = false;
              for (const Offset& d : kN6Offsets) {
                const Voxel& v = c[d.halo];
                surfel |= v.w > 0 && v.v < 0;
                frontel |= v.w == 0;
              }
              const Eigen::Vector3i k = origin + Eigen::Vector3i(x, y, z);
              if (surfel) {
                Eigen::Vector3f gradient = Eigen::Vector3f::Zero();
                for (const Offset& d : kN6Offsets) {
                  const Voxel& v = c[d.halo];
                  // eq. 3; an unknown neighbour holds v = 0 (as KinFu stores it).
                  const float value = v.w > 0 ? static_cast<float>(v.v) : 0.0f;
                  gradient += value * d.dir;
                }
                const float norm = gradient.norm();
                out.surfels.push_back({k, norm > 0 ? Eigen::Vector3f(gradient / norm) : Eigen::Vector3f::UnitZ()});
              }
              if (frontel) {
                frontel_at.push_back({row + (x & 7), k});
                diagonals |= Halo::DiagonalsAround(x & 7, y & 7, z & 7);
              }
            }
          }
        // eq. 4-5 of the block's frontels, in their order.
        if (diagonals != 0) h.FillDiagonals(diagonals);
        FrontelNormals(h, frontel_at, &out.frontels);
      }
    }
  });
  // Joined in chunk order, each chunk copied to its place over the threads
  // (the copies fault in the new pages: ~3 µs a page on this VM).
  std::vector<size_t> at_surfel(chunks + 1, 0), at_frontel(chunks + 1, 0);
  for (int64_t c = 0; c < chunks; ++c) {
    at_surfel[c + 1] = at_surfel[c] + parts[c].surfels.size();
    at_frontel[c + 1] = at_frontel[c] + parts[c].frontels.size();
  }
  extraction.surfels.resize(at_surfel.back());
  extraction.frontels.resize(at_frontel.back());
  internal::ParallelFor(chunks, 16, volume.threads(), [&](int64_t c0, int64_t c1, int) {
    for (int64_t c = c0; c < c1; ++c) {
      std::copy(parts[c].surfels.begin(), parts[c].surfels.end(), extraction.surfels.begin() + at_surfel[c]);
      std::copy(parts[c].frontels.begin(), parts[c].frontels.end(), extraction.frontels.begin() + at_frontel[c]);
      Part().surfels.swap(parts[c].surfels);
      Part().frontels.swap(parts[c].frontels);
    }
  });
  return extraction;
}

std::vector<Eigen::Vector3d> ZeroCrossings_W(const TsdfVolume& volume) {
  return ForTouchedBlocks<Eigen::Vector3d>(
      volume, Eigen::Vector3i::Ones(), Eigen::Vector3i::Constant(volume.resolution() - 2),
      [&](int x, int y, int z, const void*, std::vector<Eigen::Vector3d>& out) {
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
