// RCV and RCP (Sec. IV-A): an analytic half-empty, half-unknown volume (every
// ray meets the unknown face at z = kFaceZ), block skipping against the
// brute-force walk, the simulated shift against a real one, RCV's unique
// count, threads, and the ray stride.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <set>
#include <tuple>

#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ray_cast.h"
#include "tsdf_test_scenes.h"

namespace frontel::tsdf {
namespace {

using test::CameraAt;
using test::PlaneDepth;
using test::SmallCamera;
using test::SphereDepth;

constexpr double kE = 0.01;
constexpr int kN = 96;
constexpr double kFaceZ = 0.4;
// RCP: the exact voxel walk finds the face at its depth; the tolerance covers
// the float arithmetic only.
constexpr double kRcpTolerance = 1e-6;
// RCV: unique voxels on the face against its area / e² (frustum edges cut
// voxels).
constexpr double kRcvTolerance = 0.05;
// Block leaps against the voxel-by-voxel walk: a ray re-entering at a block
// face may round to the neighbouring voxel where it grazes an edge.
constexpr double kSkipTolerance = 0.002;
// Stride 2 against stride 1 on the frontal face: RCP's tiles are exact but
// for the odd last row/column; RCV's tile estimate within a few percent.
constexpr double kStrideRcpTolerance = 0.01;
constexpr double kStrideRcvTolerance = 0.05;
// Roll sharing against per-roll casting on PoiVolume (a sphere of unknown
// in a plane's empty space, 160x120 px): each roll ray moves by up to half
// a pixel (a tile at stride 2), per view within these (relative; measured
// 0.6-0.7% RCP, 5.8-6.3% RCV: the rolls by 45 degrees read some big-image
// rays twice and skip others, which RCV's unique-voxel count feels most).
constexpr double kRollSharingRcpTolerance = 0.02;
constexpr double kRollSharingRcvTolerance = 0.08;

// Every pixel (the config default strides; the stride test checks that).
RayCastParams EveryPixel() {
  RayCastParams params;
  params.ray_stride = 1;
  return params;
}

VolumeParams FaceParams() {
  VolumeParams params;
  params.resolution = kN;
  params.voxel_m = kE;
  params.truncation_m = 4 * kE;
  params.threads = 2;
  return params;
}

// The near half (voxel centres at z < kFaceZ) known empty, the rest unknown.
TsdfVolume FaceVolume() {
  TsdfVolume volume(FaceParams(), Eigen::Vector3i(-kN / 2, -kN / 2, 0));
  for (int z = 1; z < kN - 1; ++z)
    for (int y = 1; y < kN - 1; ++y)
      for (int x = 1; x < kN - 1; ++x)
        if (volume.VoxelCenter_W(x, y, z).z() < kFaceZ) volume.Store(x, y, z, Voxel{32767, 1});
  volume.UpdateBlockKinds();
  return volume;
}

void ExpectSameScore(const RayCastScore& a, const RayCastScore& b, const std::string& what) {
  EXPECT_EQ(a.rays, b.rays) << what;
  EXPECT_EQ(a.frontier_pixels, b.frontier_pixels) << what;
  EXPECT_EQ(a.rcv_unknown_voxels, b.rcv_unknown_voxels) << what;
  EXPECT_DOUBLE_EQ(a.rcp_gain_m2, b.rcp_gain_m2) << what;
  EXPECT_DOUBLE_EQ(a.rcv_gain_voxels, b.rcv_gain_voxels) << what;
}

TEST(RayCaster, FrontalUnknownFaceGivesItsAreaAndVoxels) {
  const TsdfVolume volume = FaceVolume();
  const RayCastVolume view_volume(volume);
  PinholeCamera camera = SmallCamera();
  const Isometry3 X_WC = CameraAt({0, 0, -0.3});
  const RayCaster caster(view_volume, EveryPixel());
  const RayCastScore score = caster.Score(camera, X_WC);
  const double d = kFaceZ - X_WC.translation().z();
  const double width = d * camera.width / camera.fx, height = d * camera.height / camera.fy;
  EXPECT_EQ(score.rays, camera.width * camera.height);
  EXPECT_EQ(score.frontier_pixels, camera.width * camera.height);
  EXPECT_NEAR(score.rcp_gain_m2, width * height, kRcpTolerance * width * height);
  const double voxels = width * height / (kE * kE);
  EXPECT_NEAR(static_cast<double>(score.rcv_unknown_voxels), voxels, kRcvTolerance * voxels);
  EXPECT_EQ(score.rcv_gain_voxels, static_cast<double>(score.rcv_unknown_voxels));  // stride 1: the count
  // Scoring again counts the same voxels (the visited bits are per view).
  ExpectSameScore(caster.Score(camera, X_WC), score, "again");
  // Looking away from the volume scores nothing.
  const Isometry3 away = LookAt({0, 0, -0.3}, {0, 1, -1.3});
  EXPECT_EQ(caster.Score(camera, away).frontier_pixels, 0);
}

TEST(RayCaster, GammaIsCappedByTheElementDisk) {
  // Far away a pixel covers more than a frontel's disk: γ_ij = π r², r = √3 e.
  const TsdfVolume volume = FaceVolume();
  PinholeCamera camera = SmallCamera();
  camera.fx = camera.fy = 10;  // a pixel is 0.1 z wide: far more than the disk at 0.7 m
  const RayCastScore score =
      RayCaster(RayCastVolume(volume), EveryPixel()).Score(camera, CameraAt({0, 0, -0.3}));
  ASSERT_GT(score.frontier_pixels, 0);
  const double r = std::sqrt(3.0) * kE;
  EXPECT_NEAR(score.rcp_gain_m2, score.frontier_pixels * M_PI * r * r, 1e-9);
}

TEST(RayCaster, RcvCountsEachVoxelOnce) {
  // A close, fine camera: many pixels per face voxel. The count equals the
  // distinct voxels the pixel rays meet on the face plane (an oracle that
  // intersects each ray with z = kFaceZ and collects the voxel indices).
  const TsdfVolume volume = FaceVolume();
  PinholeCamera camera = SmallCamera();
  camera.fx = camera.fy = 400;
  const Isometry3 X_WC = CameraAt({0.003, -0.002, 0.2});
  const RayCastScore score = RayCaster(RayCastVolume(volume), EveryPixel()).Score(camera, X_WC);
  std::set<std::tuple<int, int>> voxels;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray = camera.Unproject(u, v, 1.0);
      const Eigen::Vector3d p = X_WC.translation() + (kFaceZ - X_WC.translation().z()) * ray;
      voxels.insert({static_cast<int>(std::floor(p.x() / kE)), static_cast<int>(std::floor(p.y() / kE))});
    }
  EXPECT_EQ(score.frontier_pixels, camera.width * camera.height);
  EXPECT_GT(score.frontier_pixels, 20 * score.rcv_unknown_voxels);
  EXPECT_EQ(score.rcv_unknown_voxels, static_cast<int64_t>(voxels.size()));
}

// A plane fused from one camera, a POI cleared in it: surfaces, empty space,
// unknown space behind the surface and inside the POI.
TsdfVolume PoiVolume() {
  TsdfVolume volume(FaceParams(), Eigen::Vector3i(-kN / 2, -kN / 2, 0));
  const PinholeCamera camera = SmallCamera();
  volume.Integrate(PlaneDepth(camera, CameraAt({0, 0, -0.3}), Eigen::Vector3d::UnitZ(), 0.7), camera,
                   CameraAt({0, 0, -0.3}));
  volume.ClearSphere({0.05, 0.0, 0.4}, 0.12);
  return volume;
}

TEST(RayCaster, BlockKindsFollowEveryWrite) {
  const TsdfVolume volume = PoiVolume();
  int64_t empty = 0, mixed = 0;
  for (int bz = 0; bz < volume.blocks_per_edge(); ++bz)
    for (int by = 0; by < volume.blocks_per_edge(); ++by)
      for (int bx = 0; bx < volume.blocks_per_edge(); ++bx) {
        const BlockKind kind = volume.block_kind(bx, by, bz);
        ASSERT_EQ(kind, ClassifyBlock(volume.block_data(bx, by, bz))) << bx << " " << by << " " << bz;
        empty += kind == BlockKind::kEmpty;
        mixed += kind == BlockKind::kMixed;
      }
  EXPECT_GT(empty, 100);
  EXPECT_GT(mixed, 100);
}

TEST(RayCaster, SkippingEmptyBlocksMatchesTheBruteForceWalk) {
  const TsdfVolume volume = PoiVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  for (const Isometry3& view :
       {LookAt({0.2, -0.3, 0.05}, {0.05, 0.0, 0.4}, 0.4), LookAt({-0.1, 0.05, 0.0}, {0.05, 0.0, 0.4}, 1.1),
        CameraAt({0.0, 0.0, -0.2})}) {
    const RayCastScore fast = RayCaster(view_volume, EveryPixel(), true).Score(camera, view);
    const RayCastScore brute = RayCaster(view_volume, EveryPixel(), false).Score(camera, view);
    ASSERT_GT(brute.frontier_pixels, 1000);
    EXPECT_NEAR(fast.frontier_pixels, brute.frontier_pixels, kSkipTolerance * brute.frontier_pixels);
    EXPECT_NEAR(fast.rcp_gain_m2, brute.rcp_gain_m2, kSkipTolerance * brute.rcp_gain_m2);
    EXPECT_NEAR(fast.rcv_unknown_voxels, brute.rcv_unknown_voxels, kSkipTolerance * brute.rcv_unknown_voxels);
  }
}

TEST(RayCaster, ThreadsOverViewsGiveTheSingleThreadedScores) {
  const TsdfVolume volume = PoiVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  std::vector<Isometry3> views;
  for (int i = 0; i < 24; ++i) {
    const double a = 0.26 * i;
    views.push_back(
        LookAt(Eigen::Vector3d(0.05 + 0.3 * std::cos(a), 0.3 * std::sin(a), 0.1), {0.05, 0.0, 0.4}, 0.1 * i));
  }
  RayCastParams one = EveryPixel(), three = EveryPixel();
  one.threads = 1;
  three.threads = 3;
  const std::vector<RayCastScore> serial = RayCaster(view_volume, one).ScoreViews(camera, views);
  const std::vector<RayCastScore> threaded = RayCaster(view_volume, three).ScoreViews(camera, views);
  ASSERT_EQ(serial.size(), views.size());
  ASSERT_EQ(threaded.size(), views.size());
  int64_t frontier = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    ExpectSameScore(threaded[i], serial[i], "view " + std::to_string(i));
    ExpectSameScore(RayCaster(view_volume, one).Score(camera, views[i]), serial[i],
                    "alone " + std::to_string(i));
    frontier += serial[i].frontier_pixels;
  }
  EXPECT_GT(frontier, 10000);
}

