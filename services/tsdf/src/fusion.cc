#include "frontel/tsdf/fusion.h"

#include "parallel.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "frontel/common/voxel_key.h"
#include "frontel/tsdf/map_delta.h"

namespace frontel::tsdf {
namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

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
  constexpr double kKeyVoxels = kVoxelKeyHalfRange;  // Key(): 21 bits per axis, offset by 2^20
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

uint64_t TsdfFusion::Key(const Eigen::Vector3i& k) { return PackVoxelKey(k); }

Eigen::Vector3i TsdfFusion::KeyToIndex(uint64_t key) { return UnpackVoxelKey(key); }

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

  // Out: what leaves the volume goes to the point cloud or to Ω, block by
  // block; a block of one weight goes to Ω in a single call. Threads scan
  // z slabs of blocks into their own lists; the shared maps take them after.
  const int nb = volume_.blocks_per_edge();
  struct Leaving {
    std::vector<std::pair<uint64_t, Voxel>> cloud;
    std::vector<std::pair<Eigen::Vector3i, std::array<uint16_t, EmptyOctree::kBrickVoxels>>> bricks;
  };
  std::vector<Leaving> leaving(static_cast<size_t>(volume_.threads()));
  internal::ParallelFor(nb, 1, volume_.threads(), [&](int64_t z0, int64_t z1, int worker) {
    Leaving& out = leaving[worker];
    for (int bz = static_cast<int>(z0); bz < z1; ++bz)
      for (int by = 0; by < nb; ++by)
        for (int bx = 0; bx < nb; ++bx) {
          const Eigen::Vector3i b0 = Eigen::Vector3i(bx, by, bz) * kBlockEdge;
          const Eigen::Vector3i k0 = old_origin + b0, k1 = k0 + Eigen::Vector3i::Constant(kBlockEdge - 1);
          if (InBox(k0, new_origin, n) && InBox(k1, new_origin, n)) continue;  // stays
          if (!volume_.BlockTouched(bx, by, bz)) continue;                     // all unknown
          // Origins are multiples of kBlockEdge, so a block is wholly in or out.
          std::array<uint16_t, EmptyOctree::kBrickVoxels> weights{};
          const Voxel* block = volume_.block_data(bx, by, bz);
          for (int i = 0; i < TsdfVolume::kBlockVoxels; ++i) {
            const Voxel& voxel = block[i];  // x-fastest, as Ω's bricks
            if (voxel.w == 0) continue;
            if (voxel.v < kEmptyV) {
              out.cloud.emplace_back(Key(k0 + Eigen::Vector3i(i & 7, (i >> 3) & 7, i >> 6)), voxel);
            } else {
              weights[i] = voxel.w;
            }
          }
          out.bricks.emplace_back(k0, weights);
        }
  });
  for (const Leaving& out : leaving) {
    for (const auto& [key, voxel] : out.cloud) cloud_[key] = voxel;
    for (const auto& [k0, weights] : out.bricks) omega_.SetBrick(k0, weights);
  }
  volume_.Move(new_origin);
  // In: the new region from the point cloud and Ω, which give it up.
  const Eigen::Vector3i new_hi = new_origin + Eigen::Vector3i::Constant(n - 1);
  omega_.ForEachInBox(new_origin, new_hi, [&](const Eigen::Vector3i& k, uint16_t w) {
    const Eigen::Vector3i local = k - new_origin;
    volume_.Store(local.x(), local.y(), local.z(), Voxel{kEmptyV, w});
  });
  omega_.ClearBox(new_origin, new_hi);
  for (auto it = cloud_.begin(); it != cloud_.end();) {
    const Eigen::Vector3i k = KeyToIndex(it->first);
    if (InBox(k, new_origin, n)) {
      const Eigen::Vector3i local = k - new_origin;
      volume_.Store(local.x(), local.y(), local.z(), it->second);
      it = cloud_.erase(it);
    } else {
      ++it;
    }
  }
  volume_.UpdateBlockKinds();
  const auto t2 = Clock::now();
  ++stats_.shifts;
  stats_.last_extraction_ms = Ms(t0, t1);
  stats_.last_shift_ms = Ms(t1, t2);
  return deltas;
}

ElementDelta TsdfFusion::Observe() {
  ElementDelta delta = BoxDelta(Extract(volume_));
  Apply({&delta, 1});
  return delta;
}

void TsdfFusion::Apply(std::span<const ElementDelta> deltas) {
  if (deltas.empty()) return;
  store_.Apply(ToMapDelta(deltas, volume_.voxel_m()));
}

Voxel TsdfFusion::Lookup(const Eigen::Vector3i& k) const {
  if (InBox(k, volume_.origin_k(), volume_.resolution())) {
    const Eigen::Vector3i local = k - volume_.origin_k();
    return volume_.at(local.x(), local.y(), local.z());
  }
  if (auto it = cloud_.find(Key(k)); it != cloud_.end()) return it->second;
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
          cloud_.erase(Key(k));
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
