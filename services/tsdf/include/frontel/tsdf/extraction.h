#pragma once
// Surfel and frontel extraction from the TSDF volume (paper eq. 1-5). What
// the extractions leave, Σ (surfels) and Φ (frontels), is held once, in
// common's element map (frontel/map_model/element_map.h, TsdfFusion::store()):
// each extraction replaces its region there (map_delta.h), so that repeated
// extraction never duplicates elements.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <vector>

#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {

/// A surfel or frontel: a disk at a voxel centre with radius √3·e (Sec. III-A).
struct Element {
  Eigen::Vector3i k;    ///< global voxel index; p_W = (k + ½)e
  Eigen::Vector3f n_W;  ///< unit normal (surfels: outward TSDF gradient, eq. 3;
                        ///< frontels: from unknown towards known, eq. 5)
};

/// Disk radius of every element for voxel edge e: √3·e.
inline double ElementRadius(double voxel_m) { return std::sqrt(3.0) * voxel_m; }

/// Edge of the blocks Σ/Φ are held in (TsdfParams::delta_block_size_m, the
/// map's block_size_m) unless a TsdfFusion is given another, m.
inline constexpr double kDefaultElementBlockM = 0.25;

/// Global voxel box [lo, hi] (inclusive) that an extraction covers.
struct VoxelBox {
  Eigen::Vector3i lo, hi;
  bool Contains(const Eigen::Vector3i& k) const {
    return (k.array() >= lo.array()).all() && (k.array() <= hi.array()).all();
  }
};

struct Extraction {
  VoxelBox region;  ///< what this extraction replaces in Σ/Φ
  std::vector<Element> surfels;
  std::vector<Element> frontels;
};

/// Surfels (eq. 1) and frontels (eq. 2) of every voxel of the volume but the
/// padding layer (its neighbours lie outside the volume). The region is the
/// volume's interior. Multithreaded; the order is deterministic.
Extraction Extract(const TsdfVolume& volume);
/// The same for the voxels of a global box only (clipped to the interior;
/// the region is the clipped box). Equal to Extract's elements inside it:
/// neighbours outside the box are read as they are.
Extraction ExtractBox(const TsdfVolume& volume, const VoxelBox& box);

/// The interior box of a volume (all voxels but the padding), global indices.
VoxelBox InteriorBox(const TsdfVolume& volume);

/// Zero crossings of the TSDF between 6-neighbours both observed (w > 0),
/// linearly interpolated: the fused surface as points, for comparisons.
std::vector<Eigen::Vector3d> ZeroCrossings_W(const TsdfVolume& volume);

}  // namespace frontel::tsdf
