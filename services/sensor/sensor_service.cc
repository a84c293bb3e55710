#include "services/sensor/sensor_service.h"

#include "frontel/common/depth_image.h"
#include "frontel/common/lcm_conversions.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"

namespace frontel::sensor {

SensorService::SensorService(Bus& bus, const ChannelNames& channels, const robot::RobotModel& robot,
                             const Eigen::Isometry3d& X_FC, const SensorParams& params, Heartbeat& heartbeat)
    : bus_(bus),
      channels_(channels),
      params_(params),
      heartbeat_(heartbeat),
      joints_(robot.joint_names(), params.joint_state_history_s),
      poser_(robot, X_FC, params) {
  bus_.Subscribe<joint_state_t>(channels_.joint_state,
                                [this](const joint_state_t& m, const MessageInfo&) { OnJointState(m); });
  bus_.Subscribe<depth_image_t>(channels_.depth_raw,
                                [this](const depth_image_t& m, const MessageInfo&) { OnDepth(m); });
  // Frames waiting for a joint state that never comes are dropped on time.
  bus_.AddTimer(0.05, [this] { Drain(); });
}

void SensorService::OnJointState(const joint_state_t& msg) {
  joints_.Add(msg);
  Drain();
}

void SensorService::OnDepth(const depth_image_t& msg) {
  ValidateDepthImage(msg);  // a bad image throws: counted by the bus guard
  ++received_;
  heartbeat_.SetCounter("frames_received", received_);
  pending_.push_back({msg, MonotonicSeconds()});
  while (static_cast<int>(pending_.size()) > params_.max_pending_frames) {
    pending_.pop_front();
    ++dropped_overflow_;
    Drop("more than max_pending_frames frames wait for joint states");
  }
  Drain();
}

void SensorService::Drop(const std::string& why) {
  bus_.CountDropped(1, "DEPTH_RAW frame: " + why);
  heartbeat_.SetCounter("frames_dropped_no_pose", dropped_no_pose_);
  heartbeat_.SetCounter("frames_dropped_moving", dropped_moving_);
  heartbeat_.SetCounter("frames_dropped_overflow", dropped_overflow_);
}

void SensorService::Drain() {
  const int64_t now = NowUtime();
  const double now_s = MonotonicSeconds();
  while (!pending_.empty()) {
    PoseResult result = poser_.Pose(pending_.front().image, joints_, now_s - pending_.front().arrived_s, now);
    if (!result.frame && result.dropped.empty()) return;  // still waiting for its joint state
    pending_.pop_front();
    if (result.frame) {
      bus_.Publish(channels_.depth_frame, *result.frame);
      heartbeat_.SetCounter("frames_published", ++published_);
    } else {
      (result.dropped.rfind("arm moving", 0) == 0 ? dropped_moving_ : dropped_no_pose_)++;
      Drop(result.dropped);
    }
  }
}

int64_t PlayDataset(Bus& bus, const std::string& channel, const Dataset& dataset, double rate_hz,
                    int8_t encoding, const std::function<bool()>& stop) {
  int64_t published = 0;
  const double start = MonotonicSeconds();
  for (size_t i = 0; i < dataset.frames.size(); ++i) {
    if (stop && stop()) break;
    if (rate_hz > 0) {
      const double due = start + static_cast<double>(i) / rate_hz;
      bus.SpinFor(std::max(0.0, due - MonotonicSeconds()));
    }
    const auto& f = dataset.frames[i];
    depth_frame_t frame{};
    frame.image = EncodeDepth(ReadDepthPng(f.depth_path), dataset.camera, encoding, dataset.depth_unit_m);
    frame.utime = frame.image.utime = frame.image.sensor_utime = NowUtime();
    frame.image.camera_id = "dataset";
    frame.image.sequence = static_cast<int64_t>(i);
    frame.frame_id = static_cast<int64_t>(i) + 1;
    frame.X_WC = PoseToLcm(f.X_WC);
    frame.pose_source = depth_frame_t::POSE_SOURCE_DATASET;
    frame.arm_at_rest = true;
    bus.Publish(channel, frame);
    ++published;
  }
  return published;
}

}  // namespace frontel::sensor
