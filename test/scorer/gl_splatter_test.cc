// The gl backend (GlSplatter) against analytic scenes and against the cpu
// splatter, its reference (STYLE.md item 6): a facing frontel gives its area,
// surfels in front hide it, near-range and out-of-volume elements occlude but
// count nothing; per pixel and per view it agrees with CpuSplatter on a mixed
// synthetic map; the GPU-reduced gains equal the CPU sum of its own images.
// Small images (160x120) so llvmpipe runs it in seconds.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "frontel/common/view_sampling.h"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/gl_splatter.h"
#include "frontel/scorer/view_image_png.h"

namespace frontel::scorer {
namespace {

constexpr double kAreaTolerance = 0.01;       // relative: pixel discretisation of a 50 px disk
constexpr double kSameSignFraction = 0.995;   // gl vs cpu: pixels with the same sign of o_ij
constexpr double kDepthToleranceM = 1e-3;     // gl vs cpu: |o| where both are non-zero
constexpr double kGainTolerance = 0.01;       // gl vs cpu: relative per-view gain
constexpr double kReductionTolerance = 1e-4;  // GPU float reduction vs CPU double sum, relative

PinholeCamera SmallCamera() {
  PinholeCamera c;
  c.width = 160;
  c.height = 120;
  c.fx = c.fy = 150;
  c.cx = 79.5;
  c.cy = 59.5;
  c.min_range_m = 0.5;
  c.max_range_m = 4.0;
  return c;
}

/// One splatter for the whole test program: a context and four programs per
/// test would cost more than the tests themselves on llvmpipe.
GlSplatter& Gl() {
  static GlSplatter* splatter = [] {
    GlSplatterParams params;
    params.views_per_batch = 4;  // several batches, the last one partial
    return new GlSplatter(SmallCamera(), params);
  }();
  splatter->SetCamera(SmallCamera());
  return *splatter;
}

View LookingAlongX(double volume_size = 10.0) {
  View view;
  view.X_WC = LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0));
  view.volume_center_W = Eigen::Vector3d(1, 0, 0);
  view.volume_size_m = volume_size;
  return view;
}

Disk DiskAt(double x, double radius, bool frontel, Eigen::Vector3f normal = Eigen::Vector3f(-1, 0, 0),
            double y = 0) {
  Disk d;
  d.p_W = Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y), 0);
  d.n_W = normal.normalized();
  d.radius_m = static_cast<float>(radius);
  d.frontel = frontel;
  return d;
}

size_t Center(const PinholeCamera& c) { return 59 * static_cast<size_t>(c.width) + 79; }

TEST(GlSplatter, ReportsItsDevice) {
  GlSplatter& gl = Gl();
  EXPECT_FALSE(gl.device_description().empty());
  EXPECT_GE(gl.max_point_px(), 1.0f);
  std::printf("GL device: %s, points up to %.0f px\n", gl.device_description().c_str(), gl.max_point_px());
}

TEST(GlSplatter, FrontelFacingTheCameraGivesItsArea) {
  GlSplatter& gl = Gl();
  const double R = 0.1;  // at 0.6 m: 50 px across
  const ViewImage image = gl.Render({DiskAt(0.6, R, true)}, LookingAlongX());
  EXPECT_NEAR(gl.Gain(image), M_PI * R * R, kAreaTolerance * M_PI * R * R);
  EXPECT_NEAR(image.o[Center(gl.camera())], -0.6f, 1e-5);
  EXPECT_FLOAT_EQ(image.frontel_r[Center(gl.camera())], static_cast<float>(R));
  const auto gains = gl.Score({DiskBlock{{}, Eigen::Vector3f(0.6f, 0, 0), 0.11f, {DiskAt(0.6, R, true)}, 0.0f, {}, 0.0f, 0.0f}},
                              {LookingAlongX()}, false);
  EXPECT_NEAR(gains[0], M_PI * R * R, kAreaTolerance * M_PI * R * R);
}

