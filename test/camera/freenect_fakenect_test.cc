// FreenectDevice against Debian's fakenect, in process: the test runs with
// LD_LIBRARY_PATH on fakenect's libfreenect (test/camera/CMakeLists.txt), so
// the same calls a Kinect gets go to the replay library. A recording of known
// raw values comes back converted with the Kinect model, its 60 MHz 32-bit
// timestamps unwrapped across the counter's wrap, paced at the recorded
// rate, and the end of the recording is a lost device.

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "frontel/camera/freenect_device.h"
#include "frontel/common/fakenect_folder.h"
#include "frontel/common/kinect_depth.h"

namespace frontel::camera {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 12;
constexpr double kRateHz = 30.0;
constexpr uint64_t kWrap = uint64_t{1} << 32;
constexpr uint64_t kTicksPerFrame = 2'000'000;  // 60 MHz / 30 Hz

cv::Mat Pattern(int i) {
  cv::Mat raw(kKinectHeight, kKinectWidth, CV_16UC1);
  for (int v = 0; v < raw.rows; ++v) {
    for (int u = 0; u < raw.cols; ++u) {
      raw.at<uint16_t>(v, u) =
          (u + v) % 50 == 0 ? kKinectRawNoValue : static_cast<uint16_t>(500 + (u + 2 * v + i) % 550);
    }
  }
  return raw;
}

TEST(FreenectOnFakenect, ReplaysARecordingThroughLibfreenect) {
  ASSERT_EQ(dlsym(RTLD_DEFAULT, "freenect_copy_registration"), nullptr)
      << "this test must run on fakenect's libfreenect (LD_LIBRARY_PATH), not the real one";
  const fs::path dir = fs::path(testing::TempDir()) / "freenect_fakenect_test";
  fs::remove_all(dir);
  const uint64_t first_tick = kWrap - 5 * kTicksPerFrame;  // wraps after the fifth frame
  {
    FakenectWriter writer(dir.string());
    for (int i = 0; i < kFrames; ++i) {
      writer.AddDepth(500.0 + i / kRateHz, static_cast<uint32_t>((first_tick + i * kTicksPerFrame) % kWrap),
                      Pattern(i));
    }
  }
  ASSERT_EQ(setenv("FAKENECT_PATH", dir.c_str(), 1), 0);

  FreenectParams params;  // constants: auto -> config under fakenect
  FreenectDevice device(params, 0.5, 4.0);
  EXPECT_NE(device.Describe().find("from config"), std::string::npos) << device.Describe();
  const PinholeCamera c = device.DeviceIntrinsics();
  EXPECT_EQ(c.width, 640);
  EXPECT_NEAR(c.fx, KinectDepthConstants{}.FocalLengthPx(), 1e-9);

  const KinectDepthTable table(KinectDepthConstants{}, 500, 4000);
  const auto start = std::chrono::steady_clock::now();
  int64_t first_arrival = 0, last_arrival = 0;
  for (int i = 0; i < kFrames; ++i) {
    const auto frame = device.Next(2.0);
    ASSERT_TRUE(frame.has_value()) << "frame " << i;
    EXPECT_EQ(frame->device_time_us, static_cast<uint64_t>(std::llround(i * kTicksPerFrame / 60.0))) << i;
    EXPECT_EQ(frame->depth_unit_m, 0.001);
    const cv::Mat raw = Pattern(i);
    cv::Mat expected(raw.size(), CV_16UC1);
    table.Convert(raw.ptr<uint16_t>(), raw.total(), expected.ptr<uint16_t>());
    ASSERT_EQ(cv::countNonZero(frame->depth != expected), 0) << "frame " << i;
    if (i == 0) first_arrival = frame->arrival_utime;
    last_arrival = frame->arrival_utime;
  }
  // fakenect sleeps by the recorded host times: 11 intervals of 1/30 s.
  const double replay_s = (last_arrival - first_arrival) * 1e-6;
  EXPECT_GT(replay_s, 0.8 * (kFrames - 1) / kRateHz);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
  // The recording is over: fakenect's freenect_process_events fails.
  EXPECT_THROW(device.Next(1.0), DeviceLostError);
}

}  // namespace
}  // namespace frontel::camera
