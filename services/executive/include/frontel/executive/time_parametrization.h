#pragma once
// Time parametrisation of a joint path without ruckig: each segment between
// waypoints is a rest-to-rest move of synchronised per-joint trapezoids (KDL
// VelocityProfile_Trap), every joint starting and ending together, within the
// URDF velocity limits (scaled) and a configured acceleration.

#include <Eigen/Core>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/common/joint_motion.h"
#include "frontel/robot/robot_model.h"

namespace frontel::executive {

struct TimingParams {
  double velocity_scale = 0.5;       ///< fraction of the URDF velocity limits used
  double acceleration_rad_s2 = 2.0;  ///< per joint
  double knot_period_s = 0.05;       ///< knots sampled this often

  template <class V>
  void Visit(V& v) {
    v("velocity_scale", velocity_scale, "fraction of the URDF joint speeds used",
      config::InRange<double>(0.01, 0.98));
    v("acceleration_rad_s2", acceleration_rad_s2, "joint acceleration, rad/s^2", config::Positive<double>());
    v("knot_period_s", knot_period_s, "trajectory knot spacing, s", config::InRange<double>(0.001, 1.0));
  }
};

/// The trajectory through `waypoints` (at least one; the first is where the
/// arm is), stopping at each. Throws std::invalid_argument for a waypoint of
/// the wrong size or outside the limits.
JointTrajectory TimeParametrize(const robot::RobotModel& robot, const std::vector<Eigen::VectorXd>& waypoints,
                                const TimingParams& params, int64_t trajectory_id);

}  // namespace frontel::executive
