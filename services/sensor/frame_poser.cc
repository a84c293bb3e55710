#include "services/sensor/frame_poser.h"

#include <opencv2/imgproc.hpp>
#include <sstream>

#include "frontel/common/depth_image.h"
#include "frontel/common/lcm_conversions.h"
#include "frontel/common/time.h"

namespace frontel::sensor {

FramePoser::FramePoser(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC,
                       const SensorParams& params)
    : robot_(robot), X_FC_(X_FC), params_(params) {}

PoseResult FramePoser::Pose(const depth_image_t& image, const JointStateBuffer& joints, double waited_s,
                            int64_t now_utime) {
  ValidateDepthImage(image);
  PoseResult result;
  const int64_t wait_us = static_cast<int64_t>(params_.wait_for_joint_state_s * 1e6);
  if (image.sensor_utime - now_utime > wait_us) {
    std::ostringstream why;
    why << "frame time is " << (image.sensor_utime - now_utime) / 1e6 << " s ahead of this host's clock";
    result.dropped = why.str();
    return result;
  }
  const auto state = joints.At(image.sensor_utime, params_.max_joint_state_gap_s);
  if (!state) {
    const bool may_still_come =
        joints.newest_utime() < image.sensor_utime && waited_s < params_.wait_for_joint_state_s;
    if (!may_still_come) {
      std::ostringstream why;
      why << "no joint states within " << params_.max_joint_state_gap_s << " s around frame time "
          << image.sensor_utime;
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
  depth_frame_t frame{};
  frame.utime = NowUtime();
  frame.frame_id = next_frame_id_++;
  frame.X_WC = PoseToLcm(robot_.Flange(state->position) * X_FC_);
  frame.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  frame.arm_at_rest = speed < params_.at_rest_speed_rad_s;
  frame.image = Filter(image);
  result.frame = std::move(frame);
  return result;
}

depth_image_t FramePoser::Filter(const depth_image_t& image) const {
  const bool clip = params_.clip_min_m > 0 || params_.clip_max_m > 0;
  const int8_t encoding =
      params_.output_encoding == "png" ? depth_image_t::ENCODING_PNG16 : depth_image_t::ENCODING_RAW_U16;
  if (!clip && !params_.bilateral && encoding == image.encoding) return image;
  cv::Mat depth = DecodeDepth(image);
  if (clip || params_.bilateral) {
    cv::Mat metres;
    depth.convertTo(metres, CV_32F, image.depth_unit_m);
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
    metres.convertTo(depth, CV_16U, 1.0 / image.depth_unit_m);
  }
  depth_image_t out = EncodeDepth(depth, CameraFromLcm(image.intrinsics), encoding, image.depth_unit_m);
  out.utime = image.utime;
  out.sensor_utime = image.sensor_utime;
  out.camera_id = image.camera_id;
  out.sequence = image.sequence;
  return out;
}

}  // namespace frontel::sensor
