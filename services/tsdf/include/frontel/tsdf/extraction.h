#pragma once
// Surfel and frontel extraction from the TSDF volume (paper eq. 1-5) and the
// local store of Σ (surfels) and Φ (frontels) that an extraction replaces
// region by region, so that repeated extraction never duplicates elements.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <unordered_map>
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

/// Σ and Φ, keyed by global voxel index, in buckets of kStoreBucket³ voxels so
/// a region is replaced without visiting the whole store.
class ElementStore {
 public:
  static constexpr int kStoreBucket = 32;

  /// Deletes every element in extraction.region, then adds the extraction's.
  void Replace(const Extraction& extraction);
  /// Adds frontels (eq. 6 after a POI clearing) without clearing a region.
  void Add(const std::vector<Element>& frontels) { Add(frontels_, frontels); }
  /// Deletes every element whose centre is within radius of centre_W.
  void EraseSphere(const Eigen::Vector3d& center_W, double radius_m, double voxel_m);

  size_t surfel_count() const { return Count(surfels_); }
  size_t frontel_count() const { return Count(frontels_); }
  std::vector<Element> Surfels() const { return Flatten(surfels_); }
  std::vector<Element> Frontels() const { return Flatten(frontels_); }

 private:
  friend struct internal::CheckpointAccess;
  using Buckets = std::unordered_map<uint64_t, std::vector<Element>>;
  static uint64_t BucketKey(const Eigen::Vector3i& bucket);
  static Eigen::Vector3i BucketOf(const Eigen::Vector3i& k);
  static void EraseBox(Buckets& buckets, const VoxelBox& box);
  static void Add(Buckets& buckets, const std::vector<Element>& elements);
  static size_t Count(const Buckets& buckets);
  static std::vector<Element> Flatten(const Buckets& buckets);

  Buckets surfels_;
  Buckets frontels_;
};

/// Zero crossings of the TSDF between 6-neighbours both observed (w > 0),
/// linearly interpolated: the fused surface as points, for comparisons.
std::vector<Eigen::Vector3d> ZeroCrossings_W(const TsdfVolume& volume);

}  // namespace frontel::tsdf
