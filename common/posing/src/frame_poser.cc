#include "frontel/posing/frame_poser.h"

#include <opencv2/imgproc.hpp>
#include <sstream>

namespace frontel::sensor {

const BaseStateBuffer FramePoser::kFixedBase(1.0);

FramePoser::FramePoser(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC,
                       const SensorParams& params)
    : robot_(robot), X_FC_(X_FC), params_(params) {}

PoseResult FramePoser::Pose(int64_t sensor_utime, const JointStateBuffer& joints, const BaseStateBuffer& base,
                            double waited_s, int64_t now_utime) {
  PoseResult result;
  const int64_t wait_us = static_cast<int64_t>(params_.wait_for_joint_state_s * 1e6);
  if (sensor_utime - now_utime > wait_us) {
    std::ostringstream why;
    why << "frame time is " << (sensor_utime - now_utime) / 1e6 << " s ahead of this host's clock";
    result.dropped = why.str();
    return result;
  }
  const auto state = joints.At(sensor_utime, params_.max_joint_state_gap_s);
  if (!state) {
    const bool may_still_come =
        joints.newest_utime() < sensor_utime && waited_s < params_.wait_for_joint_state_s;
    if (!may_still_come) {
      std::ostringstream why;
      why << "no joint states within " << params_.max_joint_state_gap_s << " s around frame time "
          << sensor_utime;
      result.dropped = why.str();
    }
    return result;
  }
  const double speed = state->velocity.cwiseAbs().maxCoeff();
  if (speed > params_.max_joint_speed_rad_s) {
    std::ostringstream why;
    why << "arm moving at " << speed << " rad/s, over max_joint_speed_rad_s "
        << params_.max_joint_speed_rad_s;
    result.dropped = why.str();
    return result;
  }
  const std::optional<Eigen::Isometry3d> X_WB = base.At(sensor_utime);
  if (!X_WB) {
    if (base.newest_utime() >= sensor_utime || waited_s >= params_.wait_for_joint_state_s) {
      std::ostringstream why;
      why << "no base state at frame time " << sensor_utime << " (newest " << base.newest_utime() << ")";
      result.dropped = why.str();
    }
    return result;
  }
  result.pose = FramePose{next_frame_id_++, *X_WB * robot_.Flange(state->position) * X_FC_,
                          speed < params_.at_rest_speed_rad_s};
  return result;
}

bool FramePoser::filters() const {
  return params_.clip_min_m > 0 || params_.clip_max_m > 0 || params_.bilateral;
}

cv::Mat FramePoser::Filter(const cv::Mat& depth_u16, float depth_unit_m) const {
  if (!filters()) return depth_u16;
  cv::Mat metres;
  depth_u16.convertTo(metres, CV_32F, depth_unit_m);
  const cv::Mat invalid = metres <= 0;
  if (params_.bilateral) {
    cv::Mat filtered;
    cv::bilateralFilter(metres, filtered, params_.bilateral_diameter_px, params_.bilateral_sigma_depth_m,
                        params_.bilateral_sigma_space_px);
    metres = filtered;
    metres.setTo(0, invalid);  // holes stay holes
  }
  if (params_.clip_min_m > 0) metres.setTo(0, metres < params_.clip_min_m);
  if (params_.clip_max_m > 0) metres.setTo(0, metres > params_.clip_max_m);
  cv::Mat depth;
  metres.convertTo(depth, CV_16U, 1.0 / depth_unit_m);
  return depth;
}

}  // namespace frontel::sensor