TEST(RayCaster, StrideCastsATileRayAndScalesTheGain) {
  const TsdfVolume volume = FaceVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();  // 160 x 120: stride 3 leaves a partial last column
  const Isometry3 X_WC = CameraAt({0.01, 0.02, -0.3});
  const RayCastScore full = RayCaster(view_volume, EveryPixel()).Score(camera, X_WC);
  for (int stride : {2, 3}) {
    RayCastParams params = EveryPixel();
    params.ray_stride = stride;
    const RayCastScore tiled = RayCaster(view_volume, params).Score(camera, X_WC);
    const int tiles_x = (camera.width + stride - 1) / stride, tiles_y = (camera.height + stride - 1) / stride;
    EXPECT_EQ(tiled.rays, tiles_x * tiles_y) << stride;
    EXPECT_EQ(tiled.frontier_pixels, full.frontier_pixels) << stride;  // every tile meets the face
    EXPECT_NEAR(tiled.rcp_gain_m2, full.rcp_gain_m2, kStrideRcpTolerance * full.rcp_gain_m2) << stride;
    EXPECT_LT(tiled.rcv_unknown_voxels, full.rcv_unknown_voxels) << stride;
    EXPECT_NEAR(tiled.rcv_gain_voxels, full.rcv_gain_voxels, kStrideRcvTolerance * full.rcv_gain_voxels)
        << stride;
  }
  RayCastParams bad;
  bad.ray_stride = 0;
  EXPECT_THROW(RayCaster(view_volume, bad), std::invalid_argument);
}

