#include "frontel/tsdf/fusion.h"

#include "parallel.h"
#include "voxel_order_sort.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "frontel/common/time.h"
#include "frontel/common/voxel_key.h"
#include "frontel/tsdf/map_delta.h"

namespace frontel::tsdf {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
double ProcessCpuMs() { return 1e3 * ProcessCpuSeconds(); }

static_assert(kBlockEdge == EmptyOctree::kBrickEdge, "volume blocks stream as Ω bricks");
constexpr int16_t kEmptyV = static_cast<int16_t>(kTsdfScale);  // v = v_max

bool InBox(const Eigen::Vector3i& k, const Eigen::Vector3i& lo, int n) {
  return (k.array() >= lo.array()).all() && (k.array() < (lo.array() + n)).all();
}

ElementDelta BoxDelta(Extraction&& extraction) {
  ElementDelta delta;
  delta.kind = ElementDelta::Kind::kBox;
  delta.box = extraction.region;
  delta.surfels = std::move(extraction.surfels);
  delta.frontels = std::move(extraction.frontels);
  return delta;
}

}  // namespace

TsdfFusion::TsdfFusion(const VolumeParams& params, const Eigen::Vector3d& initial_center_W,
                       double element_block_m)
    : volume_(params), omega_(16), store_(element_block_m) {
  CheckPosition(params, initial_center_W, "TsdfFusion: initial centre");
  volume_.Move(OriginFor(initial_center_W));
}

double TsdfFusion::MaxAbsCoordinateM(const VolumeParams& params) {
  constexpr double kWorldBoundM = 1000.0;
  constexpr double kKeyVoxels = kVoxelKeyHalfRange;  // PackVoxelKey: 21 bits per axis, offset by 2^20
  return std::min(kWorldBoundM, 0.5 * (kKeyVoxels - params.resolution) * params.voxel_m);
}

void TsdfFusion::CheckPosition(const VolumeParams& params, const Eigen::Vector3d& p_W,
                               const std::string& what) {
  const double bound = MaxAbsCoordinateM(params);
  if (p_W.allFinite() && p_W.cwiseAbs().maxCoeff() <= bound) return;
  std::ostringstream out;
  out << what << " [" << p_W.transpose() << "] is " << (p_W.allFinite() ? "beyond" : "not finite within")
      << " ±" << bound << " m on some axis (the voxel key range)";
  throw std::invalid_argument(out.str());
}

Eigen::Vector3i TsdfFusion::OriginFor(const Eigen::Vector3d& center_W) const {
  return grid().OriginFor(center_W);
}

IntegrationStats TsdfFusion::Integrate(const cv::Mat& depth_m, const PinholeCamera& camera,
                                       const Isometry3& X_WC, std::vector<ElementDelta>* deltas) {
  if (!IsFinite(X_WC)) throw std::invalid_argument("TsdfFusion::Integrate: pose X_WC is not finite");
  CheckPosition(volume_.params(), X_WC.translation(), "TsdfFusion::Integrate: camera position");
  const double E = volume_.resolution() * volume_.voxel_m();
  const Eigen::Vector3d ahead_W = X_WC * Eigen::Vector3d(0, 0, E / 2);
  if ((ahead_W - volume_.Center_W()).norm() > E / 3) {
    std::vector<ElementDelta> shift = ShiftTo(ahead_W);
    if (deltas) {
      for (ElementDelta& d : shift) deltas->push_back(std::move(d));
    }
  }
  return volume_.Integrate(depth_m, camera, X_WC);
}

