// RCV and RCP (Sec. IV-A) on a volume whose near half is known empty and far
// half unknown: every ray meets the unknown face at z = kFaceZ.

#include <gtest/gtest.h>

#include "frontel/tsdf/ray_cast.h"
#include "tsdf_test_scenes.h"

namespace frontel::tsdf {
namespace {

constexpr double kE = 0.01;
constexpr int kN = 96;
constexpr double kFaceZ = 0.4;
// RCP: a pixel's footprint is taken at the sample depth, within half a voxel
// of the face (~1.5 % in area at 0.7 m).
constexpr double kRcpTolerance = 0.03;
// RCV: unique voxels on the face against its area / e² (frustum edges cut
// voxels).
constexpr double kRcvTolerance = 0.05;
// Block skipping against the half-voxel march.
constexpr double kSkipTolerance = 0.01;

TEST(RayCaster, FrontalUnknownFaceGivesItsAreaAndVoxels) {
  VolumeParams params;
  params.resolution = kN;
  params.voxel_m = kE;
  params.truncation_m = 4 * kE;
  TsdfVolume volume(params, Eigen::Vector3i(-kN / 2, -kN / 2, 0));
  for (int z = 1; z < kN - 1; ++z)
    for (int y = 1; y < kN - 1; ++y)
      for (int x = 1; x < kN - 1; ++x)
        if (volume.VoxelCenter_W(x, y, z).z() < kFaceZ) volume.Store(x, y, z, Voxel{32767, 1});
  PinholeCamera camera = test::SmallCamera();
  const Isometry3 X_WC = test::CameraAt({0, 0, -0.3});
  RayCaster caster(volume);
  const RayCastScore score = caster.Score(camera, X_WC);
  const double d = kFaceZ - X_WC.translation().z();
  const double width = d * camera.width / camera.fx, height = d * camera.height / camera.fy;
  EXPECT_EQ(score.frontier_pixels, camera.width * camera.height);
  EXPECT_NEAR(score.rcp_gain_m2, width * height, kRcpTolerance * width * height);
  const double voxels = width * height / (kE * kE);
  EXPECT_NEAR(static_cast<double>(score.rcv_unknown_voxels), voxels, kRcvTolerance * voxels);
  // Scoring again counts the same voxels (the visited bits are per view).
  EXPECT_EQ(caster.Score(camera, X_WC).rcv_unknown_voxels, score.rcv_unknown_voxels);
  // Looking away from the volume scores nothing.
  const Isometry3 away = LookAt({0, 0, -0.3}, {0, 1, -1.3});
  EXPECT_EQ(caster.Score(camera, away).frontier_pixels, 0);
}

TEST(RayCaster, SkippingEmptyBlocksMatchesTheBruteForceMarch) {
  VolumeParams params;
  params.resolution = kN;
  params.voxel_m = kE;
  params.truncation_m = 4 * kE;
  TsdfVolume volume(params, Eigen::Vector3i(-kN / 2, -kN / 2, 0));
  const PinholeCamera camera = test::SmallCamera();
  volume.Integrate(test::PlaneDepth(camera, test::CameraAt({0, 0, -0.3}), Eigen::Vector3d::UnitZ(), 0.7),
                   camera, test::CameraAt({0, 0, -0.3}));
  volume.ClearSphere({0.05, 0.0, 0.4}, 0.12);  // a POI: unknown inside
  const Isometry3 view = LookAt({0.2, -0.3, 0.05}, {0.05, 0.0, 0.4}, 0.4);
  const RayCastScore fast = RayCaster(volume, true).Score(camera, view);
  const RayCastScore brute = RayCaster(volume, false).Score(camera, view);
  ASSERT_GT(brute.frontier_pixels, 1000);
  // Samples restart at block exits, so a grazing ray may meet a voxel corner
  // one way and not the other: a small share of pixels may differ.
  EXPECT_NEAR(fast.frontier_pixels, brute.frontier_pixels, kSkipTolerance * brute.frontier_pixels);
  EXPECT_NEAR(fast.rcp_gain_m2, brute.rcp_gain_m2, kSkipTolerance * brute.rcp_gain_m2);
  EXPECT_NEAR(fast.rcv_unknown_voxels, brute.rcv_unknown_voxels, kSkipTolerance * brute.rcv_unknown_voxels);
}

}  // namespace
}  // namespace frontel::tsdf
