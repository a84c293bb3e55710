#pragma once
// frontel-sim on the bus: stands in for the robot controller and the wrist
// camera. Follows ARM_TRAJECTORY, publishes JOINT_STATE (100 Hz) and
// ARM_STATUS (on change and 10 Hz), stops on ARM_STOP, never runs a
// trajectory_id twice (docs/arm-driver.md), checks every executed motion against the
// true scene (contacts go out in ARM_STATUS and the heartbeat), and renders
// DEPTH_RAW (30 Hz) from the camera pose X_WB * FK(q) * X_FC. The arm
// stands on a mobile base: BASE_MOVE places it (at once, the arm at rest;
// a repeated move_id is answered, never moved again) and BASE_STATE says
// where it stands (on every change, before every DEPTH_RAW and at the
// status rate), so frontel-sensor poses each frame on the base it was
// taken from.

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/base_move_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/system_config.h"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/sim/arm_driver.h"
#include "frontel/sim/contact_checker.h"
#include "frontel/sim/depth_camera.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

struct SimParams {
  std::string scene = "scenes/scenario1.yaml";  ///< relative to the config folder, or absolute
  double joint_state_rate_hz = 100.0;
  double status_rate_hz = 10.0;
  bool camera_enabled = true;
  std::string camera_id = "wrist";
  std::string depth_encoding = "raw";
  DepthCameraParams camera;  ///< intrinsics, rate, renderer, noise
  ArmDriverParams arm;

  template <class V>
  void Visit(V& v) {
    v("scene", scene, "scene file, relative to the config folder or absolute", config::NonEmpty());
    v("joint_state_rate_hz", joint_state_rate_hz, "JOINT_STATE rate, Hz",
      config::InRange<double>(1.0, 1000.0));
    v("status_rate_hz", status_rate_hz, "ARM_STATUS rate when nothing changes, Hz",
      config::InRange<double>(0.1, 100.0));
    v("camera_enabled", camera_enabled, "render and publish DEPTH_RAW");
    v("camera_id", camera_id, "camera_id in DEPTH_RAW", config::NonEmpty());
    v("depth_encoding", depth_encoding, "DEPTH_RAW encoding", config::OneOf({"raw", "png"}));
    v("camera", camera, "the wrist camera: intrinsics, DEPTH_RAW rate, renderer, noise");
    v("arm", arm, "arm driver");
  }
};

class SimService {
 public:
  /// camera may be null (no DEPTH_RAW).
  SimService(Bus& bus, const ChannelNames& channels, const robot::RobotModel& robot,
             const Eigen::Isometry3d& X_FC, const Scene& scene, const SimParams& params, Heartbeat& heartbeat,
             SimDepthCamera* camera);

  const ArmDriver& arm() const { return arm_; }
  int64_t contacts() const { return contacts_; }
  /// Where the base stands in W.
  const Eigen::Isometry3d& base_pose() const { return X_WB_; }

 private:
  void OnTrajectory(const joint_trajectory_t& msg);
  void OnStop(const arm_stop_t& msg);
  void OnBaseMove(const base_move_t& msg);
  /// BASE_STATE as of `utime`.
  void PublishBaseState(int64_t utime);
  void Remember(const arm_status_t& status);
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
  SimDepthCamera* camera_;
  std::optional<ArmState> last_state_;
  int64_t last_trajectory_id_ = -1;
  bool contact_ = false;
  std::string contact_description_;
  // The base: where it stands since when, and the last BASE_MOVE handled.
  Eigen::Isometry3d X_WB_ = Eigen::Isometry3d::Identity();
  int64_t base_since_utime_ = 0;
  base_state_t base_state_{};
  std::map<int64_t, base_state_t> base_moves_;  ///< every move handled (a repeat is answered with it)
  int64_t base_moves_done_ = 0, base_moves_rejected_ = 0;
  int64_t contacts_ = 0, frames_ = 0, trajectories_ = 0, rejected_ = 0, repeats_ = 0, stops_ = 0;
  /// The last status of each trajectory id received (the newest
  /// kRememberedTrajectories): a repeat is answered with it, never run again.
  static constexpr size_t kRememberedTrajectories = 1024;
  std::map<int64_t, arm_status_t> known_;
  std::deque<int64_t> known_order_;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the counters above
};

}  // namespace frontel::sim
