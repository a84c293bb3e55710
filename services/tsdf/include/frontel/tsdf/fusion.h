#pragma once
// KinFu Large Scale around the TSDF volume (paper Sec. III-A, III-B): the
// volume follows the sensor by shifting; what leaves it is kept (non-empty
// voxels in the TSDF point cloud, empty voxels' weights in the octree Ω) and
// comes back when the volume returns. Σ/Φ are extracted from the old volume
// before each shift and from the current one on Observe(); each extraction
// replaces what the store (common's map::ElementMap, the one copy of Σ/Φ in
// frontel-tsdf) held in its region, applied as the map server applies the
// same delta. POI initialisation clears spheres consistently in the volume,
// Ω and Σ/Φ. No LCM in here.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "frontel/common/poi.h"
#include "frontel/map_model/element_map.h"
#include "frontel/tsdf/empty_octree.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/point_cloud.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

/// A change to Σ/Φ, as MAP_DELTA carries it: clear a box or a sphere, then add.
struct ElementDelta {
  enum class Kind { kBox, kSphere } kind = Kind::kBox;
  VoxelBox box;                       ///< kBox: the region replaced
  Eigen::Vector3d center_W{0, 0, 0};  ///< kSphere
  double radius_m = 0;                ///< kSphere
  std::vector<Element> surfels;
  std::vector<Element> frontels;
};

struct FusionStats {
  int shifts = 0;
  double last_shift_ms = 0;       ///< moving voxels out/in (excluding extraction)
  double last_extraction_ms = 0;  ///< extraction before the last shift
  /// The same two as CPU time of the process (all its threads), ms: on a
  /// shared machine the wall time depends on the others' load.
  double last_shift_cpu_ms = 0;
  double last_extraction_cpu_ms = 0;
  /// last_shift_ms in parts (wall): what leaves into the point cloud and Ω,
  /// the volume's move, what enters from Ω and the point cloud (and the
  /// blocks' kinds).
  double last_shift_out_ms = 0, last_shift_move_ms = 0, last_shift_in_ms = 0;
  /// Every shift so far: wall and CPU ms, extraction included.
  double total_shift_ms = 0, total_shift_cpu_ms = 0;
  /// Extractions the store took grouped by block over the threads (the
  /// rest through ToMapDelta and ElementMap::Apply: the same result).
  int64_t store_updates_grouped = 0;
  int64_t store_updates_plain = 0;
};

class TsdfFusion {
 public:
  /// The volume starts centred on initial_center_W (snapped to the grid);
  /// Σ/Φ are held in blocks of element_block_m (the edge MAP_DELTA's edits
  /// name: TsdfParams::delta_block_size_m).
  TsdfFusion(const VolumeParams& params, const Eigen::Vector3d& initial_center_W,
             double element_block_m = kDefaultElementBlockM);

  /// Shifts first when the point E/2 ahead of the sensor is farther than E/3
  /// from the volume centre (KinFu LS), then integrates. Deltas of the
  /// extraction before a shift are appended to `deltas`.
  IntegrationStats Integrate(const cv::Mat& depth_m, const PinholeCamera& camera, const Isometry3& X_WC,
                             std::vector<ElementDelta>* deltas = nullptr);
  /// Re-centres the volume on target_W: extracts Σ/Φ from the part of the
  /// old volume's interior that the new interior does not hold (one box
  /// delta per piece, at most one per axis; also applied to the store),
  /// streams out what leaves, streams in what Ω and the point cloud hold
  /// for the new region. The rest of the old interior is extracted by the
  /// next Observe(), which replaces the new interior: after it, Σ/Φ are
  /// what extracting the whole old volume now would have left.
  std::vector<ElementDelta> ShiftTo(const Eigen::Vector3d& target_W);
  /// Extracts Σ/Φ of the current volume (OBSERVE), applied to the store.
  ElementDelta Observe();
  /// POI_INIT: w = 0 inside the spheres in the volume; Σ/Φ deleted in the
  /// spheres (inside the volume the next Observe() re-extracts them); outside
  /// the volume frontels made by eq. 6 from Ω (normals away from the POI) and
  /// the spheres made unknown in Ω and the point cloud. One kSphere delta per POI.
  std::vector<ElementDelta> InitPois(const std::vector<Poi>& pois);
  /// Unknown voxels inside the POIs: in the volume, and outside it every
  /// voxel not in Ω or the point cloud (the paper's Fig. 7 count).
  int64_t UnknownInPois(const std::vector<Poi>& pois) const;

  const TsdfVolume& volume() const { return volume_; }
  /// Σ/Φ: what every extraction and POI clearing so far left.
  const map::ElementMap& store() const { return store_; }
  /// The same, for the service's change tracker (it turns the journal on).
  map::ElementMap& mutable_store() { return store_; }
  const EmptyOctree& omega() const { return omega_; }
  size_t cloud_size() const { return cloud_.size(); }
  const TsdfPointCloud& cloud() const { return cloud_; }
  const FusionStats& stats() const { return stats_; }
  /// Bumped whenever Ω or the TSDF point cloud may have changed (a shift, a
  /// POI_INIT): checkpoints rescan them only then.
  int64_t outside_revision() const { return outside_revision_; }
  /// Calls fn(k, voxel) for every voxel of the TSDF point cloud.
  template <class Fn>
  void ForEachCloudVoxel(Fn&& fn) const {
    cloud_.ForEachVoxel(fn);
  }
  /// The voxel at global index k wherever it is kept (volume, cloud, Ω).
  Voxel Lookup(const Eigen::Vector3i& k) const;
  /// The grid ShiftTo places the volume on (VolumeParams::Grid(), common's
  /// VolumeGrid): what TSDF_STATUS announces, so a predictor of what the
  /// volume will hold (the executive's SRP volume) takes the same centre.
  VolumeGrid grid() const { return volume_.params().Grid(); }
  /// Local voxel 0 of a volume centred on center_W, as ShiftTo places it
  /// (a multiple of kBlockEdge on each axis): grid().OriginFor(center_W).
  Eigen::Vector3i OriginFor(const Eigen::Vector3d& center_W) const;

  /// The largest |x|, |y|, |z| (m) of a position the fusion accepts (volume
  /// centres, camera poses, POI centres): 1000 m, or less where the voxel is
  /// so small that half the voxel-key range (±2^20 voxels, PackVoxelKey) minus the
  /// volume is less. Beyond it voxel indices would wrap (about ±3 km at 2.9 mm).
  static double MaxAbsCoordinateM(const VolumeParams& params);
  /// Throws std::invalid_argument "<what> [x y z] ..." when p_W is not
  /// finite or beyond MaxAbsCoordinateM.
  static void CheckPosition(const VolumeParams& params, const Eigen::Vector3d& p_W, const std::string& what);

 private:
  friend struct internal::CheckpointAccess;

  TsdfVolume volume_;
  EmptyOctree omega_;
  TsdfPointCloud cloud_;  // the TSDF point cloud: w > 0, v < v_max
  /// Applies deltas to store_ as one MapDelta (ToMapDelta) would.
  void Apply(std::span<const ElementDelta> deltas);
  /// The same over the threads, grouped by map block here; false (nothing
  /// applied) where it cannot (fusion.cc says when).
  bool ApplyGrouped(std::span<const ElementDelta> deltas);

  map::ElementMap store_;
  FusionStats stats_;
  int64_t outside_revision_ = 0;
};

}  // namespace frontel::tsdf