// Roll sharing: 8 rolls of 3 viewpoints around the POI of PoiVolume.
const Eigen::Vector3d kRollPoi_W(0.05, 0.0, 0.4);

std::vector<Isometry3> RolledViews() {
  std::vector<Isometry3> views;
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0.25, -0.2, 0.1), Eigen::Vector3d(-0.2, 0.1, 0.05),
                                     Eigen::Vector3d(0.05, 0.02, 0.0)}) {
    for (int r = 0; r < 8; ++r) views.push_back(LookAt(eye, kRollPoi_W, 2 * M_PI * r / 8));
  }
  return views;
}

RayCastParams Sharing(bool on, int stride) {
  RayCastParams params;
  params.ray_stride = stride;
  params.roll_sharing_rcp = params.roll_sharing_rcv = on;
  return params;
}

TEST(RayCaster, RollGroupsAreTheViewsOfOneCentreAndAxis) {
  std::vector<Isometry3> views = RolledViews();
  views.push_back(LookAt({0.25, -0.2, 0.1}, {0.0, 0.0, 0.4}));  // same centre, another axis
  const auto groups = RayCaster::GroupRolls(views);
  ASSERT_EQ(groups.size(), 4u);
  for (int g = 0; g < 3; ++g) {
    ASSERT_EQ(groups[g].size(), 8u);
    for (int r = 0; r < 8; ++r) EXPECT_EQ(groups[g][r], static_cast<size_t>(8 * g + r));
  }
  EXPECT_EQ(groups[3], std::vector<size_t>{24});
}

