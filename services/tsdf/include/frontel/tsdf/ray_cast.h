#pragma once
// The ray-casting baselines of Sec. IV-A. Per view, the volume is first
// shifted (simulated) to the view's predicted centre: the ray caster sees
// what TsdfFusion::ShiftTo(centre) would leave in the volume (the TSDF where
// the live volume overlaps, Ω and the TSDF point cloud elsewhere, unknown
// beyond), without moving the live volume. Every pixel ray is then traversed
// voxel by voxel (an exact grid walk, so no thin unknown layer is stepped
// over) until its first non-empty voxel:
//   RCP: the gain of eq. 14, Σ min((z/F)², π r²), r = √3 e, over the pixels
//        whose first non-empty voxel is unknown (the frontier), z its depth;
//   RCV: the number of unique unknown voxels so hit (per-block visited bits).
// Rays are clipped to the shifted volume's interior (the padding is never
// fused) and to the camera's [min_range_m, max_range_m]; a ray that leaves
// scores 0.
//
// Speed: blocks of kBlockEdge³ voxels carry their kind (TsdfVolume keeps it
// up to date on every write); a ray in known-empty space leaps over the cube
// of blocks around it that a chessboard distance transform over the block
// kinds proves empty, and stops at once in an all-unknown block. The TSDF
// value is not used as a step: it bounds the distance to a surface, not to
// unknown space, so stepping by it would skip frontiers.
//
// Roll sharing (RayCastParams::roll_sharing_rcp/_rcv, as the scorer's SRP does it):
// views with the same camera centre and optical axis (the rolls of one
// viewpoint) are cast once, from the first of them, through a wider image of
// focal max(fx, fy) whose pixel grid covers every roll's rotated rectangle
// (only the rays some roll reads are cast; at ray_stride k one ray per k x k
// pixels of that image). Each roll pixel then reads the ray of the big-image
// tile nearest its own centre: RCP sums that ray's γ per pixel; RCV counts
// the unique unknown voxels of the rays a roll reads, each voxel weighted as
// a tile of the roll pixels that read its ray. The first roll (and with fx =
// fy the rolls by multiples of 90 degrees) reads exactly its own rays; the
// others move each ray by up to half a pixel (a tile at stride k).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/config.h"
#include "frontel/common/geometry.h"
#include "frontel/common/scoring_view.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

/// RCV/RCP scoring (services.frontel-tsdf.ray_cast).
struct RayCastParams {
  /// One ray per ray_stride × ray_stride pixel tile, through the tile's centre;
  /// 1 casts every pixel. A tile's ray stands for its pixels: RCP counts its
  /// γ once per pixel; RCV counts each unique voxel it hits as
  /// clamp(p z² / (fx fy e²), 1, p) voxels for a tile of p pixels at depth z
  /// (the voxels the tile's footprint covers, at most one per pixel).
  /// Default 2: a quarter of the rays, so 2880 views at 560x540 take well
  /// under a minute on two cores (bench_tsdf records the time and the gain
  /// ratio against stride 1).
  int ray_stride = 2;
  /// Threads over views; 0: every core.
  int threads = 0;
  /// A SCORE_REQUEST whose image has more pixels (width x height) is
  /// rejected: the cast runs on the bus thread and its cost grows with the
  /// pixels of every view. Default 1920 x 1080.
  int64_t max_image_pixels = int64_t{1920} * 1080;
  /// Cast the rolls of one viewpoint once (see the file comment), for RCP
  /// and for RCV. Off by default: on the benchmark map (bench_scorer, 240
  /// views of 30 viewpoints, stride 1) RCP with roll sharing kept every view
  /// within 0.33% of per-roll casting, about 6.8x faster, but picked another
  /// best view (the top gains are within that); RCV's unique-voxel count
  /// moved up to 10% and its best view too. A kBoth cast shares only when
  /// both are on.
  bool roll_sharing_rcp = false;
  bool roll_sharing_rcv = false;

