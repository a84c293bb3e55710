#pragma once
// The simulated arm controller: takes a time-parametrised joint trajectory
// (ARM_TRAJECTORY), refuses one that breaks the URDF's joint or velocity
// limits or does not start where the arm is, and follows it by cubic Hermite
// interpolation between the knots.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/common/joint_motion.h"
#include "frontel/robot/robot_model.h"

namespace frontel::sim {

struct ArmDriverParams {
  /// Where the arm starts, rad, in URDF joint order: upper arm leaning back,
  /// wrist bent down, so the camera (about 1.45 m high, 0.5 m ahead of the
  /// base) looks 60° down at a table centre 0.85 m ahead, clear of everything.
  std::vector<double> initial_positions_rad = {0.0, -0.3, -0.3, 0.0, 1.64, 0.0};
  double start_tolerance_rad = 0.02;  ///< first knot vs the arm's position
  double velocity_tolerance = 0.02;   ///< fraction over the URDF velocity limits still accepted (rounding)
  double end_velocity_tolerance_rad_s = 1e-3;  ///< the last knot must be at rest
  int samples_per_segment = 16;                ///< interpolant checked at this many points per segment
  double max_check_step_rad = 0.01;            ///< motion is checked for contacts at least this densely

  template <class V>
  void Visit(V& v) {
    v("initial_positions_rad", initial_positions_rad, "start position, rad, URDF joint order");
    v("start_tolerance_rad", start_tolerance_rad, "largest gap between the first knot and the arm, rad",
      config::Positive<double>());
    v("velocity_tolerance", velocity_tolerance, "fraction over the velocity limits accepted",
      config::InRange<double>(0.0, 0.5));
    v("end_velocity_tolerance_rad_s", end_velocity_tolerance_rad_s,
      "the last knot's speed must be below this", config::Positive<double>());
    v("samples_per_segment", samples_per_segment, "interpolant samples checked per segment",
      config::InRange<int>(2, 1000));
    v("max_check_step_rad", max_check_step_rad, "joint step of the contact check along the motion, rad",
      config::Positive<double>());
  }
};

/// What the arm is doing (ARM_STATUS carries it as arm_status_t::STATE_*).
enum class ArmState { kIdle, kMoving, kDone, kRejected, kStopped };

class ArmDriver {
 public:
  /// Throws std::invalid_argument if the initial position breaks the limits.
  ArmDriver(const robot::RobotModel& robot, const ArmDriverParams& params);

  /// Validates `trajectory` and, if it is sound, starts following it at
  /// now_s. Returns "" when accepted, else the reason (state REJECTED).
  std::string Start(const JointTrajectory& trajectory, double now_s);

  /// ARM_STOP: advances the arm to now_s and holds it there (a simulated
  /// arm stops at once; a real one decelerates within its limits). The
  /// running trajectory is abandoned (state kStopped, `why` as the reason).
  /// Returns false, changing nothing, when the arm is not moving.
  bool Stop(double now_s, const std::string& why);

  /// Advances the arm to now_s. Returns the positions passed through since
  /// the previous update, at most max_check_step_rad apart (for contact
  /// checks), the final one included.
  std::vector<Eigen::VectorXd> Update(double now_s);

  const Eigen::VectorXd& position() const { return q_; }
  const Eigen::VectorXd& velocity() const { return qd_; }
  ArmState state() const { return state_; }
  int64_t trajectory_id() const { return trajectory_id_; }
  const std::string& reason() const { return reason_; }
  const robot::RobotModel& robot() const { return robot_; }

  /// Validates without starting: "" or the reason.
  std::string Validate(const JointTrajectory& trajectory) const;

 private:
  struct Knot {
    double t;
    Eigen::VectorXd q;
    Eigen::VectorXd qd;
  };
  std::string Parse(const JointTrajectory& trajectory, std::vector<Knot>* knots) const;
  void Sample(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd) const;

  const robot::RobotModel& robot_;
  ArmDriverParams params_;
  Eigen::VectorXd q_, qd_;
  ArmState state_ = ArmState::kIdle;
  int64_t trajectory_id_ = 0;
  std::string reason_;
  std::vector<Knot> knots_;
  double start_s_ = 0;
  double last_update_s_ = 0;
};

}  // namespace frontel::sim
