// CameraService on memq:// with a scripted device: frames go out on
// DEPTH_RAW as frontel-sim's do (camera_id, sequence, intrinsics, depth
// unit), stamped through the clock estimator; a device that is missing, or
// lost, is opened again and the heartbeat counts it.

#include <gtest/gtest.h>

#include <deque>
#include <map>

#include "frontel/bus/depth_image.h"
#include "frontel/common/time.h"
#include "frontel/depth_image_t.hpp"
#include "frontel/heartbeat_t.hpp"
#include "services/camera/service/camera_service.h"

namespace frontel::camera {
namespace {

/// What the scripted device does at each Next(): deliver a frame, fail, or
/// stay silent.
struct Script {
  int open_failures_left = 0;
  std::deque<char> steps;  // 'f' frame, 'x' lost, '.' nothing
  int opened = 0;
  uint64_t device_us = 7'000'000;
  /// Frames arrive 2 ms after their exposure on a host clock that runs with
  /// the device's, started a second ago.
  int64_t host_at_device_zero = NowUtime() - 1'000'000 - 7'000'000;
};

class ScriptedDevice : public DepthDevice {
 public:
  explicit ScriptedDevice(Script& script) : script_(script) {}
  std::string Describe() const override { return "scripted"; }
  PinholeCamera DeviceIntrinsics() const override {
    PinholeCamera c;
    c.width = 8;
    c.height = 6;
    c.fx = c.fy = 7.0;
    c.cx = 3.5;
    c.cy = 2.5;
    return c;
  }
  std::optional<DeviceFrame> Next(double) override {
    if (script_.steps.empty()) return std::nullopt;
    const char step = script_.steps.front();
    script_.steps.pop_front();
    if (step == 'x') throw DeviceLostError("scripted loss");
    if (step == '.') return std::nullopt;
    DeviceFrame f;
    f.depth = cv::Mat(6, 8, CV_16UC1, cv::Scalar(1234));
    f.depth_unit_m = 0.0001;
    script_.device_us += 33'333;
    f.device_time_us = script_.device_us;
    f.arrival_utime = script_.host_at_device_zero + static_cast<int64_t>(script_.device_us) + 2000;
    return f;
  }

 private:
  Script& script_;
};

struct Fixture {
  Fixture() : bus("memq://"), heartbeat(bus, channels.heartbeat, "frontel-camera", 0.05) {
    params.fx = 9.0;  // configured: overrides the device's 7
    params.min_range_m = 0.1;
    params.reconnect_period_s = 0.01;
    params.frame_timeout_s = 0.2;
    bus.Subscribe<depth_image_t>(channels.depth_raw,
                                 [this](const depth_image_t& m, const MessageInfo&) { images.push_back(m); });
    bus.Subscribe<heartbeat_t>(channels.heartbeat, [this](const heartbeat_t& h, const MessageInfo&) {
      beat = h;
      for (int i = 0; i < h.num_counters; ++i) counters[h.counter_names[i]] = h.counter_values[i];
    });
  }
  std::unique_ptr<CameraService> Make() {
    return std::make_unique<CameraService>(bus, channels, params, heartbeat,
                                           [this]() -> std::unique_ptr<DepthDevice> {
                                             if (script.open_failures_left > 0) {
                                               --script.open_failures_left;
                                               throw NoDeviceError("scripted: no device");
                                             }
                                             ++script.opened;
                                             return std::make_unique<ScriptedDevice>(script);
                                           });
  }
  void Run(CameraService& service, int steps) {
    for (int i = 0; i < steps; ++i) {
      service.Step(0.0);
      bus.SpinOnce(0.0);
    }
  }