  template <class V>
  void Visit(V& v) {
    v("ray_stride", ray_stride,
      "one ray per stride x stride pixels (1: every pixel); gains scaled by the tile",
      config::InRange<int>(1, 16));
    v("threads", threads, "ray casting threads over views; 0 uses every core", config::InRange<int>(0, 256));
    v("max_image_pixels", max_image_pixels, "RCP/RCV requests with a larger width x height are rejected",
      config::InRange<int64_t>(1, int64_t{16384} * 16384));
    v("roll_sharing_rcp", roll_sharing_rcp,
      "RCP: cast the rolls of one viewpoint once, through an image covering every roll; each roll reads its pixels");
    v("roll_sharing_rcv", roll_sharing_rcv, "RCV: the same (its unique-voxel count moves more: off by default)");
  }
  /// Throws std::invalid_argument naming the first bad field.
  void Validate() const;
};

/// Which gains a cast computes: RCP alone skips RCV's unique-voxel bookkeeping.
enum class RayCastMeasure { kBoth, kRcp, kRcv };

struct RayCastScore {
  double rcp_gain_m2 = 0;      ///< eq. 14 on the ray-cast image
  double rcv_gain_voxels = 0;  ///< RCV gain: unique unknown voxels (estimated from the tiles when stride > 1)
  int64_t rcv_unknown_voxels = 0;  ///< unique unknown voxels the cast rays hit
  int64_t frontier_pixels = 0;     ///< pixels whose ray meets unknown first (a ray counts its tile)
  /// Cost: rays cast, voxels walked one by one, leaps over known-empty
  /// blocks. With roll sharing a viewpoint's cast is counted on its first
  /// view and the other rolls count 0, so sums over views stay the cost.
  int64_t rays = 0;
  int64_t voxel_steps = 0;
  int64_t leaps = 0;
};

/// The volume as the ray caster sees it: per block its kind, its voxels
/// (borrowed from the live volume, or built from Ω and the point cloud) and
/// how far known-empty space extends around it. Borrows from the volume or
/// fusion it was built from: valid until that changes.
class RayCastVolume {
 public:
  /// A mixed block for the walk: one bit per voxel (x-fastest) for known
  /// empty and for unknown; two cache lines where the voxels take sixteen.
  struct alignas(64) MixedBits {
    uint64_t empty[kBlockEdge * kBlockEdge * kBlockEdge / 64];
    uint64_t unknown[kBlockEdge * kBlockEdge * kBlockEdge / 64];
  };

  /// The live volume as it is (no shift).
  explicit RayCastVolume(const TsdfVolume& volume);
  /// The volume TsdfFusion::ShiftTo(center_W) would leave: same resolution
  /// and voxel, origin fusion.OriginFor(center_W). Throws
  /// std::invalid_argument for a non-finite centre.
  RayCastVolume(const TsdfFusion& fusion, const Eigen::Vector3d& center_W);

  int resolution() const { return n_; }
  double voxel_m() const { return e_; }
  const Eigen::Vector3i& origin_k() const { return origin_k_; }
  /// Local voxel (x, y, z) (each in [0, n)); Ω's empty voxels read {v_max, w}.
  Voxel At(int x, int y, int z) const;
  BlockKind block_kind(int bx, int by, int bz) const {
    return static_cast<BlockKind>(kind_[Block(bx, by, bz)]);
  }
  /// Blocks built from Ω and the point cloud (outside the live volume, not uniform).
  int64_t built_blocks() const { return static_cast<int64_t>(pool_.size() / TsdfVolume::kBlockVoxels); }

 private:
  friend class RayCaster;
  size_t Block(int bx, int by, int bz) const { return (static_cast<size_t>(bz) * nb_ + by) * nb_ + bx; }
  void Init(const TsdfVolume& live, const Eigen::Vector3i& origin_k);
  /// The leap distances and the mixed blocks' bits, once kind_ and data_ are set.
  void Finish();