TEST(RayCaster, RollSharingMatchesPerRollCasting) {
  const TsdfVolume volume = PoiVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  const std::vector<Isometry3> views = RolledViews();
  for (int stride : {1, 2}) {
    const auto per_roll = RayCaster(view_volume, Sharing(false, stride)).ScoreViews(camera, views);
    const auto shared = RayCaster(view_volume, Sharing(true, stride)).ScoreViews(camera, views);
    int64_t per_roll_rays = 0, shared_rays = 0;
    double worst_rcp = 0, worst_rcv = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      const std::string what = "stride " + std::to_string(stride) + " view " + std::to_string(i);
      ASSERT_GT(per_roll[i].rcp_gain_m2, 0) << what;
      per_roll_rays += per_roll[i].rays;
      shared_rays += shared[i].rays;
      if (i % 8 == 0) {
        // The first roll of a viewpoint reads exactly its own rays.
        EXPECT_EQ(shared[i].frontier_pixels, per_roll[i].frontier_pixels) << what;
        EXPECT_NEAR(shared[i].rcp_gain_m2, per_roll[i].rcp_gain_m2, 1e-12 * per_roll[i].rcp_gain_m2) << what;
        if (stride == 1) {
          EXPECT_EQ(shared[i].rcv_unknown_voxels, per_roll[i].rcv_unknown_voxels) << what;
        }
      } else {
        EXPECT_EQ(shared[i].rays, 0) << what;  // the viewpoint's cast is counted on its first roll
      }
      worst_rcp = std::max(worst_rcp, std::abs(shared[i].rcp_gain_m2 - per_roll[i].rcp_gain_m2) /
                                          per_roll[i].rcp_gain_m2);
      worst_rcv = std::max(worst_rcv, std::abs(shared[i].rcv_gain_voxels - per_roll[i].rcv_gain_voxels) /
                                          per_roll[i].rcv_gain_voxels);
    }
    std::cerr << "stride " << stride << ": worst rcp " << worst_rcp << " rcv " << worst_rcv << ", rays "
              << shared_rays << " vs " << per_roll_rays << "\n";
    EXPECT_LT(worst_rcp, kRollSharingRcpTolerance) << stride;
    EXPECT_LT(worst_rcv, kRollSharingRcvTolerance) << stride;
    // One wider cast per viewpoint: fewer rays than 8 rolls cast one by one.
    EXPECT_LT(shared_rays, per_roll_rays / 3) << stride;
  }
}