  ChannelNames channels;
  CameraParams params;
  Bus bus;
  Heartbeat heartbeat;
  Script script;
  std::vector<depth_image_t> images;
  heartbeat_t beat{};
  std::map<std::string, int64_t> counters;
};

TEST(CameraService, PublishesDepthRawAsTheSimulatorDoes) {
  Fixture f;
  f.script.steps = {'f', 'f', 'f'};
  auto service = f.Make();
  f.Run(*service, 5);
  ASSERT_EQ(f.images.size(), 3u);
  for (size_t i = 0; i < f.images.size(); ++i) {
    const depth_image_t& m = f.images[i];
    EXPECT_EQ(m.camera_id, "wrist");
    EXPECT_EQ(m.sequence, static_cast<int64_t>(i + 1));
    EXPECT_EQ(m.encoding, depth_image_t::ENCODING_RAW_U16);
    EXPECT_FLOAT_EQ(m.depth_unit_m, 0.0001f);  // the device's unit, as it reports it
    EXPECT_EQ(m.intrinsics.fx, 9.0);
    EXPECT_EQ(m.intrinsics.fy, 7.0);
    EXPECT_FLOAT_EQ(m.intrinsics.min_range_m, 0.1f);
    EXPECT_LE(m.sensor_utime, m.utime);
    EXPECT_EQ(DecodeDepth(m).at<uint16_t>(2, 3), 1234);
  }
  // Device frames 33.333 ms apart map to host times 33.333 ms apart (no drift yet).
  EXPECT_EQ(f.images[1].sensor_utime - f.images[0].sensor_utime, 33'333);
  f.bus.SpinFor(0.1);
  EXPECT_EQ(f.beat.state, heartbeat_t::STATE_READY);
  EXPECT_EQ(f.counters["frames"], 3);
  EXPECT_EQ(f.counters["clock_samples"], 3);
}

TEST(CameraService, MissingAndLostDevicesAreReopenedAndCounted) {
  Fixture f;
  f.script.open_failures_left = 2;
  f.script.steps = {'f', 'x', 'f', 'f'};
  auto service = f.Make();
  service->Step(0.0);
  f.bus.SpinFor(0.1);
  EXPECT_FALSE(service->has_device());
  EXPECT_EQ(f.beat.state, heartbeat_t::STATE_DEGRADED);
  EXPECT_NE(f.beat.last_error.find("scripted: no device"), std::string::npos) << f.beat.last_error;
  for (int i = 0; i < 200 && f.images.size() < 3; ++i) {
    service->Step(0.0);
    f.bus.SpinFor(0.005);
  }
  ASSERT_EQ(f.images.size(), 3u);
  EXPECT_EQ(f.script.opened, 2);  // the first open, and one after the loss
  f.bus.SpinFor(0.1);
  EXPECT_EQ(f.counters["open_failures"], 2);
  EXPECT_EQ(f.counters["device_lost"], 1);
  EXPECT_EQ(f.counters["reconnects"], 1);
  EXPECT_EQ(f.counters["frames"], 3);
  EXPECT_EQ(f.beat.state, heartbeat_t::STATE_READY);
  // Sequence numbers go on across the reconnect.
  EXPECT_EQ(f.images.back().sequence, 3);
}

TEST(CameraService, ASilentDeviceIsTakenAsLost) {
  Fixture f;
  f.script.steps = {'f'};
  auto service = f.Make();
  service->Step(0.0);
  ASSERT_TRUE(service->has_device());
  const double start = MonotonicSeconds();
  while (service->has_device() && MonotonicSeconds() - start < 2.0) service->Step(0.01);
  EXPECT_FALSE(service->has_device()) << "no frame for frame_timeout_s must drop the device";
  EXPECT_EQ(service->device_lost(), 1);
}

TEST(CameraService, RateLimitSkipsFrames) {
  Fixture f;
  f.params.max_rate_hz = 1.0;
  f.script.steps = {'f', 'f', 'f', 'f'};
  auto service = f.Make();
  f.Run(*service, 4);
  EXPECT_EQ(f.images.size(), 1u);
  f.bus.SpinFor(0.1);
  EXPECT_EQ(f.counters["frames_skipped"], 3);
}

}  // namespace
}  // namespace frontel::camera