  int n_ = 0, nb_ = 0;
  double e_ = 0;
  int threads_ = 1;
  Eigen::Vector3i origin_k_;
  std::vector<uint8_t> kind_;  // BlockKind
  std::vector<uint8_t> leap_;  // chessboard distance (blocks) to the nearest non-empty block; 0: not empty
  std::vector<const Voxel*> data_;   // the block's voxels, or null (all unknown, or Ω-uniform empty)
  std::vector<uint16_t> uniform_w_;  // weight of a data-less empty block
  std::vector<Voxel> pool_;          // blocks built from Ω and the point cloud
  std::vector<int32_t> slot_;        // index into mixed_ of a mixed block, else -1
  std::vector<MixedBits> mixed_;
};

class RayCaster {
 public:
  /// skip_empty_blocks: leap over known-empty blocks (the result is the same
  /// up to rounding at block faces; false is the brute-force walk of the
  /// tests). Throws std::invalid_argument for bad params.
  explicit RayCaster(const RayCastVolume& volume, const RayCastParams& params = {},
                     bool skip_empty_blocks = true);
  /// Scores one view X_WC on the calling thread (no roll sharing). Throws
  /// std::invalid_argument for a bad camera or pose.
  RayCastScore Score(const PinholeCamera& camera, const Isometry3& X_WC,
                     RayCastMeasure measure = RayCastMeasure::kBoth) const;
  /// Scores every view, params.threads viewpoints (roll groups, with roll
  /// sharing for the measure) or views at a time; the result of each view does
  /// not depend on the thread count or on the order of the views. With
  /// kRcp only the RCP fields (and the costs) are filled, with kRcv only RCV's.
  std::vector<RayCastScore> ScoreViews(const PinholeCamera& camera, const std::vector<Isometry3>& X_WC,
                                       RayCastMeasure measure = RayCastMeasure::kBoth) const;

  /// Indices of the views grouped by equal camera centre and optical axis
  /// (within 1e-6 m / 1e-6 rad), groups in order of their first view,
  /// indices ascending: the rolls roll sharing casts once.
  static std::vector<std::vector<size_t>> GroupRolls(const std::vector<Isometry3>& X_WC);

  struct RollTables;  ///< a roll group's wide image and per-roll lookups (internal)

 private:
  class Visited;
  struct Shared;
  RayCastScore ScoreOne(const PinholeCamera& camera, const Isometry3& X_WC, Visited& visited,
                        RayCastMeasure measure) const;
  /// The views `group` of X_WC (rolls of one viewpoint) cast once; scores into `scores`.
  void ScoreGroup(const PinholeCamera& camera, const std::vector<Isometry3>& X_WC, const std::vector<size_t>& group,
                  const RollTables& tables, Visited& visited, Shared& shared, RayCastMeasure measure,
                  std::vector<RayCastScore>* scores) const;

  const RayCastVolume& volume_;
  RayCastParams params_;
  int threads_;
  bool skip_empty_blocks_;
};

/// Phase timings of ScoreViews (the paper's Table II rows).
struct RayCastTimings {
  double shift_s = 0;    ///< building the shifted volumes
  double raycast_s = 0;  ///< casting and scoring the rays
  int volumes = 0;       ///< distinct shifted volumes (one per distinct snapped centre)
};

/// Scores each view on the volume shifted to its centre: the views are
/// grouped by the origin their centre snaps to, one RayCastVolume is built
/// per group (the 960 views of a POI share one) and dropped before the next.
/// Results are in the order of `views`. A view's volume_size_m is not read:
/// the volume is this fusion's (the service checks a request's size against
/// it). Throws std::invalid_argument for a bad camera, pose or centre.
/// measure: as RayCaster::ScoreViews.
std::vector<RayCastScore> ScoreViews(const TsdfFusion& fusion, const PinholeCamera& camera,
                                     const std::vector<ScoringView>& views, const RayCastParams& params,
                                     RayCastTimings* timings = nullptr,
                                     RayCastMeasure measure = RayCastMeasure::kBoth);

}  // namespace frontel::tsdf
