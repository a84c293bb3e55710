// Ω against a brute-force map of voxels under random edits, and the
// collision map built from a fused scene.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <tuple>
#include <vector>

#include "frontel/tsdf/collision_map.h"
#include "frontel/tsdf/empty_octree.h"
#include "tsdf_test_scenes.h"

namespace frontel::tsdf {
namespace {

using Oracle = std::map<std::tuple<int, int, int>, uint16_t>;

TEST(EmptyOctree, MatchesABruteForceMapUnderRandomEdits) {
  EmptyOctree tree(8);  // [-128, 128)
  Oracle oracle;
  std::mt19937 random(42);
  std::uniform_int_distribution<int> coord(-40, 40), size(0, 12), weight(0, 3), op(0, 3);
  auto set = [&](int x, int y, int z, uint16_t w) {
    if (w) {
      oracle[{x, y, z}] = w;
    } else {
      oracle.erase({x, y, z});
    }
  };
  for (int step = 0; step < 400; ++step) {
    const Eigen::Vector3i lo(coord(random), coord(random), coord(random));
    const uint16_t w = static_cast<uint16_t>(weight(random));
    switch (op(random)) {
      case 0:
        tree.Set(lo, w);
        set(lo.x(), lo.y(), lo.z(), w);
        break;
      case 1:
      case 2: {
        const Eigen::Vector3i hi = lo + Eigen::Vector3i(size(random), size(random), size(random));
        tree.FillBox(lo, hi, w);
        for (int z = lo.z(); z <= hi.z(); ++z)
          for (int y = lo.y(); y <= hi.y(); ++y)
            for (int x = lo.x(); x <= hi.x(); ++x) set(x, y, z, w);
        break;
      }
      default: {
        const Eigen::Vector3i b = (lo.array() / 8 * 8).matrix();
        // Every other brick handed over whole (the shift's way), and some
        // of those of one weight (they become a uniform leaf).
        const bool handed_over = (step & 1) != 0, uniform = step % 6 == 1;
        auto bricks = std::make_unique<EmptyOctree::Brick>();
        for (int i = 0; i < EmptyOctree::kBrickVoxels; ++i) {
          (*bricks)[i] = uniform ? w : static_cast<uint16_t>(weight(random));
          set(b.x() + (i & 7), b.y() + ((i >> 3) & 7), b.z() + (i >> 6), (*bricks)[i]);
        }
        if (handed_over) {
          tree.SetBrick(b, std::move(bricks));
        } else {
          tree.SetBrick(b, *bricks);
        }
      }
    }
  }
  EXPECT_EQ(tree.KnownVoxels(), static_cast<int64_t>(oracle.size()));
  Oracle visited;
  tree.ForEachInBox(Eigen::Vector3i::Constant(-60), Eigen::Vector3i::Constant(60),
                    [&](const Eigen::Vector3i& k, uint16_t w) {
                      visited[{k.x(), k.y(), k.z()}] = w;
                    });
  EXPECT_EQ(visited, oracle);
  for (const auto& [k, w] : oracle) ASSERT_EQ(tree.Get({std::get<0>(k), std::get<1>(k), std::get<2>(k)}), w);
  EXPECT_THROW(tree.SetBrick({1, 0, 0}, EmptyOctree::Brick{}), std::out_of_range);
  EXPECT_THROW(tree.SetBrick({1, 0, 0}, std::make_unique<EmptyOctree::Brick>()), std::out_of_range);
  EXPECT_THROW(tree.SetBrick({0, 0, 0}, std::unique_ptr<EmptyOctree::Brick>()), std::invalid_argument);
  EXPECT_THROW(tree.Set({500, 0, 0}, 1), std::out_of_range);
  tree.ClearBox(Eigen::Vector3i::Constant(-200), Eigen::Vector3i::Constant(200));
  EXPECT_TRUE(tree.empty());
}

// 64³ voxels of 1 cm about (0, 0, 0.3): [-0.32, 0.32]² x [0, 0.64], a wall at
// z = 0.5 fused from a camera at the origin.
TsdfFusion WallSeenFromTheOrigin() {
  VolumeParams params;
  params.resolution = 64;
  params.voxel_m = 0.01;
  params.truncation_m = 0.04;
  TsdfFusion fusion(params, Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = test::SmallCamera();
  const Isometry3 X_WC = test::CameraAt({0, 0, 0});
  fusion.Integrate(test::PlaneDepth(camera, X_WC, Eigen::Vector3d::UnitZ(), 0.5), camera, X_WC);
  return fusion;
}

TEST(CollisionMap, ObservedEmptyIsFreeAndTheRestIsAnObstacle) {
  // Volume [-0.32, 0.32]² x [0, 0.64]; a wall at z = 0.5 seen from the origin.
  TsdfFusion fusion = WallSeenFromTheOrigin();
  CollisionMapParams map_params;
  map_params.cell_m = 0.05;
  map_params.workspace_min_W = Eigen::Vector3d(-0.2, -0.15, 0.0);
  map_params.workspace_max_W = Eigen::Vector3d(0.2, 0.15, 0.6);
  ASSERT_EQ(fusion.stats().shifts, 0);
  CollisionMapStats stats;
  const auto tree = BuildCollisionMap(fusion, map_params, &stats);
  EXPECT_EQ(stats.cells, 8 * 6 * 12);
  auto occupied = [&](double x, double y, double z) {
    const octomap::OcTreeNode* node = tree->search(x, y, z);
    EXPECT_NE(node, nullptr);
    return node && tree->isNodeOccupied(node);
  };
  // In the frustum before the wall: free; the wall and beyond: obstacles.
  EXPECT_FALSE(occupied(0.025, 0.025, 0.225));
  EXPECT_FALSE(occupied(-0.075, 0.025, 0.425));
  EXPECT_TRUE(occupied(0.025, 0.025, 0.525));  // holds the wall
  EXPECT_TRUE(occupied(0.025, 0.025, 0.575));  // behind it: unknown
  EXPECT_GT(stats.free, stats.cells / 3);
  EXPECT_GT(stats.occupied, 0);
  EXPECT_FALSE(SerializeCollisionMap(*tree).empty());
}

// The collision map's cells as the plain definition counts them: every
// known voxel of volume, Ω and cloud, one at a time, in the cell holding its
// centre; a cell is free when no voxel in it is occupied and every one is
// known empty.
std::vector<bool> FreeCellsVoxelByVoxel(const TsdfFusion& fusion, const CollisionMapParams& params) {
  const double e = fusion.volume().voxel_m(), c = params.cell_m;
  const Eigen::Vector3i cells = ((params.workspace_max_W - params.workspace_min_W) / c).array().ceil().cast<int>();
  const size_t total = static_cast<size_t>(cells.x()) * cells.y() * cells.z();
  std::vector<int64_t> empty(total, 0);
  std::vector<bool> occupied(total, false);
  auto add = [&](const Eigen::Vector3i& k, const Voxel& v) {
    if (v.w == 0) return;
    const Eigen::Vector3d q = (((k.cast<double>().array() + 0.5) * e).matrix() - params.workspace_min_W) / c;
    if ((q.array() < 0).any()) return;
    const Eigen::Vector3i i = q.array().floor().cast<int>();
    if ((i.array() >= cells.array()).any()) return;
    const size_t index = (static_cast<size_t>(i.z()) * cells.y() + i.y()) * cells.x() + i.x();
    if (v.v < 0) {
      occupied[index] = true;
    } else {
      ++empty[index];
    }
  };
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
  auto centres = [&](double a, double b) { return static_cast<int>(std::ceil(b / e - 0.5) - std::ceil(a / e - 0.5)); };
  std::vector<bool> free(total);
  for (int iz = 0; iz < cells.z(); ++iz)
    for (int iy = 0; iy < cells.y(); ++iy)
      for (int ix = 0; ix < cells.x(); ++ix) {
        const Eigen::Vector3d a = params.workspace_min_W + Eigen::Vector3d(ix, iy, iz) * c;
        const Eigen::Vector3d b = a + Eigen::Vector3d::Constant(c);
        const int64_t voxels =
            static_cast<int64_t>(centres(a.x(), b.x())) * centres(a.y(), b.y()) * centres(a.z(), b.z());
        const size_t index = (static_cast<size_t>(iz) * cells.y() + iy) * cells.x() + ix;
        free[index] = !occupied[index] && empty[index] >= voxels;
      }
  return free;
}

TEST(CollisionMap, CountsLeavesAndBlocksAsVoxelByVoxelAfterShifts) {
  // Walls seen from two places, the volume shifted between and after, so Ω
  // (carved space that left) and the cloud (surface that left) hold voxels.
  TsdfFusion fusion = WallSeenFromTheOrigin();
  const PinholeCamera camera = test::SmallCamera();
  fusion.ShiftTo(Eigen::Vector3d(0.22, 0.05, 0.3));
  const Isometry3 X_WC2 = test::CameraAt({0.2, 0.05, 0.02});
  fusion.Integrate(test::PlaneDepth(camera, X_WC2, Eigen::Vector3d::UnitZ(), 0.45), camera, X_WC2);
  fusion.ShiftTo(Eigen::Vector3d(0.05, -0.2, 0.35));
  ASSERT_GT(fusion.omega().KnownVoxels(), 1000);
  int64_t cloud = 0;
  fusion.ForEachCloudVoxel([&](const Eigen::Vector3i&, const Voxel&) { ++cloud; });
  ASSERT_GT(cloud, 100);
  CollisionMapParams map_params;
  map_params.cell_m = 0.037;  // no multiple of the voxel: cells split voxel rows unevenly
  map_params.workspace_min_W = Eigen::Vector3d(-0.41, -0.5, -0.05);
  map_params.workspace_max_W = Eigen::Vector3d(0.55, 0.3, 0.7);
  CollisionMapStats stats;
  const auto tree = BuildCollisionMap(fusion, map_params, &stats);
  const std::vector<bool> free = FreeCellsVoxelByVoxel(fusion, map_params);
  ASSERT_EQ(static_cast<size_t>(stats.cells), free.size());
  const Eigen::Vector3i cells =
      ((map_params.workspace_max_W - map_params.workspace_min_W) / map_params.cell_m).array().ceil().cast<int>();
  int64_t free_outside_volume = 0, expected_free = 0;
  const Eigen::AlignedBox3d bounds = fusion.volume().Bounds_W();
  for (int iz = 0; iz < cells.z(); ++iz)
    for (int iy = 0; iy < cells.y(); ++iy)
      for (int ix = 0; ix < cells.x(); ++ix) {
        const size_t index = (static_cast<size_t>(iz) * cells.y() + iy) * cells.x() + ix;
        const Eigen::Vector3d m =
            map_params.workspace_min_W + (Eigen::Vector3d(ix, iy, iz).array() + 0.5).matrix() * map_params.cell_m;
        const octomap::OcTreeNode* node = tree->search(m.x(), m.y(), m.z());
        ASSERT_NE(node, nullptr);
        EXPECT_EQ(!tree->isNodeOccupied(node), free[index]) << "cell " << ix << " " << iy << " " << iz;
        expected_free += free[index];
        free_outside_volume += free[index] && !bounds.contains(m);
      }
  EXPECT_EQ(stats.free, expected_free);
  EXPECT_GT(free_outside_volume, 10) << "Ω's carved space counts";
  EXPECT_GT(stats.free, 100);
  EXPECT_GT(stats.occupied, 100);
}

}  // namespace
}  // namespace frontel::tsdf