namespace {

/// a less b, as disjoint boxes (none when b holds a).
std::vector<VoxelBox> BoxMinus(const VoxelBox& a, const VoxelBox& b) {
  const bool overlap = (a.lo.array() <= b.hi.array()).all() && (b.lo.array() <= a.hi.array()).all();
  if (!overlap) return {a};
  std::vector<VoxelBox> pieces;
  VoxelBox rest = a;
  for (int axis = 0; axis < 3; ++axis) {
    if (rest.lo[axis] < b.lo[axis]) {
      VoxelBox piece = rest;
      piece.hi[axis] = b.lo[axis] - 1;
      pieces.push_back(piece);
      rest.lo[axis] = b.lo[axis];
    }
    if (rest.hi[axis] > b.hi[axis]) {
      VoxelBox piece = rest;
      piece.lo[axis] = b.hi[axis] + 1;
      pieces.push_back(piece);
      rest.hi[axis] = b.hi[axis];
    }
  }
  return pieces;  // rest lies in b
}

}  // namespace

std::vector<ElementDelta> TsdfFusion::ShiftTo(const Eigen::Vector3d& target_W) {
  CheckPosition(volume_.params(), target_W, "TsdfFusion::ShiftTo: target");
  const int n = volume_.resolution();
  const Eigen::Vector3i old_origin = volume_.origin_k();
  const Eigen::Vector3i new_origin = OriginFor(target_W);
  const auto t0 = Clock::now();
  const double cpu0 = ProcessCpuMs();
  ++outside_revision_;
  // Extracted now: only the part of the old interior that the new volume's
  // interior does not hold (the next extraction there, at the next OBSERVE,
  // replaces the rest, as it would have replaced a whole extraction now).
  const VoxelBox new_interior{new_origin + Eigen::Vector3i::Ones(),
                              new_origin + Eigen::Vector3i::Constant(n - 2)};
  std::vector<ElementDelta> deltas;
  for (const VoxelBox& leaving : BoxMinus(InteriorBox(volume_), new_interior)) {
    deltas.push_back(BoxDelta(ExtractBox(volume_, leaving)));
  }
  Apply(deltas);
  const auto t1 = Clock::now();
  const double cpu1 = ProcessCpuMs();

  // Out: what leaves the volume goes to the point cloud or to Ω, block by
  // block; a block of one weight goes to Ω in a single call. Threads scan
  // z slabs of blocks into their own lists; the shared maps take them after.
  const int nb = volume_.blocks_per_edge();
  struct Leaving {
    std::vector<std::pair<Eigen::Vector3i, TsdfPointCloud::Brick>> cloud;
    // Ω's bricks: most are of one weight (free space seen alike, or none);
    // the others' 1 KB arrays are filled here, over the threads, and become
    // Ω's leaves as they are (fresh memory costs ~3 µs a page on this VM:
    // a second array and copy per brick in the serial part cost more than
    // the scan).
    std::vector<std::pair<Eigen::Vector3i, uint16_t>> uniform;
    std::vector<std::pair<Eigen::Vector3i, std::unique_ptr<EmptyOctree::Brick>>> bricks;
  };
  std::vector<Leaving> leaving(static_cast<size_t>(volume_.threads()));
  internal::ParallelFor(nb, 1, volume_.threads(), [&](int64_t z0, int64_t z1, int worker) {
    Leaving& out = leaving[worker];
    std::unique_ptr<EmptyOctree::Brick> weights_owned;
    for (int bz = static_cast<int>(z0); bz < z1; ++bz)
      for (int by = 0; by < nb; ++by)
        for (int bx = 0; bx < nb; ++bx) {
          const Eigen::Vector3i b0 = Eigen::Vector3i(bx, by, bz) * kBlockEdge;
          const Eigen::Vector3i k0 = old_origin + b0, k1 = k0 + Eigen::Vector3i::Constant(kBlockEdge - 1);
          if (InBox(k0, new_origin, n) && InBox(k1, new_origin, n)) continue;  // stays
          if (!volume_.BlockTouched(bx, by, bz)) continue;                     // all unknown
          // Origins are multiples of kBlockEdge, so a block is wholly in or
          // out, and it is one brick of the point cloud and of Ω.
          TsdfPointCloud::Brick band;
          const Voxel* block = volume_.block_data(bx, by, bz);
          if (!weights_owned) weights_owned.reset(new EmptyOctree::Brick);  // every weight is written below
          EmptyOctree::Brick& weights = *weights_owned;
          bool uniform = true;
          for (int i = 0; i < TsdfVolume::kBlockVoxels; ++i) {
            const Voxel& voxel = block[i];  // x-fastest, as Ω's and the cloud's bricks
            weights[i] = 0;
            if (voxel.w > 0) {
              if (voxel.v < kEmptyV) {
                band.push_back({static_cast<uint16_t>(i), voxel});
              } else {
                weights[i] = voxel.w;
              }
            }
            uniform = uniform && weights[i] == weights[0];
          }
          if (!band.empty()) out.cloud.emplace_back(TsdfPointCloud::BrickOf(k0), std::move(band));
          if (uniform) {
            out.uniform.emplace_back(k0, weights[0]);
          } else {
            out.bricks.emplace_back(k0, std::move(weights_owned));
          }
          volume_.ClearBlock(bx, by, bz);  // read: Move hands its storage to an arriving block
        }
  });
  for (Leaving& out : leaving) {
    for (auto& [brick, band] : out.cloud) cloud_.Merge(brick, std::move(band));
    for (const auto& [k0, w] : out.uniform) omega_.SetBrickUniform(k0, w);
    for (auto& [k0, weights] : out.bricks) omega_.SetBrick(k0, std::move(weights));
  }
  const auto t_out = Clock::now();
  volume_.Move(new_origin);
  const auto t_move = Clock::now();
  // In: the new region from the point cloud and Ω, which give it up.
  const Eigen::Vector3i new_hi = new_origin + Eigen::Vector3i::Constant(n - 1);
  // Ω by leaf: a uniform leaf fills its part of the box block by block, a
  // brick is one block (both on the block grid, as the volume's origin).
  omega_.ForEachLeafInBox(new_origin, new_hi,
                          [&](const Eigen::Vector3i& o, int edge, uint16_t w, const uint16_t* brick) {
                            const Eigen::Vector3i lo = o.cwiseMax(new_origin) - new_origin;
                            const Eigen::Vector3i hi =
                                (o + Eigen::Vector3i::Constant(edge - 1)).cwiseMin(new_hi) - new_origin;
                            if (!brick) {
                              volume_.FillKnownEmpty(lo, hi, w);
                            } else if (edge == kBlockEdge && (lo.x() | lo.y() | lo.z()) % kBlockEdge == 0 &&
                                       (hi - lo).cwiseEqual(kBlockEdge - 1).all()) {
                              volume_.StoreKnownEmptyBlock(lo.x() / kBlockEdge, lo.y() / kBlockEdge,
                                                           lo.z() / kBlockEdge, brick);
                            } else {  // off the block grid: voxel by voxel
                              for (int z = lo.z(); z <= hi.z(); ++z)
                                for (int y = lo.y(); y <= hi.y(); ++y)
                                  for (int x = lo.x(); x <= hi.x(); ++x) {
                                    const Eigen::Vector3i d = Eigen::Vector3i(x, y, z) + new_origin - o;
                                    const uint16_t wv = brick[(d.z() * edge + d.y()) * edge + d.x()];
                                    if (wv > 0) volume_.Store(x, y, z, Voxel{kEmptyV, wv});
                                  }
                            }
                          });
  omega_.ClearBox(new_origin, new_hi);
  cloud_.TakeBox(new_origin, new_hi, [&](const Eigen::Vector3i& k, const Voxel& voxel) {
    const Eigen::Vector3i local = k - new_origin;
    volume_.Store(local.x(), local.y(), local.z(), voxel);
  });
  volume_.UpdateBlockKinds();
  const auto t2 = Clock::now();
  ++stats_.shifts;
  stats_.last_extraction_ms = Ms(t0, t1);
  stats_.last_shift_ms = Ms(t1, t2);
  stats_.last_extraction_cpu_ms = cpu1 - cpu0;
  stats_.last_shift_cpu_ms = ProcessCpuMs() - cpu1;
  stats_.last_shift_out_ms = Ms(t1, t_out);
  stats_.last_shift_move_ms = Ms(t_out, t_move);
  stats_.last_shift_in_ms = Ms(t_move, t2);
  stats_.total_shift_ms += Ms(t0, t2);
  stats_.total_shift_cpu_ms += stats_.last_shift_cpu_ms + stats_.last_extraction_cpu_ms;
  return deltas;
}

