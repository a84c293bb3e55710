#pragma once
// frontel-sensor on the bus: DEPTH_RAW + JOINT_STATE in, DEPTH_FRAME out,
// and the dataset player.

#include <atomic>
#include <deque>
#include <functional>
#include <string>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/dataset.h"
#include "frontel/common/system_config.h"
#include "frontel/base_state_t.hpp"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/posing/frame_poser.h"

namespace frontel::sensor {

class SensorService {
 public:
  SensorService(Bus& bus, const ChannelNames& channels, const robot::RobotModel& robot,
                const Eigen::Isometry3d& X_FC, const SensorParams& params, Heartbeat& heartbeat);

  int64_t frames_published() const { return published_; }

 private:
  void OnJointState(const joint_state_t& msg);
  void OnBaseState(const base_state_t& msg);
  void OnDepth(const depth_image_t& msg);
  void Drain();
  void Drop(const std::string& why);
  /// DEPTH_FRAME for `image` at `pose`: filtered and re-encoded as configured.
  depth_frame_t ToFrame(const depth_image_t& image, const FramePose& pose) const;

  Bus& bus_;
  ChannelNames channels_;
  SensorParams params_;
  Heartbeat& heartbeat_;
  JointStateBuffer joints_;
  BaseStateBuffer base_;  ///< BASE_STATE of a mobile base (none heard: fixed, W)
  FramePoser poser_;
  struct Pending {
    depth_image_t image;
    double arrived_s;  ///< monotonic
  };
  std::deque<Pending> pending_;
  int64_t received_ = 0, published_ = 0, dropped_no_pose_ = 0, dropped_moving_ = 0, dropped_overflow_ = 0,
          dropped_undecodable_ = 0;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the counters above
};

/// Publishes every frame of `dataset` on `channel` as DEPTH_FRAME at rate_hz
/// (0: as fast as possible), stamped now. Returns frames published; stops
/// early when stop() says so.
int64_t PlayDataset(Bus& bus, const std::string& channel, const Dataset& dataset, double rate_hz,
                    int8_t encoding, const std::function<bool()>& stop = nullptr);

}  // namespace frontel::sensor
