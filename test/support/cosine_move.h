#pragma once
// A trajectory message for tests: from -> to along a cosine profile (rest at
// both ends), knots every 0.1 s. Header-only so only the tests that link
// frontel::robot and frontel::bus include it.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/joint_motion.h"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/robot/robot_model.h"

namespace frontel::test {

inline joint_trajectory_t CosineMove(const robot::RobotModel& robot, const Eigen::VectorXd& from,
                                     const Eigen::VectorXd& to, double duration, int64_t id) {
  JointTrajectory t{id, robot.joint_names(), {}};
  const int knots = static_cast<int>(std::ceil(duration / 0.1)) + 1;
  for (int k = 0; k < knots; ++k) {
    const double s = static_cast<double>(k) / (knots - 1);
    t.points.push_back({s * duration, from + (to - from) * (0.5 - 0.5 * std::cos(M_PI * s)),
                        (to - from) * 0.5 * M_PI * std::sin(M_PI * s) / duration});
  }
  joint_trajectory_t m = TrajectoryToLcm(t);
  m.utime = NowUtime();
  return m;
}

}  // namespace frontel::test