ElementDelta TsdfFusion::Observe() {
  ElementDelta delta = BoxDelta(Extract(volume_));
  Apply({&delta, 1});
  return delta;
}

void TsdfFusion::Apply(std::span<const ElementDelta> deltas) {
  if (deltas.empty()) return;
  if (ApplyGrouped(deltas)) {
    ++stats_.store_updates_grouped;
  } else {
    store_.Apply(ToMapDelta(deltas, volume_.voxel_m()));
    ++stats_.store_updates_plain;
  }
}

namespace {

}  // namespace

bool TsdfFusion::ApplyGrouped(std::span<const ElementDelta> deltas) {
  // ToMapDelta + ElementMap::Apply, over the threads: each element's map
  // block is found in parallel, the elements are counted into their blocks
  // once, and each block's are put in position order in parallel by an
  // integer key: position order is voxel index order (x, then y, then z), as
  // p = (k + ½)e. The map then takes the blocks as they are. The same
  // result; false (nothing applied) where the shortcut does not hold: a
  // voxel index beyond kOrderRange of the volume's origin or a block key far
  // off the volume (a POI sphere far out), or two voxel indices at one float
  // position.
  constexpr int kOrderBits = 11, kOrderRange = 1 << kOrderBits;  // >= the largest resolution
  constexpr int kIndexBits = 64 - 3 * kOrderBits;
  static_assert(kOrderBits == internal::kVoxelOrderDigitBits, "the sort takes the voxel order in 11-bit digits");
  constexpr uint32_t kNone = 0xFFFFFFFF;
  const double e = volume_.voxel_m(), block_m = store_.block_size_m();
  const Eigen::Vector3i base = volume_.origin_k();
  std::vector<map::ClearRegion> regions;
  for (const ElementDelta& d : deltas) regions.push_back(ToRegion(d, e));
  // The map blocks around the volume, densely numbered.
  const map::BlockKey key_lo = map::BlockKeyOf((base.cast<double>() * e).cast<float>(), block_m);
  const map::BlockKey key_hi = map::BlockKeyOf(
      ((base + Eigen::Vector3i::Constant(volume_.resolution())).cast<double>() * e).cast<float>(), block_m);
  int64_t span[3], cells = 1;
  for (int a = 0; a < 3; ++a) {
    span[a] = static_cast<int64_t>(key_hi[a]) - key_lo[a] + 3;  // a block of slack each side for rounding
    cells *= span[a];
  }
  if (cells > (int64_t{1} << 22)) return false;
  // ToMapElement's position and BlockKeyOf's key per axis depend on that
  // axis's voxel index alone: one table per axis over the volume's indices
  // (kOrderRange of them from its origin), the same floats and keys.
  std::array<std::vector<float>, 3> position_of;
  std::array<std::vector<int32_t>, 3> key_of;
  for (int a = 0; a < 3; ++a) {
    position_of[a].resize(kOrderRange);
    key_of[a].resize(kOrderRange);
    for (int i = 0; i < kOrderRange; ++i) {
      Element probe{Eigen::Vector3i::Constant(base[a] + i), Eigen::Vector3f::Zero()};
      const map::Element m = ToMapElement(probe, e);
      position_of[a][i] = m.position_W[a];
      key_of[a][i] = map::BlockKeyOf(m.position_W, block_m)[a];
    }
  }
  // Distinct voxels at one float position (a voxel far below the float
  // spacing) would leave the map's order to their input order: then not here.
  for (int a = 0; a < 3; ++a)
    for (int i = 1; i < kOrderRange; ++i)
      if (!(position_of[a][i - 1] < position_of[a][i])) return false;
  const float radius = static_cast<float>(ElementRadius(e));
  auto map_element = [&](const Element& from) {
    const Eigen::Vector3i k = from.k - base;  // in [0, kOrderRange) (checked below)
    map::Element m;
    m.position_W = Eigen::Vector3f(position_of[0][k.x()], position_of[1][k.y()], position_of[2][k.z()]);
    m.normal_W = from.n_W;
    m.radius_m = radius;
    return m;
  };
  // Elements of one kind of the batch, numbered through the deltas in order.
  size_t total[2] = {0, 0};
  std::vector<size_t> first[2];
  for (int kind = 0; kind < 2; ++kind)
    for (const ElementDelta& d : deltas) {
      first[kind].push_back(total[kind]);
      total[kind] += (kind ? d.frontels : d.surfels).size();
    }
  if (std::max(total[0], total[1]) >= (size_t{1} << kIndexBits)) return false;
  // Each element's block cell (kNone: a later region of the batch clears it,
  // as in ToMapDelta), counted into segments by (cell, kind), in contiguous
  // ranges of the elements over the threads, each range with counts of its
  // own; then each element's sort key (voxel order, then its rank in the
  // segment) and normal written into its segment, each range from cursors
  // of its own (so a segment holds its elements in input order whatever the
  // threads), the normals copied while the elements are read in order
  // (after the sort each is read from its segment's copy, not gathered from
  // the whole extraction).
  const size_t segments = static_cast<size_t>(cells) * 2;
  const int ranges = segments * 8 * volume_.threads() <= (size_t{1} << 22) ? 8 * volume_.threads() : 1;
  auto range_begin = [&](int kind, int r) { return total[kind] * r / ranges; };
  std::vector<uint32_t> range_count(static_cast<size_t>(ranges) * segments, 0);
  std::vector<uint32_t> cell_of[2];
  for (int kind = 0; kind < 2; ++kind) cell_of[kind].resize(total[kind]);
  std::atomic<bool> off_grid{false};
  internal::ParallelFor(2 * ranges, 1, volume_.threads(), [&](int64_t u0, int64_t u1, int) {
    for (int64_t u = u0; u < u1; ++u) {
      const int kind = static_cast<int>(u / ranges), range = static_cast<int>(u % ranges);
      uint32_t* count = &range_count[static_cast<size_t>(range) * segments];
      for (size_t j = range_begin(kind, range); j < range_begin(kind, range + 1); ++j) {
        size_t i = deltas.size() - 1;
        while (first[kind][i] > j) --i;
        const Element& from = (kind ? deltas[i].frontels : deltas[i].surfels)[j - first[kind][i]];
        const Eigen::Vector3i k = from.k - base;
        if ((k.array() < 0).any() || (k.array() >= kOrderRange).any()) {
          off_grid = true;
          return;
        }
        const map::Element m = map_element(from);
        bool cleared_later = false;
        for (size_t r = i + 1; r < regions.size() && !cleared_later; ++r)
          cleared_later = regions[r].Contains(m.position_W);
        if (cleared_later) {
          cell_of[kind][j] = kNone;
          continue;
        }
        int64_t cell = 0;
        bool inside = true;
        for (int a = 2; a >= 0; --a) {
          const int64_t c = static_cast<int64_t>(key_of[a][k[a]]) - key_lo[a] + 1;
          inside = inside && c >= 0 && c < span[a];
          cell = cell * span[a] + c;
        }
        if (!inside) {
          off_grid = true;
          return;
        }
        cell_of[kind][j] = static_cast<uint32_t>(cell);
        ++count[2 * static_cast<size_t>(cell) + kind];
      }
    }
  });
  if (off_grid) return false;
  std::vector<size_t> segment_begin(segments + 1, 0);
  std::vector<size_t> cursor(static_cast<size_t>(ranges) * segments);
  for (size_t s = 0; s < segments; ++s) {
    size_t at = segment_begin[s];
    for (int r = 0; r < ranges; ++r) {
      cursor[static_cast<size_t>(r) * segments + s] = at;
      at += range_count[static_cast<size_t>(r) * segments + s];
    }
    segment_begin[s + 1] = at;
  }
  std::vector<uint64_t> keys(segment_begin.back());
  std::vector<Eigen::Vector3f> normals(segment_begin.back());
  internal::ParallelFor(2 * ranges, 1, volume_.threads(), [&](int64_t u0, int64_t u1, int) {
    for (int64_t u = u0; u < u1; ++u) {
      const int kind = static_cast<int>(u / ranges), r = static_cast<int>(u % ranges);
      size_t* at = &cursor[static_cast<size_t>(r) * segments];
      const size_t j0 = range_begin(kind, r), j1 = range_begin(kind, r + 1);
      size_t i = 0;  // the delta of element j
      for (size_t j = j0; j < j1; ++j) {
        const uint32_t c = cell_of[kind][j];
        if (c == kNone) continue;
        while (i + 1 < deltas.size() && first[kind][i + 1] <= j) ++i;
        const Element& from = (kind ? deltas[i].frontels : deltas[i].surfels)[j - first[kind][i]];
        const Eigen::Vector3i k = from.k - base;
        const uint64_t order = (static_cast<uint64_t>(k.x()) << (2 * kOrderBits)) |
                               (static_cast<uint64_t>(k.y()) << kOrderBits) | static_cast<uint64_t>(k.z());
        const size_t s = 2 * static_cast<size_t>(c) + kind;
        const size_t place = at[s]++;
        keys[place] = (order << kIndexBits) | (place - segment_begin[s]);
        normals[place] = from.n_W;
      }
    }
  });
  std::vector<size_t> cells_used;
  for (size_t c = 0; c < static_cast<size_t>(cells); ++c)
    if (segment_begin[2 * c + 2] > segment_begin[2 * c]) cells_used.push_back(c);
  std::vector<std::pair<map::BlockKey, map::BlockElements>> added(cells_used.size());
  constexpr uint64_t kIndexMask = (uint64_t{1} << kIndexBits) - 1, kAxisMask = kOrderRange - 1;
  internal::ParallelFor(static_cast<int64_t>(cells_used.size()), 1, volume_.threads(), [&](int64_t g0, int64_t g1, int) {
    std::vector<uint64_t> segment, scratch;
    for (int64_t g = g0; g < g1; ++g) {
      int64_t c = static_cast<int64_t>(cells_used[g]);
      for (int a = 0; a < 3; ++a) {
        added[g].first[a] = static_cast<int32_t>(c % span[a] + key_lo[a] - 1);
        c /= span[a];
      }
      for (int kind = 0; kind < 2; ++kind) {
        const size_t s = 2 * cells_used[g] + kind;
        segment.assign(keys.begin() + segment_begin[s], keys.begin() + segment_begin[s + 1]);
        internal::SortByVoxelOrder(&segment, &scratch, kIndexBits);
        std::vector<map::Element>& out = kind == 0 ? added[g].second.surfels : added[g].second.frontels;
        out.resize(segment.size());
        const Eigen::Vector3f* segment_normals = normals.data() + segment_begin[s];
        for (size_t j = 0; j < segment.size(); ++j) {
          const uint64_t order = segment[j] >> kIndexBits;  // the element's voxel, less base
          map::Element& m = out[j];
          m.position_W = Eigen::Vector3f(position_of[0][order >> (2 * kOrderBits)],
                                         position_of[1][(order >> kOrderBits) & kAxisMask],
                                         position_of[2][order & kAxisMask]);
          m.normal_W = segment_normals[segment[j] & kIndexMask];
          m.radius_m = radius;
        }
      }
    }
  });
  store_.ApplyGrouped(regions, std::move(added));
  return true;
}

