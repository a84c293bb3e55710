#include "services/sensor/service/sensor_service.h"

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/depth_png.h"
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
      base_(params.joint_state_history_s),
      poser_(robot, X_FC, params) {
  bus_.Subscribe<joint_state_t>(channels_.joint_state,
                                [this](const joint_state_t& m, const MessageInfo&) { OnJointState(m); });
  bus_.Subscribe<base_state_t>(channels_.base_state,
                               [this](const base_state_t& m, const MessageInfo&) { OnBaseState(m); });
  bus_.Subscribe<depth_image_t>(channels_.depth_raw,
                                [this](const depth_image_t& m, const MessageInfo&) { OnDepth(m); });
  // Frames waiting for a joint state that never comes are dropped on time.
  bus_.AddTimer(0.05, [this] { Drain(); });
  counters_registration_ = heartbeat_.AddCounters([this](const Heartbeat::CounterSink& put) {
    put("frames_received", received_);
    put("frames_published", published_);
    put("frames_dropped_no_pose", dropped_no_pose_);
    put("frames_dropped_moving", dropped_moving_);
    put("frames_dropped_overflow", dropped_overflow_);
    put("frames_dropped_undecodable", dropped_undecodable_);
  });
}

void SensorService::OnJointState(const joint_state_t& msg) {
  joints_.Add(JointStatesFromLcm(msg));
  Drain();
}

void SensorService::OnBaseState(const base_state_t& msg) {
  // A bad pose throws (PoseFromLcm, Add): counted by the bus guard.
  base_.Add(msg.utime, msg.since_utime, PoseFromLcm(msg.X_WB));
  Drain();
}

void SensorService::OnDepth(const depth_image_t& msg) {
  ValidateDepthImage(msg);  // a bad image throws: counted by the bus guard
  ++received_;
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
}

void SensorService::Drain() {
  const int64_t now = NowUtime();
  const double now_s = MonotonicSeconds();
  while (!pending_.empty()) {
    const PoseResult result =
        poser_.Pose(pending_.front().image.sensor_utime, joints_, base_, now_s - pending_.front().arrived_s, now);
    if (!result.pose && result.dropped.empty()) return;  // still waiting for its joint state
    const Pending next = std::move(pending_.front());
    pending_.pop_front();  // first: a frame that fails below must not block the queue
    if (!result.pose) {
      (result.dropped.rfind("arm moving", 0) == 0 ? dropped_moving_ : dropped_no_pose_)++;
      Drop(result.dropped);
      continue;
    }
    depth_frame_t frame;
    try {
      frame = ToFrame(next.image, *result.pose);
    } catch (const std::invalid_argument& e) {  // pixels that do not decode (a corrupt PNG)
      ++dropped_undecodable_;
      Drop(e.what());
      continue;
    }
    bus_.Publish(channels_.depth_frame, frame);
    ++published_;
  }
}

depth_frame_t SensorService::ToFrame(const depth_image_t& image, const FramePose& pose) const {
  depth_frame_t frame{};
  frame.utime = NowUtime();
  frame.frame_id = pose.frame_id;
  frame.X_WC = PoseToLcm(pose.X_WC);
  frame.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  frame.arm_at_rest = pose.arm_at_rest;
  const int8_t encoding =
      params_.output_encoding == "png" ? depth_image_t::ENCODING_PNG16 : depth_image_t::ENCODING_RAW_U16;
  if (!poser_.filters() && encoding == image.encoding) {
    frame.image = image;  // as received: no decode, no copy of the pixels into another format
    return frame;
  }
  const cv::Mat depth = poser_.Filter(DecodeDepth(image), image.depth_unit_m);
  frame.image = EncodeDepth(depth, CameraFromLcm(image.intrinsics), encoding, image.depth_unit_m);
  frame.image.utime = image.utime;
  frame.image.sensor_utime = image.sensor_utime;
  frame.image.camera_id = image.camera_id;
  frame.image.sequence = image.sequence;
  return frame;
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