TEST(RayCaster, RollSharingOnAFrontalFaceGivesItsAreaForEveryRoll) {
  // Every roll of a camera facing the unknown face sees the same plane: the
  // gain is the frontal footprint for each, the rays being shared or not.
  const TsdfVolume volume = FaceVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  std::vector<Isometry3> views;
  for (int r = 0; r < 8; ++r) {
    Isometry3 X_WC = CameraAt({0.01, 0.02, 0.0});
    X_WC.linear() = Eigen::AngleAxisd(2 * M_PI * r / 8, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    views.push_back(X_WC);
  }
  const auto scores = RayCaster(view_volume, Sharing(true, 1)).ScoreViews(camera, views);
  const auto per_roll = RayCaster(view_volume, Sharing(false, 1)).ScoreViews(camera, views);
  const double d = kFaceZ;
  const double area = d * camera.width / camera.fx * d * camera.height / camera.fy;
  for (size_t i = 0; i < views.size(); ++i) {
    EXPECT_EQ(scores[i].frontier_pixels, camera.width * camera.height) << i;
    EXPECT_NEAR(scores[i].rcp_gain_m2, area, kRcpTolerance * area) << i;
    // RCV: the frustum's edges cut voxels (per roll too), so against the per-roll count.
    EXPECT_NEAR(scores[i].rcv_gain_voxels, per_roll[i].rcv_gain_voxels,
                kRollSharingRcvTolerance * per_roll[i].rcv_gain_voxels)
        << i;
  }
}

TEST(RayCaster, RollSharingDoesNotDependOnViewOrderOrThreads) {
  const TsdfVolume volume = PoiVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  const std::vector<Isometry3> views = RolledViews();
  RayCastParams one = Sharing(true, 1), three = Sharing(true, 1);
  one.threads = 1;
  three.threads = 3;
  const auto scores = RayCaster(view_volume, one).ScoreViews(camera, views);
  // Interleaved viewpoints, the first roll of each still first among its own.
  std::vector<size_t> order;
  for (int r = 0; r < 8; ++r)
    for (int g = 0; g < 3; ++g) order.push_back(8 * g + r);
  std::vector<Isometry3> shuffled;
  for (size_t i : order) shuffled.push_back(views[i]);
  const auto reordered = RayCaster(view_volume, three).ScoreViews(camera, shuffled);
  for (size_t j = 0; j < order.size(); ++j) {
    const RayCastScore& a = reordered[j];
    const RayCastScore& b = scores[order[j]];
    EXPECT_EQ(a.frontier_pixels, b.frontier_pixels) << j;
    EXPECT_EQ(a.rcv_unknown_voxels, b.rcv_unknown_voxels) << j;
    EXPECT_DOUBLE_EQ(a.rcp_gain_m2, b.rcp_gain_m2) << j;
    EXPECT_DOUBLE_EQ(a.rcv_gain_voxels, b.rcv_gain_voxels) << j;
  }
}

TEST(RayCaster, RcpAloneSkipsRcvAndGivesTheSameRcp) {
  const TsdfVolume volume = PoiVolume();
  const RayCastVolume view_volume(volume);
  const PinholeCamera camera = SmallCamera();
  const std::vector<Isometry3> views = RolledViews();
  for (bool sharing : {false, true}) {
    const RayCaster caster(view_volume, Sharing(sharing, 2));
    const auto both = caster.ScoreViews(camera, views);
    const auto rcp = caster.ScoreViews(camera, views, RayCastMeasure::kRcp);
    const auto rcv = caster.ScoreViews(camera, views, RayCastMeasure::kRcv);
    for (size_t i = 0; i < views.size(); ++i) {
      EXPECT_DOUBLE_EQ(rcp[i].rcp_gain_m2, both[i].rcp_gain_m2) << i;
      EXPECT_EQ(rcp[i].rcv_unknown_voxels, 0) << i;
      EXPECT_EQ(rcp[i].rcv_gain_voxels, 0.0) << i;
      EXPECT_DOUBLE_EQ(rcv[i].rcv_gain_voxels, both[i].rcv_gain_voxels) << i;
      EXPECT_EQ(rcv[i].rcv_unknown_voxels, both[i].rcv_unknown_voxels) << i;
      EXPECT_EQ(rcv[i].rcp_gain_m2, 0.0) << i;
      EXPECT_EQ(rcv[i].frontier_pixels, both[i].frontier_pixels) << i;
    }
  }
}

// Shift simulation: a fusion that has moved away from the scene sees it
// again, through Ω and the point cloud, when a view is centred back on it;
// the result equals really shifting back and ray casting the live volume.
constexpr int kShiftN = 64;

VolumeParams ShiftParams() {
  VolumeParams p;
  p.resolution = kShiftN;
  p.voxel_m = kE;
  p.truncation_m = 4 * kE;
  p.threads = 2;
  return p;
}

const Eigen::Vector3d kHome_W(0, 0, 0.3);
const Eigen::Vector3d kPoi_W(0.0, 0.0, 0.4);

// A sphere before a wall seen from two poses; a POI on the sphere; then the
// volume moves sideways by 0.45 m (most of the scene leaves it).
TsdfFusion MovedAway() {
  TsdfFusion fusion(ShiftParams(), kHome_W);
  const PinholeCamera camera = SmallCamera();
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0, 0, 0.0), Eigen::Vector3d(0.04, -0.03, 0.02)}) {
    const cv::Mat sphere = SphereDepth(camera, CameraAt(eye), Eigen::Vector3d(0, 0, 0.4), 0.06);
    cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d::UnitZ(), 0.55);
    sphere.copyTo(depth, sphere > 0);
    fusion.Integrate(depth, camera, CameraAt(eye));
  }
  fusion.ShiftTo(kHome_W + Eigen::Vector3d(0.45, 0.1, 0.0));
  fusion.InitPois({{"p", kPoi_W + Eigen::Vector3d(0.02, 0, -0.05), 0.05}});  // outside the volume: Ω and cloud
  return fusion;
}