Voxel TsdfFusion::Lookup(const Eigen::Vector3i& k) const {
  if (InBox(k, volume_.origin_k(), volume_.resolution())) {
    const Eigen::Vector3i local = k - volume_.origin_k();
    return volume_.at(local.x(), local.y(), local.z());
  }
  if (const Voxel* voxel = cloud_.Find(k)) return *voxel;
  const uint16_t w = omega_.Get(k);
  return w ? Voxel{kEmptyV, w} : Voxel{};
}

std::vector<ElementDelta> TsdfFusion::InitPois(const std::vector<Poi>& pois) {
  const double e = volume_.voxel_m();
  const int n = volume_.resolution();
  ++outside_revision_;
  std::vector<ElementDelta> deltas;
  for (const Poi& poi : pois) {
    if (!poi.center_W.allFinite() || !(std::isfinite(poi.radius_m) && poi.radius_m > 0))
      throw std::invalid_argument("TsdfFusion::InitPois: POI centre must be finite and radius > 0");
    CheckPosition(volume_.params(), poi.center_W, "TsdfFusion::InitPois: POI centre");
    volume_.ClearSphere(poi.center_W, poi.radius_m);
    auto inside = [&](const Eigen::Vector3i& k) {
      return ((k.cast<double>().array() + 0.5) * e - poi.center_W.array()).matrix().norm() <= poi.radius_m;
    };
    const Eigen::Vector3i lo =
        (poi.center_W / e).array().floor().cast<int>() - static_cast<int>(std::ceil(poi.radius_m / e)) - 1;
    const Eigen::Vector3i hi =
        (poi.center_W / e).array().floor().cast<int>() + static_cast<int>(std::ceil(poi.radius_m / e)) + 1;
    // eq. 6: an Ω voxel outside the sphere with a known 6-neighbour inside it.
    ElementDelta delta;
    delta.kind = ElementDelta::Kind::kSphere;
    delta.center_W = poi.center_W;
    delta.radius_m = poi.radius_m;
    const Eigen::Vector3i offsets[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    omega_.ForEachInBox(lo, hi, [&](const Eigen::Vector3i& k, uint16_t) {
      if (inside(k) || InBox(k, volume_.origin_k(), n)) return;
      for (const auto& d : offsets) {
        const Eigen::Vector3i c = k + d;
        if (inside(c) && !InBox(c, volume_.origin_k(), n) && omega_.Get(c) > 0) {
          const Eigen::Vector3d p = (k.cast<double>().array() + 0.5) * e;
          delta.frontels.push_back({k, (p - poi.center_W).normalized().cast<float>()});
          return;
        }
      }
    });
    // The sphere becomes unknown outside the volume too.
    for (int z = lo.z(); z <= hi.z(); ++z)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int x = lo.x(); x <= hi.x(); ++x) {
          const Eigen::Vector3i k(x, y, z);
          if (!inside(k) || InBox(k, volume_.origin_k(), n)) continue;
          if (omega_.Get(k)) omega_.Set(k, 0);
          cloud_.Erase(k);
        }
    Apply({&delta, 1});  // the sphere's elements go, the eq. 6 frontels come
    deltas.push_back(std::move(delta));
  }
  return deltas;
}

int64_t TsdfFusion::UnknownInPois(const std::vector<Poi>& pois) const {
  const double e = volume_.voxel_m();
  int64_t unknown = 0;
  for (const Poi& poi : pois) {
    const int r = static_cast<int>(std::ceil(poi.radius_m / e)) + 1;
    const Eigen::Vector3i c = (poi.center_W / e).array().floor().cast<int>();
    for (int z = c.z() - r; z <= c.z() + r; ++z)
      for (int y = c.y() - r; y <= c.y() + r; ++y)
        for (int x = c.x() - r; x <= c.x() + r; ++x) {
          const Eigen::Vector3i k(x, y, z);
          if (((k.cast<double>().array() + 0.5) * e - poi.center_W.array()).matrix().norm() > poi.radius_m)
            continue;
          unknown += Lookup(k).w == 0;
        }
  }
  return unknown;
}

}  // namespace frontel::tsdf
