#include "frontel/tsdf/collision_map.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace frontel::tsdf {

std::unique_ptr<octomap::OcTree> BuildCollisionMap(const TsdfFusion& fusion, const CollisionMapParams& params,
                                                   CollisionMapStats* stats) {
  const double e = fusion.volume().voxel_m();
  const double c = params.cell_m;
  if (!(params.workspace_max_W.array() > params.workspace_min_W.array()).all())
    throw std::invalid_argument("BuildCollisionMap: empty workspace box");
  if (c < e) throw std::invalid_argument("BuildCollisionMap: cell smaller than a voxel");
  const Eigen::Vector3i cells =
      ((params.workspace_max_W - params.workspace_min_W) / c).array().ceil().cast<int>();
  const size_t total = static_cast<size_t>(cells.x()) * cells.y() * cells.z();
  // Per cell: voxels known empty, and whether one is occupied.
  std::vector<int32_t> empty(total, 0);
  std::vector<uint8_t> occupied(total, 0);
  auto cell_of = [&](const Eigen::Vector3i& k, size_t* index) {
    const Eigen::Vector3d p = (k.cast<double>().array() + 0.5) * e;
    const Eigen::Vector3d q = (p - params.workspace_min_W) / c;
    if ((q.array() < 0).any()) return false;
    const Eigen::Vector3i i = q.array().floor().cast<int>();
    if ((i.array() >= cells.array()).any()) return false;
    *index = (static_cast<size_t>(i.z()) * cells.y() + i.y()) * cells.x() + i.x();
    return true;
  };
  auto add = [&](const Eigen::Vector3i& k, const Voxel& v) {
    size_t index;
    if (v.w == 0 || !cell_of(k, &index)) return;
    if (v.v < 0) {
      occupied[index] = 1;
    } else {
      ++empty[index];
    }
  };
  // Everything known lives in exactly one of volume, Ω, point cloud.
  const TsdfVolume& volume = fusion.volume();
  const int n = volume.resolution();
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) add(volume.origin_k() + Eigen::Vector3i(x, y, z), volume.at(x, y, z));
  const Eigen::Vector3i lo = (params.workspace_min_W / e).array().floor().cast<int>();
  const Eigen::Vector3i hi = (params.workspace_max_W / e).array().ceil().cast<int>();
  fusion.omega().ForEachInBox(lo, hi, [&](const Eigen::Vector3i& k, uint16_t w) {
    add(k, Voxel{static_cast<int16_t>(kTsdfScale), w});
  });
  fusion.ForEachCloudVoxel(add);

  // Voxel centres per cell along an axis: those with (k + ½)e in [a, b).
  auto centres = [&](double a, double b) {
    return static_cast<int>(std::ceil(b / e - 0.5) - std::ceil(a / e - 0.5));
  };
  auto tree = std::make_unique<octomap::OcTree>(c);
  CollisionMapStats s;
  for (int iz = 0; iz < cells.z(); ++iz)
    for (int iy = 0; iy < cells.y(); ++iy)
      for (int ix = 0; ix < cells.x(); ++ix) {
        const Eigen::Vector3d a = params.workspace_min_W + Eigen::Vector3d(ix, iy, iz) * c;
        const Eigen::Vector3d b = a + Eigen::Vector3d::Constant(c);
        const int64_t voxels =
            static_cast<int64_t>(centres(a.x(), b.x())) * centres(a.y(), b.y()) * centres(a.z(), b.z());
        const size_t index = (static_cast<size_t>(iz) * cells.y() + iy) * cells.x() + ix;
        const bool free = !occupied[index] && empty[index] >= voxels;
        const Eigen::Vector3d m = (a + b) / 2;
        tree->updateNode(octomap::point3d(m.x(), m.y(), m.z()), !free, true);
        ++s.cells;
        (free ? s.free : s.occupied)++;
      }
  tree->updateInnerOccupancy();
  tree->prune();
  if (stats) *stats = s;
  return tree;
}

std::string SerializeCollisionMap(const octomap::OcTree& tree) {
  std::ostringstream out;
  if (!tree.writeBinaryConst(out)) throw std::runtime_error("SerializeCollisionMap: OctoMap write failed");
  return out.str();
}

}  // namespace frontel::tsdf