TEST(GlSplatter, SurfelWallInFrontHidesTheFrontier) {
  GlSplatter& gl = Gl();
  const ViewImage image = gl.Render({DiskAt(1.5, 0.1, true), DiskAt(1.0, 0.3, false)}, LookingAlongX());
  EXPECT_EQ(gl.Gain(image), 0.0);
  EXPECT_NEAR(image.o[Center(gl.camera())], 1.0f, 1e-5) << "surfels write +z";
  // Drawn in the other order the depth test still puts the wall in front.
  EXPECT_EQ(gl.Gain(gl.Render({DiskAt(1.0, 0.3, false), DiskAt(1.5, 0.1, true)}, LookingAlongX())), 0.0);
}

TEST(GlSplatter, NearRangeElementsOccludeButCountNothing) {
  GlSplatter& gl = Gl();
  // A surfel at 0.3 m (< min range 0.5 m) in front of a frontel at 1 m; its
  // sprite is far beyond any point size, so this is the quad pass.
  const ViewImage image = gl.Render({DiskAt(1.0, 0.1, true), DiskAt(0.3, 0.3, false)}, LookingAlongX());
  EXPECT_EQ(gl.Gain(image), 0.0);
  for (float o : image.o) ASSERT_EQ(o, 0.0f);
  EXPECT_EQ(gl.Gain(gl.Render({DiskAt(0.3, 0.1, true)}, LookingAlongX())), 0.0);
}

TEST(GlSplatter, ElementsOutsideThePredictedVolumeOccludeButCountNothing) {
  GlSplatter& gl = Gl();
  View view = LookingAlongX(1.0);
  view.volume_center_W = Eigen::Vector3d(2.0, 0, 0);  // volume spans x in [1.5, 2.5]
  EXPECT_EQ(gl.Gain(gl.Render({DiskAt(1.0, 0.1, true)}, view)), 0.0);
  const double R = 0.2;  // at 2 m: 30 px across
  EXPECT_NEAR(gl.Gain(gl.Render({DiskAt(2.0, R, true)}, view)), M_PI * R * R,
              2 * kAreaTolerance * M_PI * R * R);
  EXPECT_EQ(gl.Gain(gl.Render({DiskAt(2.0, R, true), DiskAt(1.0, 0.3, true)}, view)), 0.0);
}

TEST(GlSplatter, FrontelFillingTheImageCountsEveryPixel) {
  GlSplatter& gl = Gl();
  const PinholeCamera& c = gl.camera();
  // Radius 2 m at 0.6 m: a quad, every pixel at z = 0.6.
  const double expected = c.width * c.height * 0.6 * 0.6 / (c.fx * c.fy);
  const ViewImage image = gl.Render({DiskAt(0.6, 2.0, true)}, LookingAlongX());
  EXPECT_NEAR(gl.Gain(image), expected, 1e-4 * expected);
}

TEST(GlSplatter, SpriteCentredOffTheImageStillCovers) {
  GlSplatter& gl = Gl();
  const CpuSplatter cpu(gl.camera(), 1);
  // Centre 12 px left of the image (the guard band), half of it inside.
  const double y = -(79.5 + 12) * 1.0 / 150;
  const std::vector<Disk> scene = {DiskAt(1.0, 0.15, true, Eigen::Vector3f(-1, 0, 0), y)};
  const double expected = cpu.Gain(cpu.Render(scene, LookingAlongX()));
  ASSERT_GT(expected, 0.0);
  EXPECT_NEAR(gl.Gain(gl.Render(scene, LookingAlongX())), expected, kAreaTolerance * expected);
}

TEST(GlSplatter, FrontelSmallerThanAPixelCountsItsTrueArea) {
  GlSplatter& gl = Gl();
  const double r = 0.001;  // at 3 m: 0.1 px across
  EXPECT_NEAR(gl.Gain(gl.Render({DiskAt(3.0, r, true)}, LookingAlongX())), M_PI * r * r, 1e-12);
}

