// Level of detail (level_of_detail.h): the merged disks of known buckets,
// off and out of reach it changes no gain, and on a far frontel wall the
// merged disks give the exact gain within a stated tolerance.

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "frontel/common/view_sampling.h"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/level_of_detail.h"
#include "quarter_camera.h"

namespace frontel::scorer {
namespace {

constexpr double kVoxelM = 0.0029;       // the paper's voxel edge
constexpr double kMergeM = 0.006;        // bench_scorer's default bucket edge
constexpr double kWallTolerance = 0.02;  // relative: the merged disks' rim on a 0.3 m wall

Disk MakeDisk(Eigen::Vector3f p, Eigen::Vector3f n, float radius, bool frontel) {
  Disk d;
  d.p_W = p;
  d.n_W = n.normalized();
  d.radius_m = radius;
  d.frontel = frontel;
  return d;
}

TEST(LevelOfDetail, MergesEachBucketOfOneKindCubeAndNormalAxis) {
  DiskBlock block;
  const Eigen::Vector3f n(-1, 0, 0);
  // Four frontels on a 3 mm square inside the cube [0, 6 mm)^3.
  for (int k = 0; k < 4; ++k)
    block.disks.push_back(MakeDisk(
        Eigen::Vector3f(0.002f, 0.0015f + 0.003f * (k % 2), 0.0015f + 0.003f * (k / 2)), n, 0.005f, true));
  // In the same cube: a surfel (another kind) and a frontel facing +x (another normal axis).
  block.disks.push_back(MakeDisk(Eigen::Vector3f(0.003f, 0.003f, 0.003f), n, 0.005f, false));
  block.disks.push_back(MakeDisk(Eigen::Vector3f(0.004f, 0.003f, 0.003f), -n, 0.004f, true));
  // A frontel in the next cube along y.
  block.disks.push_back(MakeDisk(Eigen::Vector3f(0.002f, 0.007f, 0.003f), n, 0.005f, true));
  ComputeBounds(&block);
  BuildLevelOfDetail(&block, kMergeM);
  ASSERT_EQ(block.lod_disks.size(), 4u);
  int merged = 0;
  for (const Disk& d : block.lod_disks) {
    if (!d.frontel) {
      EXPECT_EQ(d.p_W, block.disks[4].p_W);  // a bucket of one keeps its disk
      EXPECT_EQ(d.radius_m, 0.005f);
    } else if (d.n_W.x() > 0) {
      EXPECT_EQ(d.p_W, block.disks[5].p_W);
      EXPECT_EQ(d.radius_m, 0.004f);
    } else if (d.p_W.y() > 0.006f) {
      EXPECT_EQ(d.p_W, block.disks[6].p_W);
    } else {
      ++merged;
      EXPECT_NEAR(d.p_W.x(), 0.002, 1e-7);
      EXPECT_NEAR(d.p_W.y(), 0.003, 1e-7);
      EXPECT_NEAR(d.p_W.z(), 0.003, 1e-7);
      EXPECT_NEAR(d.n_W.x(), -1, 1e-7);
      // The farthest member's centre (sqrt(2) 1.5 mm off) plus its radius.
      EXPECT_NEAR(d.radius_m, 0.005 + std::sqrt(2.0) * 0.0015, 1e-7);
    }
  }
  EXPECT_EQ(merged, 1);
  EXPECT_NEAR(block.lod_max_disk_radius_m, 0.005 + std::sqrt(2.0) * 0.0015, 1e-7);
  for (const Disk& d : block.lod_disks)
    EXPECT_LE((d.p_W - block.center_W).norm() + d.radius_m, block.lod_radius_m + 1e-7f);
}

TEST(LevelOfDetail, ABadBucketEdgeIsRefusedByName) {
  DiskBlock block;
  block.disks.push_back(MakeDisk(Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitZ(), 0.005f, true));
  ComputeBounds(&block);
  for (double bad : {0.0, -1.0, std::nan("")}) {
    try {
      BuildLevelOfDetail(&block, bad);
      FAIL() << "merge_m " << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("merge_m"), std::string::npos) << e.what();
    }
  }
}

// A frontel wall facing the camera at x (0.3 m square, disks of radius
// sqrt(3) e on the voxel grid, as extraction makes them), split into cells.
std::vector<DiskBlock> FrontelWall(double x) {
  DiskBlock wall;
  const int n = static_cast<int>(0.3 / kVoxelM);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      wall.disks.push_back(
          MakeDisk(Eigen::Vector3f(static_cast<float>(x), static_cast<float>((i - n / 2) * kVoxelM),
                                   static_cast<float>((j - n / 2) * kVoxelM)),
                   Eigen::Vector3f(-1, 0, 0), static_cast<float>(std::sqrt(3.0) * kVoxelM), true));
  // A surfel patch in front of part of it, nearer than the LOD distance.
  for (int i = 0; i < n / 3; ++i)
    for (int j = 0; j < n / 3; ++j)
      wall.disks.push_back(MakeDisk(
          Eigen::Vector3f(0.8f, static_cast<float>(i * kVoxelM * 0.4), static_cast<float>(j * kVoxelM * 0.4)),
          Eigen::Vector3f(-1, 0, 0), static_cast<float>(std::sqrt(3.0) * kVoxelM), false));
  std::vector<DiskBlock> cells = SplitIntoCells(std::move(wall), 0.125);
  for (DiskBlock& c : cells) BuildLevelOfDetail(&c, kMergeM);
  return cells;
}

std::vector<View> WallViews() {
  std::vector<View> views;
  for (double y : {0.0, 0.05, -0.08}) {
    View v;
    v.X_WC = LookAt(Eigen::Vector3d(0, y, 0.02), Eigen::Vector3d(2, 0, 0));
    v.volume_center_W = Eigen::Vector3d(1, 0, 0);
    v.volume_size_m = 3;
    views.push_back(v);
  }
  return views;
}

TEST(LevelOfDetail, OffOrOutOfReachItChangesNoGain) {
  const CpuSplatter splatter(test::QuarterCamera(), 2);
  const std::vector<DiskBlock> cells = FrontelWall(1.5);
  std::vector<DiskBlock> plain = cells;
  for (DiskBlock& c : plain) c.lod_disks.clear();
  const std::vector<View> views = WallViews();
  CpuSplatter::ScoreOptions options;
  const std::vector<float> exact = splatter.Score(plain, views, options);
  EXPECT_EQ(splatter.Score(cells, views, options), exact);  // off: the merged disks are not drawn
  options.lod_distance_m = 100;                             // on, every cell nearer
  CpuSplatter::CullStats stats;
  EXPECT_EQ(splatter.Score(cells, views, options, &stats), exact);
  EXPECT_EQ(stats.blocks_lod, 0);
}

TEST(LevelOfDetail, AFarFrontelWallKeepsItsGainWithinTolerance) {
  // The paper's sensor: its disks are pixels wide at 1.5 m, as on the benchmark map.
  const CpuSplatter splatter(PaperVirtualCamera(), 2);
  const std::vector<DiskBlock> cells = FrontelWall(1.5);
  const std::vector<View> views = WallViews();
  CpuSplatter::ScoreOptions options;
  const std::vector<float> exact = splatter.Score(cells, views, options);
  options.lod_distance_m = 1.0;
  CpuSplatter::CullStats stats;
  const std::vector<float> lod = splatter.Score(cells, views, options, &stats);
  EXPECT_GT(stats.blocks_lod, 0);
  for (size_t v = 0; v < views.size(); ++v) {
    ASSERT_GT(exact[v], 0.01f);
    EXPECT_NEAR(lod[v], exact[v], kWallTolerance * exact[v]) << "view " << v;
  }
}

}  // namespace
}  // namespace frontel::scorer
