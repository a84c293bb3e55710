// Ω against a brute-force map of voxels under random edits, and the
// collision map built from a fused scene.

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <tuple>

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
        std::array<uint16_t, EmptyOctree::kBrickVoxels> bricks{};
        for (int i = 0; i < EmptyOctree::kBrickVoxels; ++i) {
          bricks[i] = static_cast<uint16_t>(weight(random));
          set(b.x() + (i & 7), b.y() + ((i >> 3) & 7), b.z() + (i >> 6), bricks[i]);
        }
        tree.SetBrick(b, bricks);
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
  EXPECT_THROW(tree.SetBrick({1, 0, 0}, {}), std::out_of_range);
  EXPECT_THROW(tree.Set({500, 0, 0}, 1), std::out_of_range);
  tree.ClearBox(Eigen::Vector3i::Constant(-200), Eigen::Vector3i::Constant(200));
  EXPECT_TRUE(tree.empty());
}

TEST(CollisionMap, ObservedEmptyIsFreeAndTheRestIsAnObstacle) {
  VolumeParams params;
  params.resolution = 64;
  params.voxel_m = 0.01;
  params.truncation_m = 0.04;
  // Volume [-0.32, 0.32]² x [0, 0.64]; a wall at z = 0.5 seen from the origin.
  TsdfFusion fusion(params, Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = test::SmallCamera();
  const Isometry3 X_WC = test::CameraAt({0, 0, 0});
  fusion.Integrate(test::PlaneDepth(camera, X_WC, Eigen::Vector3d::UnitZ(), 0.5), camera, X_WC);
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

}  // namespace
}  // namespace frontel::tsdf
