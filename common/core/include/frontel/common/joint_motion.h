#pragma once
// Joint states and joint trajectories as the algorithms see them (the sensor's
// poser, the executive's time parametrisation, the simulated arm). The bus
// carries them as joint_state_t and joint_trajectory_t; lcm_conversions.h
// converts and checks the message's sizes.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace frontel {

/// One measurement of named joints; position/velocity in `names` order.
struct JointStates {
  int64_t utime = 0;  ///< measurement time on the robot clock, µs
  std::vector<std::string> names;
  Eigen::VectorXd position;  ///< rad or m
  Eigen::VectorXd velocity;  ///< rad/s or m/s
};

struct JointTrajectoryPoint {
  double time_from_start_s = 0;
  Eigen::VectorXd positions;   ///< in the trajectory's joint order
  Eigen::VectorXd velocities;
};

/// A time-parametrised joint trajectory: knots with increasing times.
struct JointTrajectory {
  int64_t id = 0;  ///< unique per trajectory; the arm's status names it
  std::vector<std::string> joint_names;
  std::vector<JointTrajectoryPoint> points;

  /// Time of the last knot, s (0 without knots).
  double Duration() const { return points.empty() ? 0.0 : points.back().time_from_start_s; }
};

}  // namespace frontel
