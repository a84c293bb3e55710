// The dataset player publishes every frame of the ICL-NUIM living room with
// its pose, and the TUM layout reader associates poses by time.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "services/sensor/service/sensor_service.h"
#include "support/test_support.h"

namespace frontel::sensor {
namespace {

std::string LivingRoom() { return test::DataDir() + "/livingroom1-clean-micro"; }

// Reads trajectory.log on its own, to check the player against.
std::vector<Eigen::Matrix4d> TrajectoryLog(const std::string& path) {
  std::ifstream in(path);
  std::vector<Eigen::Matrix4d> poses;
  int a, b, c;
  while (in >> a >> b >> c) {
    Eigen::Matrix4d M;
    for (int i = 0; i < 16; ++i) in >> M(i / 4, i % 4);
    poses.push_back(M);
  }
  return poses;
}

// The depth images of the folder, in name order.
std::vector<std::string> DepthFiles(const std::string& folder) {
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder + "/depth"))
    files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Checked against the folder itself, so it holds for the repository's subset
// (test/data: 43 frames) and for the full sequence (FRONTEL_DATA_DIR: 211).
TEST(Dataset, PlaysEveryLivingRoomFrameWithItsPose) {
  const Dataset dataset = LoadDataset(LivingRoom());
  EXPECT_EQ(dataset.layout, "open3d");
  EXPECT_EQ(dataset.camera.fx, 525.0);
  EXPECT_EQ(dataset.camera.cx, 319.5);
  const auto expected = TrajectoryLog(LivingRoom() + "/trajectory.log");
  const auto files = DepthFiles(LivingRoom());
  ASSERT_GE(files.size(), 2u);
  ASSERT_EQ(expected.size(), files.size());
  ASSERT_EQ(dataset.frames.size(), files.size());
  const size_t n = files.size();

  Bus bus("memq://");
  std::vector<depth_frame_t> received;
  bus.Subscribe<depth_frame_t>("DEPTH_FRAME", [&](const depth_frame_t& f, const MessageInfo&) {
    ValidateDepthFrame(f);
    received.push_back(f);
  });
  EXPECT_EQ(PlayDataset(bus, "DEPTH_FRAME", dataset, 0.0, depth_image_t::ENCODING_RAW_U16),
            static_cast<int64_t>(n));
  bus.SpinUntil([&] { return received.size() == n; }, 10.0);
  ASSERT_EQ(received.size(), n);
  for (size_t i = 0; i < received.size(); ++i) {
    EXPECT_EQ(received[i].frame_id, static_cast<int64_t>(i) + 1);
    EXPECT_TRUE(PoseFromLcm(received[i].X_WC).matrix().isApprox(expected[i], 1e-6)) << "frame " << i;
  }
  for (size_t i : {size_t{0}, n / 2, n - 1}) {
    const cv::Mat file = cv::imread(files[i], cv::IMREAD_UNCHANGED);
    EXPECT_EQ(cv::norm(DecodeDepth(received[i].image), file, cv::NORM_INF), 0) << files[i];
  }
}

TEST(Dataset, ReadsTheTumLayout) {
  const std::string dir = testing::TempDir() + "/tum_small";
  std::filesystem::create_directories(dir + "/depth");
  cv::imwrite(dir + "/depth/1.png", cv::Mat(480, 640, CV_16UC1, cv::Scalar(5000)));
  cv::imwrite(dir + "/depth/2.png", cv::Mat(480, 640, CV_16UC1, cv::Scalar(10000)));
  std::ofstream(dir + "/depth.txt")
      << "# depth maps\n100.000 depth/1.png\n100.500 depth/2.png\n101.000 depth/2.png\n";
  std::ofstream(dir + "/groundtruth.txt")
      << "# ground truth\n99.995 1 2 3 0 0 0 1\n100.49 4 5 6 0 0 0.7071068 0.7071068\n";
  const Dataset dataset = LoadDataset(dir);
  EXPECT_EQ(dataset.layout, "tum");
  ASSERT_EQ(dataset.frames.size(), 2u) << "the frame at 101.0 s has no pose within 20 ms";
  EXPECT_TRUE(dataset.frames[0].X_WC.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE((dataset.frames[1].X_WC * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d(4, 6, 6), 1e-6));
  EXPECT_FLOAT_EQ(dataset.depth_unit_m, 1.0f / 5000.0f);
}

TEST(Dataset, BadFoldersAreClearErrors) {
  EXPECT_THROW(LoadDataset("/nonexistent"), std::runtime_error);
  const std::string dir = testing::TempDir() + "/open3d_bad";
  std::filesystem::create_directories(dir + "/depth");
  std::filesystem::copy_file(LivingRoom() + "/camera_intrinsics.json", dir + "/camera_intrinsics.json",
                             std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir + "/trajectory.log") << "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1\n";
  try {
    LoadDataset(dir);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("trajectory.log"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace frontel::sensor
