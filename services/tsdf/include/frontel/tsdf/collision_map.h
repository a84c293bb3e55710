#pragma once
// COLLISION_MAP (DESIGN.md §2-3): an OctoMap tree of cell_m cells over the
// workspace where a cell is occupied when any voxel in it is occupied or
// unknown, free only when every voxel in it is known empty. Built from the
// volume, the TSDF point cloud and Ω.

#include <Eigen/Core>
#include <memory>
#include <string>

#include <octomap/OcTree.h>

#include "frontel/common/config.h"
#include "frontel/tsdf/fusion.h"

namespace frontel::tsdf {

struct CollisionMapParams {
  double cell_m = 0.05;  ///< OctoMap resolution
  Eigen::Vector3d workspace_min_W{-1.25, -1.25, -0.1};
  Eigen::Vector3d workspace_max_W{1.25, 1.25, 1.5};

  template <class V>
  void Visit(V& v) {
    v("cell_m", cell_m, "collision map cell edge, m", config::Positive<double>());
    v("workspace_min_W", workspace_min_W, "workspace box, lower corner in the world frame, m");
    v("workspace_max_W", workspace_max_W, "workspace box, upper corner in the world frame, m");
  }
};

struct CollisionMapStats {
  int64_t cells = 0, occupied = 0, free = 0;
};

/// Throws std::invalid_argument for an empty workspace or a cell smaller than a voxel.
std::unique_ptr<octomap::OcTree> BuildCollisionMap(const TsdfFusion& fusion, const CollisionMapParams& params,
                                                   CollisionMapStats* stats = nullptr);

/// The tree in OctoMap's binary format (what COLLISION_MAP carries).
std::string SerializeCollisionMap(const octomap::OcTree& tree);

}  // namespace frontel::tsdf
