// The scorer's backend interface and sharding policy (score_backend.h): the
// cpu backend gives exactly CpuSplatter's gains with the same options and
// names its phases; shards partition the views by viewpoint, a group of
// rolls never split, and a bad shard is refused by name.

#include <gtest/gtest.h>

#include <set>

#include "frontel/common/view_sampling.h"
#include "frontel/scorer/score_backend.h"
#include "quarter_camera.h"

namespace frontel::scorer {
namespace {

/// Views around a POI as the executive sends them: 2 latitudes x 3 longitudes x 4 rolls.
std::vector<View> SphereViews(const Eigen::Vector3d& poi_W) {
  ViewSphereParams params;
  params.num_latitudes = 2;
  params.num_longitudes = 3;
  params.num_rolls = 4;
  std::vector<View> views;
  for (const auto& c : SampleViewSphere(poi_W, 0, params)) {
    View v;
    v.X_WC = c.X_WC;
    v.volume_center_W = poi_W;
    v.volume_size_m = 1.0;
    views.push_back(v);
  }
  return views;
}

/// A shell of frontels around the POI (every view sees some), in 8 blocks by octant.
std::vector<DiskBlock> FrontelShell(const Eigen::Vector3d& poi_W) {
  std::vector<DiskBlock> blocks(8);
  for (int i = -6; i <= 6; ++i) {
    for (int j = -6; j <= 6; ++j) {
      for (int k = -6; k <= 6; ++k) {
        const Eigen::Vector3f d(i, j, k);
        if (std::abs(d.norm() - 6.0f) > 0.5f) continue;
        Disk disk;
        disk.p_W = poi_W.cast<float>() + d * 0.04f;
        disk.n_W = d.normalized();
        disk.radius_m = 0.03f;
        disk.frontel = (i + j + k) % 3 != 0;
        blocks[(i > 0) + 2 * (j > 0) + 4 * (k > 0)].disks.push_back(disk);
      }
    }
  }
  for (auto& b : blocks) ComputeBounds(&b);
  return blocks;
}

TEST(ScoreBackend, TheCpuBackendGivesTheSplattersGainsAndNamesItsPhases) {
  const Eigen::Vector3d poi(0.8, 0.1, 0.7);
  const auto views = SphereViews(poi);
  const auto blocks = FrontelShell(poi);
  for (const bool roll_sharing : {false, true}) {
    const CpuSplatter::ScoreOptions options{true, roll_sharing};
    const auto backend = MakeCpuBackend(2, options);
    EXPECT_STREQ(backend->name(), "cpu");
    EXPECT_EQ(backend->description(), "cpu splatter, 2 threads");
    BackendRun run;
    const auto gains = backend->Score(blocks, views, test::QuarterCamera(), 7, &run);
    const auto expected = CpuSplatter(test::QuarterCamera(), 2).Score(blocks, views, options);
    ASSERT_EQ(gains.size(), views.size());
    double total = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      EXPECT_EQ(gains[i], expected[i]) << "view " << i << (roll_sharing ? " (roll sharing)" : "");
      total += gains[i];
    }
    EXPECT_GT(total, 0.0);
    ASSERT_EQ(run.phase_s.size(), 2u);
    EXPECT_EQ(run.phase_s[0].first, "render");
    EXPECT_EQ(run.phase_s[1].first, "reduce");
    EXPECT_GT(run.blocks_drawn, 0);
  }
}

TEST(ScoreBackend, AViewpointsGainsDoNotDependOnTheOtherViewpointsScored) {
  // What the executive's reachability pre-filter relies on (it drops whole
  // viewpoints only): a viewpoint's rolls score the same whatever other
  // viewpoints share the request, with roll sharing and without. (Dropping
  // single rolls of a viewpoint would change its shared render: ~1 %.)
  const Eigen::Vector3d poi(0.8, 0.1, 0.7);
  const auto views = SphereViews(poi);  // 6 viewpoints x 4 rolls, rolls innermost
  const auto blocks = FrontelShell(poi);
  const CpuSplatter splatter(test::QuarterCamera(), 2);
  for (const bool roll_sharing : {false, true}) {
    const CpuSplatter::ScoreOptions options{true, roll_sharing};
    const auto all = splatter.Score(blocks, views, options);
    std::vector<View> some;
    std::vector<size_t> kept;
    for (size_t i = 0; i < views.size(); ++i) {
      if ((i / 4) % 3 == 1) continue;  // viewpoints 1 and 4 left out
      some.push_back(views[i]);
      kept.push_back(i);
    }
    const auto subset = splatter.Score(blocks, some, options);
    ASSERT_EQ(subset.size(), kept.size());
    for (size_t k = 0; k < kept.size(); ++k) {
      EXPECT_EQ(subset[k], all[kept[k]]) << "view " << kept[k] << (roll_sharing ? " (roll sharing)" : "");
    }
  }
}

TEST(ScoreBackend, ShardsPartitionTheViewsByViewpoint) {
  const auto views = SphereViews(Eigen::Vector3d(0.8, 0.1, 0.7));  // 6 viewpoints x 4 rolls
  const auto groups = CpuSplatter::GroupRolls(views);
  ASSERT_EQ(groups.size(), 6u);
  for (const int shards : {1, 2, 4, 7}) {
    std::set<int32_t> all;
    for (int s = 0; s < shards; ++s) {
      const auto mine = ShardViews(views, s, shards);
      EXPECT_TRUE(std::is_sorted(mine.begin(), mine.end()));
      const std::set<int32_t> set(mine.begin(), mine.end());
      for (const auto& group : groups) {
        size_t in = 0;
        for (const size_t v : group) in += set.count(static_cast<int32_t>(v));
        EXPECT_TRUE(in == 0 || in == group.size()) << "a viewpoint's rolls split over shards";
      }
      for (const int32_t v : mine) EXPECT_TRUE(all.insert(v).second) << "view " << v << " in two shards";
    }
    EXPECT_EQ(all.size(), views.size()) << shards << " shards";
  }
  EXPECT_EQ(ShardViews(views, 1, 4), (std::vector<int32_t>{4, 5, 6, 7, 20, 21, 22, 23}))
      << "groups 1 and 5 (in order of their first view)";
  EXPECT_THROW(ShardViews(views, 2, 2), std::invalid_argument);
  EXPECT_THROW(ShardViews(views, -1, 2), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::scorer
