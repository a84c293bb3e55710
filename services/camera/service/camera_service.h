#pragma once
// frontel-camera on the bus: frames of a real depth camera go out on
// DEPTH_RAW as frontel-sim's do (millimetres or the device's unit, camera_id,
// intrinsics, sequence), each stamped with its exposure on the host clock
// (the device's timestamp through ClockSync). A device that is missing or
// vanishes is opened again every reconnect_period_s; the heartbeat counts
// frames, losses, reconnects and the clock estimate.

#include <functional>
#include <memory>
#include <string>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/camera/camera_params.h"
#include "frontel/camera/clock_sync.h"
#include "frontel/camera/depth_device.h"
#include "frontel/common/system_config.h"

namespace frontel::camera {

class CameraService {
 public:
  using Opener = std::function<std::unique_ptr<DepthDevice>()>;

  /// open: makes the device (OpenDevice(params) in frontel-camera; a fake in tests).
  CameraService(Bus& bus, const ChannelNames& channels, const CameraParams& params, Heartbeat& heartbeat,
                Opener open);

  /// Opens the device if none is open and the reconnect wait is over, then
  /// waits at most wait_s for a frame and publishes it. Device trouble is
  /// counted and reported, never thrown.
  void Step(double wait_s);

  bool has_device() const { return device_ != nullptr; }
  int64_t frames() const { return frames_; }
  int64_t reconnects() const { return reconnects_; }
  int64_t device_lost() const { return lost_; }
  const ClockSync& clock() const { return clock_; }

 private:
  void TryOpen(double now_s);
  void Lose(const std::string& why, double now_s);
  void Publish(const DeviceFrame& frame);

  Bus& bus_;
  ChannelNames channels_;
  CameraParams params_;
  Heartbeat& heartbeat_;
  Opener open_;
  std::unique_ptr<DepthDevice> device_;
  PinholeCamera camera_;
  ClockSync clock_;
  double next_open_s_ = 0.0;
  double last_frame_s_ = 0.0;
  double last_published_s_ = -1e9;
  bool ever_opened_ = false;
  std::string last_open_error_;
  int64_t frames_ = 0, skipped_ = 0, opens_ = 0, reconnects_ = 0, lost_ = 0, open_failures_ = 0,
          bad_frames_ = 0;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the counters above
};

}  // namespace frontel::camera
