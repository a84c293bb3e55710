#pragma once
// Sensor ingestion: poses a depth image from the arm's joint states and
// its base's pose, X_WC = X_WB(t) * FK(q(t)) * X_FC at the exposure time t, and filters its depth
// (range clip, bilateral). Frames that cannot be posed (no joint state
// around t, arm too fast) are refused with the reason. No bus here: the
// service turns DEPTH_RAW into DEPTH_FRAME around it.

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "frontel/common/config_checks.h"
#include "frontel/robot/robot_model.h"
#include "frontel/posing/base_state_buffer.h"
#include "frontel/posing/joint_state_buffer.h"

namespace frontel::sensor {

struct SensorParams {
  double max_joint_state_gap_s = 0.05;   ///< bracketing joint states must be this close to the exposure
  double wait_for_joint_state_s = 0.25;  ///< a frame waits this long for the joint state after it
  double max_joint_speed_rad_s = 1.0;    ///< frames taken while a joint moves faster are dropped
  double at_rest_speed_rad_s = 0.01;     ///< slower than this on every joint: arm_at_rest
  double joint_state_history_s = 5.0;
  int max_pending_frames = 8;  ///< frames waiting for joint states; the oldest is dropped beyond
  double clip_min_m = 0.0;     ///< depth nearer than this set to 0 (0: off)
  double clip_max_m = 0.0;     ///< depth farther than this set to 0 (0: off)
  bool bilateral = false;
  int bilateral_diameter_px = 5;
  double bilateral_sigma_depth_m = 0.03;
  double bilateral_sigma_space_px = 3.0;
  std::string output_encoding = "raw";  ///< DEPTH_FRAME image: raw (no CPU cost) or png (a tenth the bytes)

  template <class V>
  void Visit(V& v) {
    v("max_joint_state_gap_s", max_joint_state_gap_s, "joint states around a frame must be within this, s",
      config::Positive<double>());
    v("wait_for_joint_state_s", wait_for_joint_state_s, "a frame waits this long for a later joint state, s",
      config::Positive<double>());
    v("max_joint_speed_rad_s", max_joint_speed_rad_s, "frames taken faster than this are dropped, rad/s",
      config::Positive<double>());
    v("at_rest_speed_rad_s", at_rest_speed_rad_s, "every joint slower than this: at rest, rad/s",
      config::Positive<double>());
    v("joint_state_history_s", joint_state_history_s, "joint states kept, s", config::Positive<double>());
    v("max_pending_frames", max_pending_frames, "frames waiting for joint states",
      config::InRange<int>(1, 1000));
    v("clip_min_m", clip_min_m, "range clip near, m (0: off)", config::NonNegative<double>());
    v("clip_max_m", clip_max_m, "range clip far, m (0: off)", config::NonNegative<double>());
    v("bilateral", bilateral, "OpenCV bilateral filter on the depth");
    v("bilateral_diameter_px", bilateral_diameter_px, "bilateral filter window, px",
      config::InRange<int>(1, 31));
    v("bilateral_sigma_depth_m", bilateral_sigma_depth_m, "bilateral range sigma, m",
      config::Positive<double>());
    v("bilateral_sigma_space_px", bilateral_sigma_space_px, "bilateral space sigma, px",
      config::Positive<double>());
    v("output_encoding", output_encoding, "DEPTH_FRAME image encoding", config::OneOf({"raw", "png"}));
  }
};

/// Where the camera was when a frame was exposed.
struct FramePose {
  int64_t frame_id = 0;  ///< unique per posed frame, increasing
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  bool arm_at_rest = false;  ///< every joint slower than at_rest_speed_rad_s
};

/// A pose, or why the frame cannot be posed (yet).
struct PoseResult {
  std::optional<FramePose> pose;
  std::string dropped;  ///< reason it is dropped for good, "" if posed or still waiting
};

class FramePoser {
 public:
  FramePoser(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC, const SensorParams& params);

  /// Poses a frame exposed at sensor_utime from `joints`. A frame whose
  /// later joint state has not come yet keeps waiting until waited_s (since
  /// it arrived) passes wait_for_joint_state_s; then it is dropped. Judging
  /// by arrival rather than by stamps keeps replayed logs working. now_utime
  /// catches frames stamped in the future.
  /// The base's pose comes from `base` (base_state_buffer.h) and waits the
  /// same way for a report at or after the exposure.
  PoseResult Pose(int64_t sensor_utime, const JointStateBuffer& joints, const BaseStateBuffer& base, double waited_s,
                  int64_t now_utime);
  /// A fixed base (W).
  PoseResult Pose(int64_t sensor_utime, const JointStateBuffer& joints, double waited_s, int64_t now_utime) {
    return Pose(sensor_utime, joints, kFixedBase, waited_s, now_utime);
  }

  /// Whether Filter changes anything (a clip or the bilateral filter is on).
  bool filters() const;

  /// The range clip and bilateral filter on a CV_16UC1 depth image of
  /// depth_unit_m metres per count; holes (0) stay holes.
  cv::Mat Filter(const cv::Mat& depth_u16, float depth_unit_m) const;

 private:
  static const BaseStateBuffer kFixedBase;  ///< never told anything: W
  const robot::RobotModel& robot_;
  Eigen::Isometry3d X_FC_;
  SensorParams params_;
  int64_t next_frame_id_ = 1;
};

}  // namespace frontel::sensor
