// The fused living room (ICL-NUIM livingroom1-clean-micro) against Open3D's
// UniformTSDFVolume on the same frames and parameters: the zero-crossing
// surfaces, and our surfels, lie within a voxel of Open3D's surface.

#include <gtest/gtest.h>

#include <numeric>

#include "frontel/common/dataset.h"
#include "frontel/common/depth_png.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/tsdf_volume.h"
#include "open3d_reference.h"
#include "support/test_support.h"

namespace frontel::tsdf {
namespace {

constexpr int kResolution = 256;
constexpr double kEdgeM = 4.0;
constexpr double kE = kEdgeM / kResolution;
constexpr double kTruncationM = 0.04;
constexpr double kMaxDepthM = 3.0;
constexpr int kFrames = 8;
const Eigen::Vector3d kOrigin_W(-1.5, -2.0, -0.5);
// Issue 5: the surfaces agree within e, as a mean distance.
constexpr double kMeanDistanceTolerance = kE;
// Points of one cloud compared (a stride keeps the test fast).
constexpr size_t kSampleStride = 7;

double MeanDistance(const std::vector<Eigen::Vector3d>& from, const open3d::geometry::PointCloud& to) {
  open3d::geometry::PointCloud sample;
  for (size_t i = 0; i < from.size(); i += kSampleStride) sample.points_.push_back(from[i]);
  const std::vector<double> d = sample.ComputePointCloudDistance(to);
  return std::accumulate(d.begin(), d.end(), 0.0) / d.size();
}

TEST(TsdfOpen3d, LivingRoomSurfaceWithinAVoxelOfOpen3d) {
  Dataset dataset = LoadOpen3dDataset(frontel::test::DataDir() + "/livingroom1-clean-micro");
  dataset.camera.min_range_m = 0.0;
  dataset.camera.max_range_m = kMaxDepthM;
  VolumeParams params;
  params.resolution = kResolution;
  params.voxel_m = kE;
  params.truncation_m = kTruncationM;
  params.max_weight = 65535;
  TsdfVolume ours(params, (kOrigin_W / kE).array().round().cast<int>());
  open3d::pipelines::integration::UniformTSDFVolume reference(
      kEdgeM, kResolution, kTruncationM, open3d::pipelines::integration::TSDFVolumeColorType::NoColor,
      kOrigin_W);
  for (int i = 0; i < kFrames; ++i) {
    const DatasetFrame& frame = dataset.frames[static_cast<size_t>(i) * dataset.frames.size() / kFrames];
    const cv::Mat mm = ReadDepthPng(frame.depth_path);
    ours.Integrate(DepthToMetres(mm), dataset.camera, frame.X_WC);
    reference.Integrate(*test::Open3dRgbd(mm, kMaxDepthM), test::Open3dIntrinsic(dataset.camera),
                        test::Open3dExtrinsic(frame.X_WC));
  }
  const auto theirs = reference.ExtractPointCloud();
  ASSERT_GT(theirs->points_.size(), 20000u);
  const std::vector<Eigen::Vector3d> crossings = ZeroCrossings_W(ours);
  ASSERT_GT(crossings.size(), 20000u);
  open3d::geometry::PointCloud our_cloud;
  our_cloud.points_ = crossings;

  const double ours_to_theirs = MeanDistance(crossings, *theirs);
  const double theirs_to_ours = MeanDistance(theirs->points_, our_cloud);
  std::vector<Eigen::Vector3d> surfels;
  for (const Element& s : Extract(ours).surfels) surfels.push_back((s.k.cast<double>().array() + 0.5) * kE);
  const double surfels_to_theirs = MeanDistance(surfels, *theirs);
  std::cerr << "points: ours " << crossings.size() << ", Open3D " << theirs->points_.size() << ", surfels "
            << surfels.size() << "; mean distance ours->Open3D " << ours_to_theirs << " m, Open3D->ours "
            << theirs_to_ours << " m, surfels->Open3D " << surfels_to_theirs << " m (e = " << kE << " m)\n";
  EXPECT_LT(ours_to_theirs, kMeanDistanceTolerance);
  EXPECT_LT(theirs_to_ours, kMeanDistanceTolerance);
  EXPECT_LT(surfels_to_theirs, kMeanDistanceTolerance);
}

}  // namespace
}  // namespace frontel::tsdf