TEST(GlSplatter, ObliqueDisksAreEllipsesNotSquares) {
  GlSplatter& gl = Gl();
  const CpuSplatter cpu(gl.camera(), 1);
  const Eigen::Vector3f tilted(-std::cos(M_PI / 3), std::sin(M_PI / 3), 0);  // 60 degrees off the axis
  const double R = 0.1;
  const double gain = gl.Gain(gl.Render({DiskAt(0.8, R, true, tilted)}, LookingAlongX()));
  EXPECT_NEAR(gain, M_PI * R * R * 0.5, 3 * kAreaTolerance * M_PI * R * R * 0.5);
  EXPECT_LT(gl.Gain(gl.Render({DiskAt(1.0, 0.1, true, Eigen::Vector3f(0, 1, 0))}, LookingAlongX())),
            0.02 * M_PI * 0.01);
}

// Surfels and frontels at mixed orientations and sizes around a POI in
// 0.25 m blocks: a frontel shell, a surfel floor and wall, random disks
// (some behind the camera, beyond range or very near it).
std::vector<DiskBlock> MixedScene(const Eigen::Vector3f& poi) {
  std::mt19937 random(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Disk> disks;
  for (int i = 0; i < 1500; ++i) {
    const float z = u(random), a = static_cast<float>(M_PI) * u(random), s = std::sqrt(1 - z * z);
    Disk d;
    d.n_W = Eigen::Vector3f(s * std::cos(a), s * std::sin(a), z);
    d.p_W = poi + 0.25f * d.n_W;
    d.radius_m = 0.012f;
    d.frontel = true;
    disks.push_back(d);
  }
  for (int i = 0; i < 1500; ++i) {
    Disk d;
    d.p_W = poi + Eigen::Vector3f(0.8f * u(random), 0.8f * u(random), -0.3f);
    d.n_W = Eigen::Vector3f(0.2f * u(random), 0.2f * u(random), 1).normalized();
    d.radius_m = 0.02f;
    disks.push_back(d);
  }
  for (int i = 0; i < 1500; ++i) {
    Disk d;
    d.p_W = poi + 3.0f * Eigen::Vector3f(u(random), u(random), u(random));
    d.n_W = Eigen::Vector3f(u(random), u(random), u(random) + 0.01f).normalized();
    d.radius_m = 0.02f + 0.03f * (u(random) + 1);
    d.frontel = i % 2 == 0;
    disks.push_back(d);
  }
  DiskBlock all;
  all.disks = std::move(disks);
  return SplitIntoCells(std::move(all), 0.25);  // as the map's 0.25 m blocks
}

std::vector<View> SomeViews(const Eigen::Vector3f& poi, size_t step) {
  std::vector<View> views;
  const auto candidates = SampleViewSphere(poi.cast<double>(), 0, ViewSphereParams());
  for (size_t c = 0; c < candidates.size(); c += step)
    views.push_back({candidates[c].X_WC, poi.cast<double>(), 1.2});
  return views;
}

TEST(GlSplatter, MatchesTheCpuSplatterPerPixelAndPerView) {
  GlSplatter& gl = Gl();
  const CpuSplatter cpu(gl.camera(), 2);
  const Eigen::Vector3f poi(1, 0, 0.8);
  const std::vector<DiskBlock> blocks = MixedScene(poi);
  const std::vector<View> views = SomeViews(poi, 97);  // 10 views
  ASSERT_GE(views.size(), 9u);
  const auto cpu_gains = cpu.Score(blocks, views, true);
  GlSplatter::Stats stats;
  const auto gl_gains = gl.Score(blocks, views, true, &stats, 1);
  ASSERT_EQ(gl_gains.size(), views.size());
  EXPECT_GT(stats.blocks_culled, 0);
  double total = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    EXPECT_NEAR(gl_gains[v], cpu_gains[v], kGainTolerance * cpu_gains[v] + 1e-7) << "view " << v;
    total += cpu_gains[v];
  }
  EXPECT_GT(total, 0.0);
  for (size_t v = 0; v < views.size(); v += 3) {
    const ViewImage a = gl.Render(blocks, views[v], true, 1), b = cpu.Render(blocks, views[v]);
    size_t same_sign = 0, both = 0, depth_off = 0, nonzero = 0;
    double max_depth_diff = 0;
    for (size_t k = 0; k < a.o.size(); ++k) {
      const auto sign = [](float x) { return (x > 0) - (x < 0); };
      same_sign += sign(a.o[k]) == sign(b.o[k]);
      nonzero += a.o[k] != 0 || b.o[k] != 0;
      if (a.o[k] != 0 && b.o[k] != 0) {
        ++both;
        const double diff = std::abs(std::abs(a.o[k]) - std::abs(b.o[k]));
        depth_off += diff > kDepthToleranceM;
        max_depth_diff = std::max(max_depth_diff, diff);
      }
    }
    std::printf("view %zu: gl %.6g, cpu %.6g m^2; same sign %zu of %zu px (%zu non-zero), max |dz| %.2g m\n",
                v, gl_gains[v], cpu_gains[v], same_sign, a.o.size(), nonzero, max_depth_diff);
    EXPECT_GT(nonzero, a.o.size() / 10) << "view " << v << " sees something";
    EXPECT_GE(same_sign, kSameSignFraction * a.o.size()) << "view " << v;
    EXPECT_EQ(depth_off, 0u) << "view " << v << " of " << both << " pixels";
  }
}

