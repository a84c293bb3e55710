#include "frontel/executive/time_parametrization.h"

#include <kdl/velocityprofile_trap.hpp>
#include <stdexcept>

namespace frontel::executive {

JointTrajectory TimeParametrize(const robot::RobotModel& robot, const std::vector<Eigen::VectorXd>& waypoints,
                                const TimingParams& params, int64_t trajectory_id) {
  const int n = robot.num_joints();
  if (waypoints.empty()) throw std::invalid_argument("time parametrisation needs at least one waypoint");
  for (size_t w = 0; w < waypoints.size(); ++w) {
    const std::string problem = robot.CheckPosition(waypoints[w]);
    if (!problem.empty()) throw std::invalid_argument("waypoint " + std::to_string(w) + ": " + problem);
  }
  JointTrajectory t{trajectory_id, robot.joint_names(), {}};
  auto add_knot = [&](double time, const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    t.points.push_back({time, q, qd});
  };
  add_knot(0.0, waypoints.front(), Eigen::VectorXd::Zero(n));
  double start = 0;
  for (size_t w = 1; w < waypoints.size(); ++w) {
    std::vector<KDL::VelocityProfile_Trap> profiles;
    double duration = 0;
    for (int i = 0; i < n; ++i) {
      profiles.emplace_back(robot.joints()[i].max_velocity_rad_s * params.velocity_scale,
                            params.acceleration_rad_s2);
      profiles[i].SetProfile(waypoints[w - 1][i], waypoints[w][i]);
      duration = std::max(duration, profiles[i].Duration());
    }
    if (duration <= 0) continue;  // the same waypoint twice
    for (int i = 0; i < n; ++i)
      profiles[i].SetProfileDuration(waypoints[w - 1][i], waypoints[w][i], duration);
    const int steps = std::max(1, static_cast<int>(std::ceil(duration / params.knot_period_s)));
    for (int s = 1; s <= steps; ++s) {
      const double local = duration * s / steps;
      Eigen::VectorXd q(n), qd(n);
      for (int i = 0; i < n; ++i) {
        q[i] = profiles[i].Pos(local);
        qd[i] = s == steps ? 0.0 : profiles[i].Vel(local);
      }
      if (s == steps) q = waypoints[w];
      add_knot(start + local, q, qd);
    }
    start += duration;
  }
  return t;
}

}  // namespace frontel::executive
