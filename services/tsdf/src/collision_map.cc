#include "frontel/tsdf/collision_map.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace frontel::tsdf {

namespace {

// The cells along one axis, and which cell the voxel of global index k falls
// in: the one holding its centre (k + ½)e, -1 outside the workspace.
struct AxisCells {
  double min_m, voxel_m, cell_m;
  int cells;
  int Of(int k) const {
    const double q = ((static_cast<double>(k) + 0.5) * voxel_m - min_m) / cell_m;
    if (q < 0) return -1;
    const int i = static_cast<int>(std::floor(q));
    return i < cells ? i : -1;
  }
};

}  // namespace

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
  const AxisCells axis[3] = {{params.workspace_min_W.x(), e, c, cells.x()},
                             {params.workspace_min_W.y(), e, c, cells.y()},
                             {params.workspace_min_W.z(), e, c, cells.z()}};
  // Per cell: voxels known empty, and whether one is occupied. A voxel
  // counts in the cell holding its centre; cell indices are summed per axis
  // (x + X y + X Y z), -1 on an axis leaves the workspace.
  std::vector<int64_t> empty(total, 0);
  std::vector<uint8_t> occupied(total, 0);
  const int64_t stride[3] = {1, cells.x(), static_cast<int64_t>(cells.x()) * cells.y()};
  auto offset = [&](int a, int k) -> int64_t {
    const int i = axis[a].Of(k);
    return i < 0 ? -1 : i * stride[a];
  };
  // An observed voxel (w > 0) in cell `index`.
  auto count = [&](size_t index, const Voxel& v) {
    if (v.v < 0) {
      occupied[index] = 1;
    } else {
      ++empty[index];
    }
  };
  auto add = [&](const Eigen::Vector3i& k, const Voxel& v) {
    if (v.w == 0) return;
    const int64_t ox = offset(0, k.x()), oy = offset(1, k.y()), oz = offset(2, k.z());
    if (ox < 0 || oy < 0 || oz < 0) return;
    count(static_cast<size_t>(ox + oy + oz), v);
  };
  // Everything known lives in exactly one of volume, Ω, point cloud.
  // The volume: its touched blocks (the others hold no observed voxel), each
  // axis's cell offsets looked up per local index.
  const TsdfVolume& volume = fusion.volume();
  const int n = volume.resolution(), nb = volume.blocks_per_edge();
  std::vector<int64_t> local[3];
  for (int a = 0; a < 3; ++a) {
    local[a].resize(static_cast<size_t>(n));
    for (int x = 0; x < n; ++x) local[a][static_cast<size_t>(x)] = offset(a, volume.origin_k()[a] + x);
  }
  constexpr int kEdge = kBlockEdge;
  for (int bz = 0; bz < nb; ++bz)
    for (int by = 0; by < nb; ++by)
      for (int bx = 0; bx < nb; ++bx) {
        if (!volume.BlockTouched(bx, by, bz)) continue;
        const Voxel* voxels = volume.block_data(bx, by, bz);
        for (int z = 0; z < kEdge; ++z) {
          const int64_t oz = local[2][static_cast<size_t>(bz * kEdge + z)];
          if (oz < 0) continue;
          for (int y = 0; y < kEdge; ++y) {
            const int64_t oy = local[1][static_cast<size_t>(by * kEdge + y)];
            if (oy < 0) continue;
            const Voxel* row = voxels + (z * kEdge + y) * kEdge;
            for (int x = 0; x < kEdge; ++x) {
              const Voxel& v = row[x];
              const int64_t ox = local[0][static_cast<size_t>(bx * kEdge + x)];
              if (v.w == 0 || ox < 0) continue;
              count(static_cast<size_t>(ox + oy + oz), v);
            }
          }
        }
      }
  // Ω (all empty): leaves, not voxels. A uniform leaf adds, to each cell,
  // the product of the voxels it puts there along each axis; a brick goes
  // voxel by voxel. Both only inside the workspace's voxel box.
  const Eigen::Vector3i lo = (params.workspace_min_W / e).array().floor().cast<int>();
  const Eigen::Vector3i hi = (params.workspace_max_W / e).array().ceil().cast<int>();
  std::vector<std::pair<int64_t, int64_t>> runs[3];  // per axis: (cell offset, voxels)
  fusion.omega().ForEachLeafInBox(lo, hi, [&](const Eigen::Vector3i& o, int edge, uint16_t w, const uint16_t* brick) {
    if (brick != nullptr) {
      constexpr int kB = EmptyOctree::kBrickEdge;
      int64_t off[3][kB];  // per axis, -1 outside the box or the workspace
      for (int a = 0; a < 3; ++a)
        for (int i = 0; i < kB; ++i) {
          const int k = o[a] + i;
          off[a][i] = k < lo[a] || k > hi[a] ? -1 : offset(a, k);
        }
      for (int z = 0; z < kB; ++z) {
        if (off[2][z] < 0) continue;
        for (int y = 0; y < kB; ++y) {
          if (off[1][y] < 0) continue;
          const uint16_t* row = brick + (z * kB + y) * kB;
          for (int x = 0; x < kB; ++x)
            if (row[x] != 0 && off[0][x] >= 0) ++empty[static_cast<size_t>(off[0][x] + off[1][y] + off[2][z])];
        }
      }
      return;
    }
    if (w == 0) return;
    for (int a = 0; a < 3; ++a) {
      runs[a].clear();
      const int k0 = std::max(o[a], lo[a]), k1 = std::min(o[a] + edge - 1, hi[a]);
      for (int k = k0; k <= k1; ++k) {
        const int64_t off = offset(a, k);
        if (off < 0) continue;
        if (!runs[a].empty() && runs[a].back().first == off) {
          ++runs[a].back().second;
        } else {
          runs[a].emplace_back(off, 1);
        }
      }
      if (runs[a].empty()) return;
    }
    for (const auto& [oz, nz] : runs[2])
      for (const auto& [oy, ny] : runs[1])
        for (const auto& [ox, nx] : runs[0]) empty[static_cast<size_t>(ox + oy + oz)] += nx * ny * nz;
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
