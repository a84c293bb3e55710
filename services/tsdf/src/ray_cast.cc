#include "frontel/tsdf/ray_cast.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>

#include "frontel/common/gain.h"
#include "parallel.h"

namespace frontel::tsdf {
namespace {

constexpr int kB = kBlockEdge;
constexpr int kBV = TsdfVolume::kBlockVoxels;
constexpr int16_t kEmptyV = static_cast<int16_t>(kTsdfScale);  // v = v_max
constexpr uint8_t kFar = 255;                                  // leap distance cap, blocks
constexpr double kInf = std::numeric_limits<double>::infinity();

int LocalIndex(int x, int y, int z) { return ((z & 7) * kB + (y & 7)) * kB + (x & 7); }

int ResolveThreads(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

void RayCastParams::Validate() const {
  if (ray_stride < 1 || ray_stride > 16)
    throw std::invalid_argument("RayCastParams: ray_stride must be in [1, 16], got " +
                                std::to_string(ray_stride));
  if (threads < 0 || threads > 256)
    throw std::invalid_argument("RayCastParams: threads must be in [0, 256], got " + std::to_string(threads));
  if (max_image_pixels < 1 || max_image_pixels > int64_t{16384} * 16384)
    throw std::invalid_argument("RayCastParams: max_image_pixels must be in [1, 16384^2], got " +
                                std::to_string(max_image_pixels));
}

// ---------------------------------------------------------------------------
// RayCastVolume

void RayCastVolume::Init(const TsdfVolume& live, const Eigen::Vector3i& origin_k) {
  n_ = live.resolution();
  nb_ = live.blocks_per_edge();
  e_ = live.voxel_m();
  threads_ = live.threads();
  origin_k_ = origin_k;
  const size_t blocks = static_cast<size_t>(nb_) * nb_ * nb_;
  kind_.assign(blocks, static_cast<uint8_t>(BlockKind::kUnknown));
  data_.assign(blocks, nullptr);
  uniform_w_.assign(blocks, 0);
  // Blocks the live volume overlaps (origins are multiples of kBlockEdge, so
  // blocks coincide): borrowed as they are.
  const Eigen::Vector3i db = (origin_k - live.origin_k()) / kB;
  internal::ParallelFor(nb_, 1, threads_, [&](int64_t z0, int64_t z1, int) {
    for (int bz = static_cast<int>(z0); bz < z1; ++bz)
      for (int by = 0; by < nb_; ++by)
        for (int bx = 0; bx < nb_; ++bx) {
          const Eigen::Vector3i l(bx + db.x(), by + db.y(), bz + db.z());
          if ((l.array() < 0).any() || (l.array() >= nb_).any()) continue;
          const size_t b = Block(bx, by, bz);
          kind_[b] = static_cast<uint8_t>(live.block_kind(l.x(), l.y(), l.z()));
          data_[b] = live.block_data(l.x(), l.y(), l.z());
        }
  });
}

RayCastVolume::RayCastVolume(const TsdfVolume& volume) {
  Init(volume, volume.origin_k());
  Finish();
}

RayCastVolume::RayCastVolume(const TsdfFusion& fusion, const Eigen::Vector3d& center_W) {
  if (!center_W.allFinite()) throw std::invalid_argument("RayCastVolume: volume centre is not finite");
  const TsdfVolume& live = fusion.volume();
  const Eigen::Vector3i origin = fusion.OriginFor(center_W);
  Init(live, origin);
  const Eigen::Vector3i d = origin - live.origin_k();
  if (!d.isZero()) {
    // Outside the live volume, what ShiftTo would stream in: Ω's empty voxels
    // and the point cloud (neither holds a voxel inside the live volume).
    const Eigen::Vector3i hi = origin + Eigen::Vector3i::Constant(n_ - 1);
    const Eigen::Vector3i live_lo = live.origin_k(), live_hi = live_lo + Eigen::Vector3i::Constant(n_ - 1);
    auto in_live = [&](const Eigen::Vector3i& k) {
      return (k.array() >= live_lo.array()).all() && (k.array() <= live_hi.array()).all();
    };
    std::vector<const uint16_t*> brick(kind_.size(), nullptr);
    fusion.omega().ForEachLeafInBox(
        origin, hi, [&](const Eigen::Vector3i& leaf, int edge, uint16_t w, const uint16_t* weights) {
          const Eigen::Vector3i a = leaf.cwiseMax(origin) - origin;
          const Eigen::Vector3i c = (leaf + Eigen::Vector3i::Constant(edge - 1)).cwiseMin(hi) - origin;
          for (int bz = a.z() / kB; bz <= c.z() / kB; ++bz)
            for (int by = a.y() / kB; by <= c.y() / kB; ++by)
              for (int bx = a.x() / kB; bx <= c.x() / kB; ++bx) {
                if (in_live(origin + Eigen::Vector3i(bx, by, bz) * kB)) continue;
                const size_t b = Block(bx, by, bz);
                if (weights) {
                  brick[b] = weights;
                } else {
                  kind_[b] = static_cast<uint8_t>(BlockKind::kEmpty);
                  uniform_w_[b] = w;
                }
              }
        });
    struct CloudVoxel {
      uint32_t block;
      uint16_t local;
      Voxel voxel;
    };
    std::vector<CloudVoxel> cloud;
    fusion.ForEachCloudVoxel([&](const Eigen::Vector3i& k, const Voxel& voxel) {
      const Eigen::Vector3i l = k - origin;
      if ((l.array() < 0).any() || (l.array() >= n_).any() || in_live(k)) return;
      cloud.push_back({static_cast<uint32_t>(Block(l.x() / kB, l.y() / kB, l.z() / kB)),
                       static_cast<uint16_t>(LocalIndex(l.x(), l.y(), l.z())), voxel});
    });
    std::sort(cloud.begin(), cloud.end(), [](const CloudVoxel& p, const CloudVoxel& q) {
      return p.block != q.block ? p.block < q.block : p.local < q.local;
    });
    // Blocks with a brick or cloud voxels get voxels of their own.
    std::vector<uint8_t> build(kind_.size(), 0);
    for (size_t b = 0; b < brick.size(); ++b) build[b] = brick[b] != nullptr;
    for (const CloudVoxel& c : cloud) build[c.block] = 1;
    std::vector<uint32_t> built;
    for (size_t b = 0; b < build.size(); ++b)
      if (build[b]) built.push_back(static_cast<uint32_t>(b));
    pool_.assign(built.size() * kBV, Voxel{});
    internal::ParallelFor(static_cast<int64_t>(built.size()), 64, threads_, [&](int64_t i0, int64_t i1, int) {
      for (int64_t i = i0; i < i1; ++i) {
        const uint32_t b = built[i];
        Voxel* out = &pool_[static_cast<size_t>(i) * kBV];
        if (brick[b]) {
          for (int j = 0; j < kBV; ++j) out[j] = brick[b][j] ? Voxel{kEmptyV, brick[b][j]} : Voxel{};
        } else if (uniform_w_[b]) {
          std::fill(out, out + kBV, Voxel{kEmptyV, uniform_w_[b]});
        }
        auto it = std::lower_bound(cloud.begin(), cloud.end(), b,
                                   [](const CloudVoxel& c, uint32_t block) { return c.block < block; });
        for (; it != cloud.end() && it->block == b; ++it) out[it->local] = it->voxel;
        kind_[b] = static_cast<uint8_t>(ClassifyBlock(out));
        data_[b] = out;
      }
    });
  }
  Finish();
}

void RayCastVolume::Finish() {
  slot_.assign(kind_.size(), -1);
  std::vector<size_t> mixed;
  for (size_t b = 0; b < kind_.size(); ++b)
    if (kind_[b] == static_cast<uint8_t>(BlockKind::kMixed)) {
      slot_[b] = static_cast<int32_t>(mixed.size());
      mixed.push_back(b);
    }
  mixed_.assign(mixed.size(), MixedBits{});
  internal::ParallelFor(static_cast<int64_t>(mixed.size()), 256, threads_, [&](int64_t i0, int64_t i1, int) {
    for (int64_t i = i0; i < i1; ++i) {
      const Voxel* voxels = data_[mixed[i]];
      MixedBits& bits = mixed_[i];
      for (int j = 0; j < kBV; ++j) {
        const uint64_t mask = uint64_t{1} << (j & 63);
        if (voxels[j].w == 0) {
          bits.unknown[j >> 6] |= mask;
        } else if (voxels[j].v >= 0) {
          bits.empty[j >> 6] |= mask;
        }
      }
    }
  });

  // Chessboard distance transform over the blocks (two raster passes of the
  // 26-neighbourhood with unit weights are exact for it): a ray in an empty
  // block at distance D crosses the (2D - 1)³ cube of empty blocks around it
  // in one step. Outside the volume counts as empty (rays are clipped).
  leap_.assign(kind_.size(), 0);
  for (size_t b = 0; b < kind_.size(); ++b)
    leap_[b] = kind_[b] == static_cast<uint8_t>(BlockKind::kEmpty) ? kFar : 0;
  auto pass = [&](int sign) {
    const int begin = sign > 0 ? 0 : nb_ - 1, end = sign > 0 ? nb_ : -1;
    for (int bz = begin; bz != end; bz += sign)
      for (int by = begin; by != end; by += sign)
        for (int bx = begin; bx != end; bx += sign) {
          uint8_t& d = leap_[Block(bx, by, bz)];
          if (d == 0) continue;
          int best = d;
          // The 13 neighbours already visited in this raster order.
          for (int dz = -1; dz <= 0; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
                const int x = bx + sign * dx, y = by + sign * dy, z = bz + sign * dz;
                if (x < 0 || y < 0 || z < 0 || x >= nb_ || y >= nb_ || z >= nb_) continue;
                best = std::min(best, leap_[Block(x, y, z)] + 1);
              }
          d = static_cast<uint8_t>(std::min<int>(best, kFar));
        }
  };
  pass(+1);
  pass(-1);
}

Voxel RayCastVolume::At(int x, int y, int z) const {
  if (x < 0 || y < 0 || z < 0 || x >= n_ || y >= n_ || z >= n_)
    throw std::out_of_range("RayCastVolume::At: voxel outside the volume");
  const size_t b = Block(x / kB, y / kB, z / kB);
  if (data_[b]) return data_[b][LocalIndex(x, y, z)];
  return uniform_w_[b] ? Voxel{kEmptyV, uniform_w_[b]} : Voxel{};
}

// ---------------------------------------------------------------------------
// RayCaster

namespace {

struct WalkVolume {
  int n, nb;
  const uint8_t* leap;
  const uint8_t* kind;
  const int32_t* slot;
  const RayCastVolume::MixedBits* mixed;
};

// A ray in local voxel units: p(t) = p0 + t d, t the depth z_C in metres,
// clipped to [t_in, t_out); inv = 1/d (0 where d = 0), td = |inv|.
struct Ray {
  double p0[3], d[3], inv[3], td[3];
  int step[3];
  double t_in, t_out;
};

struct Hit {
  double t;      // depth where the ray enters the voxel
  size_t block;  // block index of the voxel
  int local;     // index in the block
};

// Walks the ray voxel by voxel (Amanatides-Woo) from t_in; with kSkip it
// leaps over the all-empty cube of blocks around each empty block. Returns
// true when the first non-empty voxel is unknown (filling hit), false when it
// is occupied or the ray leaves first.
template <bool kSkip>
inline bool Walk(const WalkVolume& w, const Ray& r, Hit* hit, RayCastScore* cost) {
  const int n = w.n, nb = w.nb;
  const int sx = r.step[0], sy = r.step[1], sz = r.step[2];
  const double tdx = r.td[0], tdy = r.td[1], tdz = r.td[2];
  const double t_out = r.t_out;
  auto floor_at = [&](int a, double t) { return static_cast<int>(std::floor(r.p0[a] + t * r.d[a])); };
  auto next_t = [&](int a, int c) {
    return r.step[a] == 0 ? kInf : (c + (r.step[a] > 0 ? 1 : 0) - r.p0[a]) * r.inv[a];
  };
  double t = r.t_in;
  int cx = std::clamp(floor_at(0, t), 1, n - 2);
  int cy = std::clamp(floor_at(1, t), 1, n - 2);
  int cz = std::clamp(floor_at(2, t), 1, n - 2);
  double tx = next_t(0, cx), ty = next_t(1, cy), tz = next_t(2, cz);
  int64_t steps = 0, leaps = 0;
  bool unknown = false;
  for (;;) {
    const int bx = cx >> 3, by = cy >> 3, bz = cz >> 3;
    const size_t b = (static_cast<size_t>(bz) * nb + by) * nb + bx;
    if (kSkip && w.leap[b]) {
      // Leave the cube of blocks around b that is all known empty: on the
      // exit axis into the next voxel, on the others where the ray is.
      ++leaps;
      const int D = w.leap[b] - 1;
      const int lo[3] = {(bx - D) * kB, (by - D) * kB, (bz - D) * kB};
      const int hi[3] = {(bx + D + 1) * kB, (by + D + 1) * kB, (bz + D + 1) * kB};
      double t_exit = kInf;
      int axis = 0;
      for (int a = 0; a < 3; ++a) {
        if (r.step[a] == 0) continue;
        const double ta = ((r.step[a] > 0 ? hi[a] : lo[a]) - r.p0[a]) * r.inv[a];
        if (ta < t_exit) t_exit = ta, axis = a;
      }
      t = std::max(t, t_exit);
      if (t >= t_out) break;
      int c[3];
      for (int a = 0; a < 3; ++a)
        c[a] = a == axis ? (r.step[a] > 0 ? hi[a] : lo[a] - 1) : std::clamp(floor_at(a, t), lo[a], hi[a] - 1);
      if (c[axis] < 1 || c[axis] > n - 2) break;
      cx = std::clamp(c[0], 1, n - 2);
      cy = std::clamp(c[1], 1, n - 2);
      cz = std::clamp(c[2], 1, n - 2);
      tx = next_t(0, cx), ty = next_t(1, cy), tz = next_t(2, cz);
      continue;
    }
    const uint8_t kind = w.kind[b];
    if (kind == static_cast<uint8_t>(BlockKind::kUnknown)) {
      unknown = true;
      hit->t = t, hit->block = b, hit->local = LocalIndex(cx, cy, cz);
      break;
    }
    const RayCastVolume::MixedBits* m =
        kind == static_cast<uint8_t>(BlockKind::kMixed) ? &w.mixed[w.slot[b]] : nullptr;
    bool stop = false, left = false;
    // Within the block, register-resident.
    for (;;) {
      if (m) {
        const int li = LocalIndex(cx, cy, cz);
        if (!((m->empty[li >> 6] >> (li & 63)) & 1)) {
          unknown = (m->unknown[li >> 6] >> (li & 63)) & 1;
          if (unknown) hit->t = t, hit->block = b, hit->local = li;
          stop = true;
          break;
        }
      }
      ++steps;
      if (tx < ty && tx < tz) {
        t = tx;
        cx += sx;
        tx += tdx;
        if (t >= t_out || cx < 1 || cx > n - 2) {
          left = true;
          break;
        }
        if ((cx >> 3) != bx) break;
      } else if (ty < tz) {
        t = ty;
        cy += sy;
        ty += tdy;
        if (t >= t_out || cy < 1 || cy > n - 2) {
          left = true;
          break;
        }
        if ((cy >> 3) != by) break;
      } else {
        t = tz;
        cz += sz;
        tz += tdz;
        if (t >= t_out || cz < 1 || cz > n - 2) {
          left = true;
          break;
        }
        if ((cz >> 3) != bz) break;
      }
    }
    if (stop || left) break;
  }
  cost->voxel_steps += steps;
  cost->leaps += leaps;
  return unknown;
}

}  // namespace

namespace {

// Views this close share a cast (roll sharing), as the scorer's GroupRolls.
constexpr double kSameCentreM = 1e-6;
constexpr double kSameAxis = 1e-6;
// Roll angles are keyed to this, rad, to reuse lookup tables across viewpoints.
constexpr double kRollKeyRad = 1e-9;

// One view's camera in the volume's local voxel units, for casting rays.
struct CastFrame {
  WalkVolume walk;
  bool skip;
  int n;
  Eigen::Vector3d p0;   // eye, local voxels
  Eigen::Matrix3d R_V;  // camera rotation, voxels per metre
  double z_min, z_max;
};

// Casts the ray through normalised image point (x, y) (z_C = 1). Returns
// whether its first non-empty voxel is unknown (then *hit holds it).
bool CastRay(const CastFrame& f, double x, double y, Hit* hit, RayCastScore* score) {
  const int n = f.n;
  ++score->rays;
  // The ray in local voxels per metre of depth z_C.
  const Eigen::Vector3d d = f.R_V * Eigen::Vector3d(x, y, 1.0);
  // Clip to the interior [1, n - 1)³ and the range.
  Ray ray;
  double t_in = f.z_min, t_out = f.z_max;
  for (int a = 0; a < 3; ++a) {
    ray.p0[a] = f.p0[a];
    ray.d[a] = d[a];
    if (std::abs(d[a]) < 1e-12) {
      if (f.p0[a] < 1 || f.p0[a] >= n - 1) t_out = -1;
      ray.step[a] = 0;
      ray.td[a] = kInf;
      ray.inv[a] = 0;
      continue;
    }
    ray.inv[a] = 1.0 / d[a];
    double t0 = (1 - f.p0[a]) * ray.inv[a], t1 = (n - 1 - f.p0[a]) * ray.inv[a];
    if (t0 > t1) std::swap(t0, t1);
    t_in = std::max(t_in, t0);
    t_out = std::min(t_out, t1);
    ray.step[a] = d[a] > 0 ? 1 : -1;
    ray.td[a] = std::abs(ray.inv[a]);
  }
  if (!(t_in < t_out)) return false;
  ray.t_in = t_in;
  ray.t_out = t_out;
  return f.skip ? Walk<true>(f.walk, ray, hit, score) : Walk<false>(f.walk, ray, hit, score);
}

}  // namespace

// RCV's visited bits: 512 bits per block a ray ended in, found through a
// per-block slot table; cleared per view by the list of blocks used, so a
// view costs what its rays touched, not the volume.
class RayCaster::Visited {
 public:
  explicit Visited(size_t blocks) : slot_(blocks, -1) {}
  bool TestAndSet(size_t block, int local) {
    int32_t& s = slot_[block];
    if (s < 0) {
      s = static_cast<int32_t>(used_.size());
      used_.push_back(block);
      if (bits_.size() < used_.size()) bits_.emplace_back();
      bits_[s].fill(0);
    }
    uint64_t& word = bits_[s][local >> 6];
    const uint64_t mask = uint64_t{1} << (local & 63);
    const bool fresh = (word & mask) == 0;
    word |= mask;
    return fresh;
  }
  void Clear() {
    for (size_t b : used_) slot_[b] = -1;
    used_.clear();
  }

 private:
  std::vector<int32_t> slot_;
  std::vector<std::array<uint64_t, kBV / 64>> bits_;
  std::vector<size_t> used_;
};

/// A roll group's wide image: a fine pixel grid of focal max(fx, fy) in the
/// first roll's frame, cut into tiles of ray_stride² fine pixels (one ray
/// each); per roll, the tile each of its pixels reads.
struct RayCaster::RollTables {
  int tiles_w = 0, tiles_h = 0;
  std::vector<int32_t> cast;                 ///< tiles some roll reads, ascending
  std::vector<double> ray_x, ray_y;          ///< normalised ray of each cast tile (index into cast)
  std::vector<std::vector<int32_t>> lookup;  ///< per roll, per pixel (row-major): index into cast
};

/// A worker's per-group buffers, reused from group to group.
struct RayCaster::Shared {
  std::vector<double> gamma;  ///< per cast ray: γ of one pixel (0: not a frontier)
  std::vector<float> depth;   ///< per cast ray: hit depth
  std::vector<int32_t> block;  ///< per cast ray: hit block (-1: no frontier)
  std::vector<int16_t> local;
  std::vector<int32_t> count;  ///< per cast ray: pixels of the current roll reading it
  std::vector<int32_t> touched;
};

namespace {

std::shared_ptr<RayCaster::RollTables> MakeRollTables(const PinholeCamera& c, int stride,
                                                     const std::vector<Eigen::Matrix3d>& R_C0Ck) {
  auto tables = std::make_shared<RayCaster::RollTables>();
  auto base_xy = [&](const Eigen::Matrix3d& R, double u, double v) {
    const Eigen::Vector3d d = R * Eigen::Vector3d((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1);
    return Eigen::Vector2d(d.x() / d.z(), d.y() / d.z());
  };
  Eigen::AlignedBox2d box;
  for (const auto& R : R_C0Ck)
    for (double u : {-0.5, c.width - 0.5})
      for (double v : {-0.5, c.height - 0.5}) box.extend(base_xy(R, u, v));
  const double focal = std::max(c.fx, c.fy);
  // The fine grid's principal point a multiple of the stride from the first
  // roll's, so that roll's tiles (and rays) are the fine grid's exactly.
  auto offset = [&](double lo, double cc) {
    const double o = std::ceil(-focal * lo - cc) + 1;
    return std::ceil(std::max(0.0, o) / stride) * stride;
  };
  const double cx = c.cx + offset(box.min().x(), c.cx), cy = c.cy + offset(box.min().y(), c.cy);
  const int fine_w = static_cast<int>(std::ceil(cx + focal * box.max().x())) + 2;
  const int fine_h = static_cast<int>(std::ceil(cy + focal * box.max().y())) + 2;
  tables->tiles_w = (fine_w + stride - 1) / stride;
  tables->tiles_h = (fine_h + stride - 1) / stride;
  const size_t tiles = static_cast<size_t>(tables->tiles_w) * tables->tiles_h;
  std::vector<int32_t> index(tiles, -1);
  std::vector<std::vector<int32_t>> tile_of;
  for (const auto& R : R_C0Ck) {
    std::vector<int32_t> lookup(static_cast<size_t>(c.width) * c.height);
    for (int v = 0; v < c.height; ++v)
      for (int u = 0; u < c.width; ++u) {
        const Eigen::Vector2d xy = base_xy(R, u, v);
        // Fine pixel U covers [U - 0.5, U + 0.5), tile T fine pixels [T k, T k + k).
        const int tu = std::clamp(static_cast<int>(std::floor((focal * xy.x() + cx + 0.5) / stride)), 0,
                                  tables->tiles_w - 1);
        const int tv = std::clamp(static_cast<int>(std::floor((focal * xy.y() + cy + 0.5) / stride)), 0,
                                  tables->tiles_h - 1);
        const int32_t t = tv * tables->tiles_w + tu;
        lookup[static_cast<size_t>(v) * c.width + u] = t;
        index[t] = 0;
      }
    tile_of.push_back(std::move(lookup));
  }
  for (size_t t = 0; t < tiles; ++t) {
    if (index[t] < 0) continue;
    index[t] = static_cast<int32_t>(tables->cast.size());
    tables->cast.push_back(static_cast<int32_t>(t));
    const double centre = (stride - 1) / 2.0;
    const int tu = static_cast<int>(t % tables->tiles_w), tv = static_cast<int>(t / tables->tiles_w);
    tables->ray_x.push_back((tu * stride + centre - cx) / focal);
    tables->ray_y.push_back((tv * stride + centre - cy) / focal);
  }
  for (auto& lookup : tile_of) {
    for (int32_t& t : lookup) t = index[t];
    tables->lookup.push_back(std::move(lookup));
  }
  return tables;
}

}  // namespace

RayCaster::RayCaster(const RayCastVolume& volume, const RayCastParams& params, bool skip_empty_blocks)
    : volume_(volume), params_(params), skip_empty_blocks_(skip_empty_blocks) {
  params_.Validate();
  threads_ = ResolveThreads(params_.threads);
}

RayCastScore RayCaster::Score(const PinholeCamera& camera, const Isometry3& X_WC, RayCastMeasure measure) const {
  Visited visited(volume_.kind_.size());
  return ScoreOne(camera, X_WC, visited, measure);
}

std::vector<std::vector<size_t>> RayCaster::GroupRolls(const std::vector<Isometry3>& X_WC) {
  std::vector<std::vector<size_t>> groups;
  for (size_t v = 0; v < X_WC.size(); ++v) {
    bool placed = false;
    for (auto& group : groups) {
      const Isometry3& b = X_WC[group.front()];
      if ((X_WC[v].translation() - b.translation()).norm() <= kSameCentreM &&
          (X_WC[v].linear().col(2) - b.linear().col(2)).norm() <= kSameAxis) {
        group.push_back(v);
        placed = true;
        break;
      }
    }
    if (!placed) groups.push_back({v});
  }
  return groups;
}

std::vector<RayCastScore> RayCaster::ScoreViews(const PinholeCamera& camera, const std::vector<Isometry3>& X_WC,
                                                RayCastMeasure measure) const {
  camera.Validate();
  for (size_t i = 0; i < X_WC.size(); ++i)
    if (!IsFinite(X_WC[i]))
      throw std::invalid_argument("RayCaster::ScoreViews: pose " + std::to_string(i) + " is not finite");
  // Work items: one view, or a roll group with its tables (shared by the
  // groups with the same roll angles).
  struct Item {
    std::vector<size_t> views;
    std::shared_ptr<const RollTables> tables;
  };
  std::vector<Item> items;
  const bool sharing = measure == RayCastMeasure::kRcp   ? params_.roll_sharing_rcp
                       : measure == RayCastMeasure::kRcv ? params_.roll_sharing_rcv
                                                         : params_.roll_sharing_rcp && params_.roll_sharing_rcv;
  if (sharing) {
    std::map<std::vector<int64_t>, std::shared_ptr<const RollTables>> by_rolls;
    for (auto& group : GroupRolls(X_WC)) {
      Item item;
      item.views = std::move(group);
      if (item.views.size() > 1) {
        const Eigen::Matrix3d R_WC0 = X_WC[item.views.front()].linear();
        std::vector<Eigen::Matrix3d> R_C0Ck;
        std::vector<int64_t> key;
        for (size_t v : item.views) {
          R_C0Ck.push_back(R_WC0.transpose() * X_WC[v].linear());
          key.push_back(std::llround(std::atan2(R_C0Ck.back()(1, 0), R_C0Ck.back()(0, 0)) / kRollKeyRad));
        }
        auto& tables = by_rolls[key];
        if (!tables) tables = MakeRollTables(camera, params_.ray_stride, R_C0Ck);
        item.tables = tables;
      }
      items.push_back(std::move(item));
    }
  } else {
    for (size_t v = 0; v < X_WC.size(); ++v) items.push_back({{v}, nullptr});
  }
  std::vector<RayCastScore> scores(X_WC.size());
  const int threads = static_cast<int>(std::min<size_t>(threads_, std::max<size_t>(1, items.size())));
  std::vector<std::unique_ptr<Visited>> visited(threads);
  std::vector<Shared> shared(threads);
  internal::ParallelFor(static_cast<int64_t>(items.size()), 1, threads, [&](int64_t i0, int64_t i1, int worker) {
    if (!visited[worker]) visited[worker] = std::make_unique<Visited>(volume_.kind_.size());
    for (int64_t i = i0; i < i1; ++i) {
      const Item& item = items[i];
      if (item.tables) {
        ScoreGroup(camera, X_WC, item.views, *item.tables, *visited[worker], shared[worker], measure, &scores);
      } else {
        scores[item.views.front()] = ScoreOne(camera, X_WC[item.views.front()], *visited[worker], measure);
      }
    }
  });
  return scores;
}

namespace {

CastFrame MakeCastFrame(const WalkVolume& walk, bool skip, int n, double e, const Eigen::Vector3i& origin_k,
                        const PinholeCamera& camera, const Isometry3& X_WC) {
  CastFrame f{walk, skip, n, X_WC.translation() / e - origin_k.cast<double>(), X_WC.linear() / e,
              camera.min_range_m, camera.max_range_m};
  return f;
}

}  // namespace

RayCastScore RayCaster::ScoreOne(const PinholeCamera& camera, const Isometry3& X_WC, Visited& visited,
                                 RayCastMeasure measure) const {
  camera.Validate();
  if (!IsFinite(X_WC)) throw std::invalid_argument("RayCaster::Score: pose X_WC is not finite");
  const RayCastVolume& vol = volume_;
  const double e = vol.e_;
  const CastFrame frame = MakeCastFrame(
      WalkVolume{vol.n_, vol.nb_, vol.leap_.data(), vol.kind_.data(), vol.slot_.data(), vol.mixed_.data()},
      skip_empty_blocks_, vol.n_, e, vol.origin_k_, camera, X_WC);
  const double pixel_area = 1.0 / (camera.fx * camera.fy);  // (z/F)² per z², F² = fx fy
  const double r = ElementRadius(e);
  const double voxels_per_m2 = 1.0 / (e * e);
  const int k = params_.ray_stride;
  const bool rcp = measure != RayCastMeasure::kRcv, rcv = measure != RayCastMeasure::kRcp;

  RayCastScore score;
  visited.Clear();
  for (int v0 = 0; v0 < camera.height; v0 += k) {
    const int tile_h = std::min(k, camera.height - v0);
    const double vc = v0 + (tile_h - 1) / 2.0;
    for (int u0 = 0; u0 < camera.width; u0 += k) {
      const int tile_w = std::min(k, camera.width - u0);
      const double uc = u0 + (tile_w - 1) / 2.0;
      const int tile_pixels = tile_w * tile_h;
      Hit hit;
      if (!CastRay(frame, (uc - camera.cx) / camera.fx, (vc - camera.cy) / camera.fy, &hit, &score)) continue;
      const double t = hit.t;
      score.frontier_pixels += tile_pixels;
      if (rcp) score.rcp_gain_m2 += tile_pixels * PixelGain(t, r, pixel_area);
      if (rcv && visited.TestAndSet(hit.block, hit.local)) {
        ++score.rcv_unknown_voxels;
        score.rcv_gain_voxels += std::clamp(tile_pixels * t * t * pixel_area * voxels_per_m2, 1.0,
                                            static_cast<double>(tile_pixels));
      }
    }
  }
  return score;
}

void RayCaster::ScoreGroup(const PinholeCamera& camera, const std::vector<Isometry3>& X_WC,
                           const std::vector<size_t>& group, const RollTables& tables, Visited& visited,
                           Shared& shared, RayCastMeasure measure, std::vector<RayCastScore>* scores) const {
  const RayCastVolume& vol = volume_;
  const double e = vol.e_;
  const CastFrame frame = MakeCastFrame(
      WalkVolume{vol.n_, vol.nb_, vol.leap_.data(), vol.kind_.data(), vol.slot_.data(), vol.mixed_.data()},
      skip_empty_blocks_, vol.n_, e, vol.origin_k_, camera, X_WC[group.front()]);
  const double pixel_area = 1.0 / (camera.fx * camera.fy);
  const double r = ElementRadius(e);
  const double voxels_per_m2 = 1.0 / (e * e);
  const bool rcp = measure != RayCastMeasure::kRcv, rcv = measure != RayCastMeasure::kRcp;

  // The wide image's rays, once.
  const size_t rays = tables.cast.size();
  shared.gamma.assign(rays, 0.0f);
  shared.depth.resize(rays);
  shared.block.assign(rays, -1);
  shared.local.resize(rays);
  RayCastScore cost;
  for (size_t i = 0; i < rays; ++i) {
    Hit hit;
    if (!CastRay(frame, tables.ray_x[i], tables.ray_y[i], &hit, &cost)) continue;
    shared.gamma[i] = PixelGain(hit.t, r, pixel_area);
    shared.depth[i] = static_cast<float>(hit.t);
    shared.block[i] = static_cast<int32_t>(hit.block);
    shared.local[i] = static_cast<int16_t>(hit.local);
  }
  // Each roll reads its pixels' rays.
  shared.count.assign(rays, 0);
  for (size_t g = 0; g < group.size(); ++g) {
    RayCastScore score;
    if (g == 0) score.rays = cost.rays, score.voxel_steps = cost.voxel_steps, score.leaps = cost.leaps;
    const std::vector<int32_t>& lookup = tables.lookup[g];
    double gain = 0;
    int64_t frontier = 0;
    shared.touched.clear();
    for (const int32_t i : lookup) {
      if (shared.block[i] < 0) continue;
      ++frontier;
      gain += shared.gamma[i];
      if (rcv && shared.count[i]++ == 0) shared.touched.push_back(i);
    }
    score.frontier_pixels = frontier;
    if (rcp) score.rcp_gain_m2 = gain;
    if (rcv) {
      visited.Clear();
      for (const int32_t i : shared.touched) {
        const double p = shared.count[i], t = shared.depth[i];
        shared.count[i] = 0;
        if (!visited.TestAndSet(static_cast<size_t>(shared.block[i]), shared.local[i])) continue;
        ++score.rcv_unknown_voxels;
        score.rcv_gain_voxels += std::clamp(p * t * t * pixel_area * voxels_per_m2, 1.0, p);
      }
    }
    (*scores)[group[g]] = score;
  }
}

// ---------------------------------------------------------------------------

std::vector<RayCastScore> ScoreViews(const TsdfFusion& fusion, const PinholeCamera& camera,
                                     const std::vector<ScoringView>& views, const RayCastParams& params,
                                     RayCastTimings* timings, RayCastMeasure measure) {
  params.Validate();
  camera.Validate();
  // Group by snapped origin, in order of first appearance.
  std::map<std::tuple<int, int, int>, size_t> group_of;
  std::vector<std::vector<size_t>> groups;
  std::vector<Eigen::Vector3d> centers;
  for (size_t i = 0; i < views.size(); ++i) {
    if (!views[i].volume_center_W.allFinite())
      throw std::invalid_argument("view " + std::to_string(i) + ": volume centre is not finite");
    if (!IsFinite(views[i].X_WC))
      throw std::invalid_argument("view " + std::to_string(i) + ": pose is not finite");
    const Eigen::Vector3i o = fusion.OriginFor(views[i].volume_center_W);
    const auto [it, fresh] = group_of.emplace(std::make_tuple(o.x(), o.y(), o.z()), groups.size());
    if (fresh) {
      groups.emplace_back();
      centers.push_back(views[i].volume_center_W);
    }
    groups[it->second].push_back(i);
  }
  std::vector<RayCastScore> scores(views.size());
  RayCastTimings t;
  for (size_t g = 0; g < groups.size(); ++g) {
    const auto t0 = Clock::now();
    const RayCastVolume volume(fusion, centers[g]);
    const auto t1 = Clock::now();
    std::vector<Isometry3> poses;
    poses.reserve(groups[g].size());
    for (size_t i : groups[g]) poses.push_back(views[i].X_WC);
    const std::vector<RayCastScore> part = RayCaster(volume, params).ScoreViews(camera, poses, measure);
    for (size_t j = 0; j < part.size(); ++j) scores[groups[g][j]] = part[j];
    const auto t2 = Clock::now();
    t.shift_s += Seconds(t0, t1);
    t.raycast_s += Seconds(t1, t2);
    ++t.volumes;
  }
  if (timings) *timings = t;
  return scores;
}

}  // namespace frontel::tsdf