std::vector<Isometry3> PoiViews() {
  std::vector<Isometry3> views;
  for (int i = 0; i < 8; ++i) {
    const double a = 0.7 * i;
    views.push_back(
        LookAt(kPoi_W + Eigen::Vector3d(0.25 * std::cos(a), 0.25 * std::sin(a), -0.2), kPoi_W, 0.3 * i));
  }
  return views;
}

TEST(RayCaster, SimulatedShiftEqualsARealShift) {
  TsdfFusion simulated = MovedAway();
  TsdfFusion real = MovedAway();
  const Eigen::Vector3i live_origin = simulated.volume().origin_k();
  ASSERT_GT(simulated.cloud_size(), 500u);
  ASSERT_GT(simulated.omega().KnownVoxels(), 10000);

  const RayCastVolume shifted(simulated, kHome_W);
  EXPECT_EQ(simulated.volume().origin_k(), live_origin);  // the live volume did not move
  EXPECT_GT(shifted.built_blocks(), 10);
  real.ShiftTo(kHome_W);
  ASSERT_EQ(real.volume().origin_k(), shifted.origin_k());
  // Voxel for voxel what the shift would leave.
  for (int z = 0; z < kShiftN; ++z)
    for (int y = 0; y < kShiftN; ++y)
      for (int x = 0; x < kShiftN; ++x) {
        const Voxel a = shifted.At(x, y, z), b = real.volume().at(x, y, z);
        ASSERT_EQ(a.w, b.w) << x << " " << y << " " << z;
        if (a.w) {
          ASSERT_EQ(a.v, b.v) << x << " " << y << " " << z;
        }
      }
  for (int bz = 0; bz < kShiftN / kBlockEdge; ++bz)
    for (int by = 0; by < kShiftN / kBlockEdge; ++by)
      for (int bx = 0; bx < kShiftN / kBlockEdge; ++bx)
        ASSERT_EQ(shifted.block_kind(bx, by, bz), real.volume().block_kind(bx, by, bz));

  const PinholeCamera camera = SmallCamera();
  const RayCastVolume real_volume(real.volume());
  const RayCastVolume unshifted(simulated.volume());
  int64_t frontier = 0, unshifted_frontier = 0;
  for (const Isometry3& view : PoiViews()) {
    const RayCastScore a = RayCaster(shifted, EveryPixel()).Score(camera, view);
    ExpectSameScore(a, RayCaster(real_volume, EveryPixel()).Score(camera, view), "simulated vs real shift");
    frontier += a.frontier_pixels;
    unshifted_frontier += RayCaster(unshifted, EveryPixel()).Score(camera, view).frontier_pixels;
  }
  EXPECT_GT(frontier, 1000);  // the POI's unknown voxels in the point cloud's sphere
  // On the live volume (moved away) the views see other things entirely.
  EXPECT_NE(frontier, unshifted_frontier);
}

