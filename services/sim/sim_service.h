#pragma once
// frontel-sim on the bus: stands in for the robot controller and the wrist
// camera. Follows ARM_TRAJECTORY, publishes JOINT_STATE (100 Hz) and
// ARM_STATUS (on change and 10 Hz), checks every executed motion against the
// true scene (contacts go out in ARM_STATUS and the heartbeat), and renders
// DEPTH_RAW (30 Hz) from the camera pose FK(q) * X_FC.

#include <memory>
#include <string>

#include "frontel/common/bus.h"
#include "frontel/common/camera.h"
#include "frontel/common/heartbeat.h"
#include "frontel/common/system_config.h"
#include "services/sim/arm_driver.h"
#include "services/sim/contact_checker.h"
#include "services/sim/depth_noise.h"
#include "services/sim/depth_renderer.h"
#include "services/sim/scene.h"

namespace frontel::sim {

/// The wrist camera (paper: Kinect, 640x480, F about 528, 0.5-4 m).
struct CameraParams {
  int width = 640;
  int height = 480;
  double fx = 528.0;
  double fy = 528.0;
  double cx = 319.5;
  double cy = 239.5;
  double min_range_m = 0.5;
  double max_range_m = 4.0;

  template <class V>
  void Visit(V& v) {
    v("width", width, "image width, px", config::InRange<int>(1, 16384));
    v("height", height, "image height, px", config::InRange<int>(1, 16384));
    v("fx", fx, "focal length x, px", config::Positive<double>());
    v("fy", fy, "focal length y, px", config::Positive<double>());
    v("cx", cx, "principal point x, px");
    v("cy", cy, "principal point y, px");
    v("min_range_m", min_range_m, "nearest return, m", config::NonNegative<double>());
    v("max_range_m", max_range_m, "farthest return, m", config::Positive<double>());
  }
  PinholeCamera ToCamera() const { return {width, height, fx, fy, cx, cy, min_range_m, max_range_m}; }
};

struct SimParams {
  std::string scene = "scenes/scenario1.yaml";  ///< relative to the config folder, or absolute
  double joint_state_rate_hz = 100.0;
  double status_rate_hz = 10.0;
  double camera_rate_hz = 30.0;
  bool camera_enabled = true;
  std::string camera_id = "wrist";
  std::string depth_encoding = "raw";
  CameraParams camera;
  DepthNoiseParams noise;
  DepthRendererParams renderer;
  ArmDriverParams arm;

  template <class V>
  void Visit(V& v) {
    v("scene", scene, "scene file, relative to the config folder or absolute", config::NonEmpty());
    v("joint_state_rate_hz", joint_state_rate_hz, "JOINT_STATE rate, Hz",
      config::InRange<double>(1.0, 1000.0));
    v("status_rate_hz", status_rate_hz, "ARM_STATUS rate when nothing changes, Hz",
      config::InRange<double>(0.1, 100.0));
    v("camera_rate_hz", camera_rate_hz, "DEPTH_RAW rate, Hz", config::InRange<double>(0.1, 120.0));
    v("camera_enabled", camera_enabled, "render and publish DEPTH_RAW");
    v("camera_id", camera_id, "camera_id in DEPTH_RAW", config::NonEmpty());
    v("depth_encoding", depth_encoding, "DEPTH_RAW encoding", config::OneOf({"raw", "png"}));
    v("camera", camera, "the wrist camera");
    v("noise", noise, "Kinect-like depth noise");
    v("renderer", renderer, "EGL depth renderer");
    v("arm", arm, "arm driver");
  }
};

class SimService {
 public:
  /// renderer may be null (no camera).
  SimService(Bus& bus, const ChannelNames& channels, const robot::RobotModel& robot,
             const Eigen::Isometry3d& X_FC, const Scene& scene, const SimParams& params, Heartbeat& heartbeat,
             DepthRenderer* renderer);

  const ArmDriver& arm() const { return arm_; }
  int64_t contacts() const { return contacts_; }

 private:
  void OnTrajectory(const joint_trajectory_t& msg);
  /// Advances the arm and publishes JOINT_STATE; returns its stamp.
  int64_t StepArm();
  void PublishStatus();
  void CaptureDepth();

  Bus& bus_;
  ChannelNames channels_;
  SimParams params_;
  Heartbeat& heartbeat_;
  ArmDriver arm_;
  ContactChecker contact_checker_;
  Eigen::Isometry3d X_FC_;
  PinholeCamera camera_;
  DepthRenderer* renderer_;
  DepthNoise noise_;
  int8_t last_state_ = -1;
  int64_t last_trajectory_id_ = -1;
  bool contact_ = false;
  std::string contact_description_;
  int64_t contacts_ = 0, frames_ = 0, trajectories_ = 0, rejected_ = 0;
};

}  // namespace frontel::sim