TEST(GlSplatter, QuadPassMatchesTheCpuWhenMostSpritesExceedThePointLimit) {
  GlSplatterParams params;
  params.max_point_px = 6;  // nearly every disk of the scene goes through the quad pass
  GlSplatter gl(SmallCamera(), params);
  EXPECT_EQ(gl.max_point_px(), 6.0f);
  const CpuSplatter cpu(gl.camera(), 2);
  const Eigen::Vector3f poi(1, 0, 0.8);
  const std::vector<DiskBlock> blocks = MixedScene(poi);
  const std::vector<View> views = SomeViews(poi, 193);
  GlSplatter::Stats stats;
  const auto gains = gl.Score(blocks, views, true, &stats);
  const auto expected = cpu.Score(blocks, views, true);
  EXPECT_GT(stats.quad_blocks, stats.blocks_drawn / 2);
  for (size_t v = 0; v < views.size(); ++v) {
    EXPECT_NEAR(gains[v], expected[v], kGainTolerance * expected[v] + 1e-7) << "view " << v;
    const ViewImage a = gl.Render(blocks, views[v]), b = cpu.Render(blocks, views[v]);
    size_t same_sign = 0;
    for (size_t k = 0; k < a.o.size(); ++k)
      same_sign += (a.o[k] > 0) == (b.o[k] > 0) && (a.o[k] < 0) == (b.o[k] < 0);
    EXPECT_GE(same_sign, kSameSignFraction * a.o.size()) << "view " << v;
  }
}

// The rolls of `viewpoints` viewpoints of the paper's sampling (8 rolls each), every 23rd viewpoint.
std::vector<View> RollsOfSomeViewpoints(const Eigen::Vector3f& poi, size_t viewpoints) {
  std::vector<View> views;
  const auto candidates = SampleViewSphere(poi.cast<double>(), 0, ViewSphereParams());
  for (size_t c = 0; c < candidates.size() && views.size() < 8 * viewpoints; ++c) {
    if ((c / 8) % 23 == 0) views.push_back({candidates[c].X_WC, poi.cast<double>(), 1.2});
  }
  return views;
}