TEST(RayCaster, ScoreViewsShiftsPerCentreWithoutMovingTheVolume) {
  TsdfFusion simulated = MovedAway();
  TsdfFusion real = MovedAway();
  const PinholeCamera camera = SmallCamera();
  const Eigen::Vector3d away_W = simulated.volume().Center_W();
  std::vector<ScoringView> views;
  for (const Isometry3& X_WC : PoiViews()) {
    views.push_back({X_WC, kHome_W});
    views.push_back({X_WC, away_W});  // the live volume's own centre: no shift
  }
  RayCastTimings timings;
  const std::vector<RayCastScore> scores = ScoreViews(simulated, camera, views, EveryPixel(), &timings);
  EXPECT_EQ(timings.volumes, 2);
  EXPECT_GE(timings.shift_s, 0.0);
  EXPECT_GT(timings.raycast_s, 0.0);
  // The live volume as it is scores the views centred on it.
  const RayCastVolume live(simulated.volume());
  for (size_t i = 1; i < views.size(); i += 2)
    ExpectSameScore(scores[i], RayCaster(live, EveryPixel()).Score(camera, views[i].X_WC),
                    "away " + std::to_string(i));
  real.ShiftTo(kHome_W);
  const RayCastVolume home(real.volume());
  for (size_t i = 0; i < views.size(); i += 2)
    ExpectSameScore(scores[i], RayCaster(home, EveryPixel()).Score(camera, views[i].X_WC),
                    "home " + std::to_string(i));
  std::vector<ScoringView> bad = views;
  bad[3].volume_center_W.x() = NAN;
  EXPECT_THROW(ScoreViews(simulated, camera, bad, RayCastParams{}), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::tsdf
