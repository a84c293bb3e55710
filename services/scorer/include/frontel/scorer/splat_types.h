#pragma once
// What the view scorer renders: surfels (Σ) and frontels (Φ) as disks, and
// the candidate views with their predicted TSDF volume (paper Sec. III-C).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

#include "frontel/common/scoring_view.h"

namespace frontel::scorer {

/// One surfel or frontel: a disk in the world frame.
struct Disk {
  Eigen::Vector3f p_W = Eigen::Vector3f::Zero();   ///< centre, m
  Eigen::Vector3f n_W = Eigen::Vector3f::UnitZ();  ///< unit normal
  float radius_m = 0.0f;
  bool frontel = false;  ///< false: surfel
};

/// The disks of one map block with a sphere holding all of them (each disk
/// whole, its radius included), so a view can skip blocks it cannot see.
struct DiskBlock {
  std::array<int32_t, 3> key{};  ///< index of the block (or culling cell) at its size
  Eigen::Vector3f center_W = Eigen::Vector3f::Zero();
  float radius_m = 0.0f;  ///< bounding sphere radius, m
  std::vector<Disk> disks;
  float max_disk_radius_m = 0.0f;  ///< largest disk radius, m
  /// Level of detail (BuildLevelOfDetail; empty: none): the disks merged,
  /// drawn instead of `disks` only where ScoreOptions::lod_distance_m asks.
  std::vector<Disk> lod_disks;
  float lod_radius_m = 0.0f;           ///< sphere about center_W holding every merged disk whole, m
  float lod_max_disk_radius_m = 0.0f;  ///< largest merged disk radius, m
};

/// Fills a block's bounding sphere (centre of the disks' bounding box) and
/// largest disk radius from its disks.
void ComputeBounds(DiskBlock* block);

/// A candidate view (common's, what SCORE_REQUEST carries per view).
using View = ScoringView;

/// The rendered virtual sensor image o_ij of eq. 7: +z for a surfel, -z for
/// a frontel, 0 for nothing, out of range or outside the volume; radius of
/// the frontel seen at each frontel pixel (for the gain of eq. 15).
struct ViewImage {
  int width = 0, height = 0;
  std::vector<float> o;          ///< row-major, metres
  std::vector<float> frontel_r;  ///< radius of the frontel at pixels with o < 0
};

}  // namespace frontel::scorer