TEST(GlSplatter, RollSharingRendersAViewpointOnceAndMatchesPerRollAndTheCpu) {
  GlSplatter& gl = Gl();  // 4 layers a batch
  const CpuSplatter cpu(gl.camera(), 2);
  const Eigen::Vector3f poi(1, 0, 0.8);
  const std::vector<DiskBlock> blocks = MixedScene(poi);
  const std::vector<View> views = RollsOfSomeViewpoints(poi, 5);  // 40 views: batches of 4 and 1 images
  ASSERT_EQ(views.size(), 40u);
  GlSplatter::Stats per_roll_stats, shared_stats;
  const auto per_roll = gl.Score(blocks, views, GlSplatter::ScoreOptions{true, false}, &per_roll_stats, 3);
  const auto shared = gl.Score(blocks, views, GlSplatter::ScoreOptions{true, true}, &shared_stats, 3);
  const auto cpu_shared = cpu.Score(blocks, views, CpuSplatter::ScoreOptions{true, true});
  EXPECT_EQ(per_roll_stats.renders, 40);
  EXPECT_EQ(shared_stats.renders, 5);
  EXPECT_EQ(shared_stats.roll_groups, 5);
  // Every batch is two multi-draws at most, whatever its number of views.
  EXPECT_LE(per_roll_stats.draw_calls, 2 * 10);
  EXPECT_LE(shared_stats.draw_calls, 2 * 2);
  const float top = *std::max_element(per_roll.begin(), per_roll.end());
  ASSERT_GT(top, 0.0f);
  int seeing = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    seeing += per_roll[v] > 0;
    // The cpu splatter's roll sharing reads the same big pixels.
    EXPECT_NEAR(shared[v], cpu_shared[v], kGainTolerance * cpu_shared[v] + 1e-7) << "view " << v;
    // Rolls by multiples of 90 degrees map pixel centres onto big pixel centres.
    if (v % 2 == 0) {
      EXPECT_NEAR(shared[v], per_roll[v], 1e-4 * per_roll[v] + 1e-7) << "view " << v;
    }
    // The others take each pixel's nearest big pixel (roll_sharing_test's bound).
    EXPECT_NEAR(shared[v], per_roll[v], 0.02 * std::max(per_roll[v], 0.05f * top)) << "view " << v;
  }
  EXPECT_GT(seeing, 20) << "most views see frontels";
}

TEST(GlSplatter, GpuReductionEqualsTheSumOfItsImages) {
  GlSplatter& gl = Gl();
  const Eigen::Vector3f poi(1, 0, 0.8);
  const std::vector<DiskBlock> blocks = MixedScene(poi);
  const std::vector<View> views = SomeViews(poi, 137);  // 7 views: batches of 4 and 3
  GlSplatter::Stats culled, unculled;
  const auto gains = gl.Score(blocks, views, true, &culled, 2);
  EXPECT_TRUE(culled.uploaded);
  const auto without = gl.Score(blocks, views, false, &unculled, 2);
  EXPECT_FALSE(unculled.uploaded) << "same map version: no upload";
  EXPECT_EQ(unculled.blocks_culled, 0);
  for (size_t v = 0; v < views.size(); ++v) {
    const double from_image = gl.Gain(gl.Render(blocks, views[v], true, 2));
    EXPECT_NEAR(gains[v], from_image, kReductionTolerance * from_image + 1e-9) << "view " << v;
    EXPECT_EQ(gains[v], without[v]) << "culling changes nothing, view " << v;
  }
  EXPECT_GE(culled.render_s, 0.0);
  EXPECT_GE(culled.reduce_s, 0.0);
}

TEST(GlSplatter, CameraChangesKeepTheMap) {
  GlSplatter& gl = Gl();
  PinholeCamera big = SmallCamera();
  big.width = 200;
  big.cx = 99.5;
  gl.SetCamera(big);
  const CpuSplatter cpu(big, 1);
  const std::vector<Disk> scene = {DiskAt(0.6, 0.1, true)};
  EXPECT_NEAR(gl.Gain(gl.Render(scene, LookingAlongX())), cpu.Gain(cpu.Render(scene, LookingAlongX())),
              kAreaTolerance * M_PI * 0.01);
  EXPECT_EQ(gl.Render(scene, LookingAlongX()).width, 200);
}

TEST(ViewImagePng, WritesTheImageOfAView) {
  GlSplatter& gl = Gl();
  const Eigen::Vector3f poi(1, 0, 0.8);
  const ViewImage image = gl.Render(MixedScene(poi), SomeViews(poi, 97)[0]);
  const char* binary_dir = std::getenv("FRONTEL_BINARY_DIR");
  const std::filesystem::path out =
      std::filesystem::path(binary_dir ? binary_dir : ".") / "test_output" / "scorer_gl_view.png";
  std::filesystem::create_directories(out.parent_path());
  WriteViewImagePng(image, out.string(), gl.camera().min_range_m, gl.camera().max_range_m);
  EXPECT_GT(std::filesystem::file_size(out), 100u);
  ViewImage bad = image;
  bad.o.pop_back();
  EXPECT_THROW(WriteViewImagePng(bad, out.string()), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::scorer
