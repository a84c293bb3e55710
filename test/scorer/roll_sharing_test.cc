// Roll sharing (DESIGN.md §4): the rolls of one viewpoint rendered once into
// a big image and integrated over each rotated rectangle agree with per-roll
// rendering, on analytic scenes and on a map fused by frontel-tsdf from the
// ICL-NUIM living room; views are grouped by centre and axis, not by order.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>

#include "frontel/common/dataset.h"
#include "frontel/common/depth_png.h"
#include "frontel/common/view_sampling.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/tsdf_volume.h"
#include "support/test_support.h"
#include "tsdf_map.h"

namespace frontel::scorer {
namespace {

// The bound on roll sharing against per-roll rendering, relative.
constexpr double kRollTolerance = 0.02;
// Views with less gain than this fraction of the largest are compared in
// absolute terms (a few pixels of a tiny gain are a large fraction of it).
constexpr double kSmallGainFraction = 0.05;

using Options = CpuSplatter::ScoreOptions;

std::vector<View> RollsOf(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W,
                          const Eigen::Vector3d& volume_center_W, double volume_size, int rolls = 8) {
  std::vector<View> views;
  const Eigen::Isometry3d X_WC0 = LookAt(eye_W, target_W);
  for (int k = 0; k < rolls; ++k) {
    View view;
    view.X_WC = X_WC0 * Eigen::AngleAxisd(2 * M_PI * k / rolls, Eigen::Vector3d::UnitZ());
    view.volume_center_W = volume_center_W;
    view.volume_size_m = volume_size;
    views.push_back(view);
  }
  return views;
}

std::vector<DiskBlock> OneBlock(const std::vector<Disk>& disks) {
  std::vector<DiskBlock> blocks(1);
  blocks[0].disks = disks;
  ComputeBounds(&blocks[0]);
  return blocks;
}

Disk FrontelAt(const Eigen::Vector3f& p_W, float radius, const Eigen::Vector3f& n_W) {
  Disk d;
  d.p_W = p_W;
  d.n_W = n_W.normalized();
  d.radius_m = radius;
  d.frontel = true;
  return d;
}

// Compares shared and per-roll gains view by view; returns the largest relative difference.
double ExpectRollsMatch(const std::vector<float>& shared, const std::vector<float>& single) {
  const float top = *std::max_element(single.begin(), single.end());
  double worst = 0;
  for (size_t v = 0; v < single.size(); ++v) {
    const double scale = std::max<double>(single[v], kSmallGainFraction * top);
    const double relative = std::abs(shared[v] - single[v]) / scale;
    worst = std::max(worst, relative);
    EXPECT_LE(relative, kRollTolerance) << "view " << v << ": shared " << shared[v] << ", per roll " << single[v];
  }
  return worst;
}

TEST(RollSharing, GroupsByCentreAndAxisWhateverTheOrder) {
  std::vector<View> views;
  const Eigen::Vector3d poi(1, 0, 0.8);
  for (const auto& c : SampleViewSphere(poi, 0, ViewSphereParams())) views.push_back({c.X_WC, poi, 1.5});
  std::vector<size_t> order(views.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::mt19937 random(3);
  std::shuffle(order.begin(), order.end(), random);
  std::vector<View> shuffled;
  for (size_t i : order) shuffled.push_back(views[i]);
  // One more view alone: same centre, another axis.
  shuffled.push_back({LookAt(views[0].X_WC.translation(), poi + Eigen::Vector3d(0, 0, 0.3)), poi, 1.5});
  const auto groups = CpuSplatter::GroupRolls(shuffled);
  ASSERT_EQ(groups.size(), 121u);
  for (const auto& g : groups) {
    if (g.front() == shuffled.size() - 1) {
      EXPECT_EQ(g.size(), 1u);
      continue;
    }
    ASSERT_EQ(g.size(), 8u);
    const size_t viewpoint = order[g.front()] / 8;
    for (size_t v : g) EXPECT_EQ(order[v] / 8, viewpoint);
  }
  // The same views with another predicted volume are another group.
  std::vector<View> two = {views[0], views[1]};
  two[1].volume_center_W += Eigen::Vector3d(0.1, 0, 0);
  EXPECT_EQ(CpuSplatter::GroupRolls(two).size(), 2u);
}

TEST(RollSharing, OffAxisFrontelSeenOnlyByTheRightRolls) {
  const CpuSplatter splatter(PaperVirtualCamera(), 2);
  // Camera at the origin looking along +x; image right (+x_C) is world -y,
  // image down (+y_C) is world -z. A frontel near the lower right corner of
  // roll 0: inside the rolls by multiples of 90 degrees, outside the others.
  const auto views = RollsOf({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, 10.0);
  const float R = 0.04f;
  const auto blocks = OneBlock({FrontelAt({1.0f, -0.45f, -0.42f}, R, {-1, 0, 0})});
  const auto single = splatter.Score(blocks, views, Options{true, false});
  const auto shared = splatter.Score(blocks, views, Options{true, true});
  for (size_t k = 0; k < views.size(); ++k) {
    EXPECT_EQ(single[k] > 0, k % 2 == 0) << "roll " << k;
    EXPECT_EQ(shared[k] > 0, k % 2 == 0) << "roll " << k;
  }
  // Parallel to the image plane: eq. 15 gives its area wherever it is in the image.
  EXPECT_NEAR(single[0], M_PI * R * R, 0.01 * M_PI * R * R);
  ExpectRollsMatch(shared, single);
}

TEST(RollSharing, AnalyticSceneMatchesPerRollRendering) {
  const CpuSplatter splatter(PaperVirtualCamera(), 2);
  // A ring of frontels around the axis, a tilted one in the middle, a surfel
  // occluding part of the ring, and one outside the predicted volume.
  std::vector<Disk> disks;
  for (int i = 0; i < 12; ++i) {
    const float a = static_cast<float>(2 * M_PI * i / 12);
    disks.push_back(FrontelAt({1.5f, 0.5f * std::cos(a), 0.5f * std::sin(a)}, 0.05f, {-1, 0.2f, 0}));
  }
  disks.push_back(FrontelAt({1.2f, 0, 0}, 0.1f, {-1, 1, 0.5f}));
  Disk wall;
  wall.p_W = {1.0f, 0.25f, 0.25f};
  wall.n_W = {-1, 0, 0};
  wall.radius_m = 0.15f;
  disks.push_back(wall);
  disks.push_back(FrontelAt({3.5f, -0.9f, 0.9f}, 0.1f, {-1, 0, 0}));  // outside the volume
  const auto views = RollsOf({0, 0, 0}, {1, 0, 0}, {1.5, 0, 0}, 3.0);
  const auto blocks = OneBlock(disks);
  CpuSplatter::CullStats stats;
  const auto single = splatter.Score(blocks, views, Options{true, false});
  const auto shared = splatter.Score(blocks, views, Options{true, true}, &stats);
  EXPECT_EQ(stats.renders, 1);
  EXPECT_EQ(stats.roll_groups, 1);
  ExpectRollsMatch(shared, single);
  EXPECT_GT(single[0], 0.0f);
}

TEST(RollSharing, SingletonsAreRenderedAsBefore) {
  const CpuSplatter splatter(PaperVirtualCamera(), 2);
  auto views = RollsOf({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, 10.0, 1);
  const auto more = RollsOf({0, 0.1, 0}, {1, 0, 0}, {1, 0, 0}, 10.0, 1);
  views.push_back(more[0]);
  const auto blocks = OneBlock({FrontelAt({1.0f, 0.1f, 0.05f}, 0.1f, {-1, 0, 0})});
  CpuSplatter::CullStats stats;
  EXPECT_EQ(splatter.Score(blocks, views, Options{true, true}, &stats), splatter.Score(blocks, views));
  EXPECT_EQ(stats.roll_groups, 0);
}

// Σ/Φ of a few living-room frames fused at 256³ (15.6 mm), views of the
// paper's sampling around a point the cameras saw, 8 rolls each.
TEST(RollSharing, FusedLivingRoomMatchesPerRollRenderingAndIsFaster) {
  using namespace tsdf;
  Dataset dataset = LoadOpen3dDataset(frontel::test::DataDir() + "/livingroom1-clean-micro");
  dataset.camera.min_range_m = 0.0;
  dataset.camera.max_range_m = 3.0;
  VolumeParams params;
  params.resolution = 256;
  params.voxel_m = 4.0 / 256;
  params.truncation_m = 0.04;
  TsdfVolume volume(params, (Eigen::Vector3d(-1.5, -2.0, -0.5) / params.voxel_m).array().round().cast<int>());
  constexpr int kFrames = 6;
  for (int i = 0; i < kFrames; ++i) {
    const DatasetFrame& frame = dataset.frames[static_cast<size_t>(i) * dataset.frames.size() / kFrames];
    volume.Integrate(DepthToMetres(ReadDepthPng(frame.depth_path)), dataset.camera, frame.X_WC);
  }
  const Extraction extraction = Extract(volume);
  ASSERT_GT(extraction.surfels.size(), 20000u);
  ASSERT_GT(extraction.frontels.size(), 5000u);
  const auto blocks = test::BlocksFromElements(extraction.surfels, extraction.frontels, params.voxel_m, 0.25);

  // A point 1.5 m in front of the first camera, viewed from 12 of the paper's viewpoints (x 8 rolls).
  const Isometry3& X_WC0 = dataset.frames.front().X_WC;
  const Eigen::Vector3d poi = X_WC0 * Eigen::Vector3d(0, 0, 1.5);
  ViewSphereParams sphere;
  sphere.radius_m = 1.2;
  std::vector<View> views;
  const auto candidates = SampleViewSphere(poi, 0, sphere);
  for (size_t c = 0; c < candidates.size(); ++c) {
    if ((c / 8) % 10 == 3) views.push_back({candidates[c].X_WC, poi, 4.0});
  }
  ASSERT_EQ(views.size(), 96u);
  const CpuSplatter splatter(PaperVirtualCamera());
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto single = splatter.Score(blocks, views, Options{true, false});
  const auto t1 = Clock::now();
  CpuSplatter::CullStats stats;
  const auto shared = splatter.Score(blocks, views, Options{true, true}, &stats);
  const auto t2 = Clock::now();
  EXPECT_EQ(stats.roll_groups, 12);
  const double worst = ExpectRollsMatch(shared, single);
  double total_single = 0, total_shared = 0;
  int scoring = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    total_single += single[v];
    total_shared += shared[v];
    scoring += single[v] > 0;
  }
  EXPECT_GT(scoring, 48) << "most views see frontels";
  EXPECT_NEAR(total_shared, total_single, 0.01 * total_single);
  const double single_s = std::chrono::duration<double>(t1 - t0).count();
  const double shared_s = std::chrono::duration<double>(t2 - t1).count();
  std::cerr << extraction.surfels.size() << " surfels, " << extraction.frontels.size() << " frontels; "
            << views.size() << " views: per roll " << single_s << " s, roll sharing " << shared_s
            << " s (x" << single_s / shared_s << "); worst relative difference " << worst
            << ", total gain " << total_single << " vs " << total_shared << " m^2\n";
  EXPECT_LT(shared_s, single_s) << "roll sharing renders 12 images instead of 96";
}

}  // namespace
}  // namespace frontel::scorer
