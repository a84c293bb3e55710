#pragma once
// Joint-space motion planning: OMPL RRT-Connect from the current state to
// any of a set of goal states (all IK solutions of a view), exact solutions
// only, simplified, then re-checked densely (a joint step fine enough for
// 5 cm cells). Joint 6 is planned within ±π.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/executive/collision_checker.h"

namespace frontel::executive {

struct PlannerParams {
  double time_limit_s = 2.0;       ///< per planning request
  double check_step_rad = 0.01;    ///< dense re-check step (about 1 cm at the arm's reach)
  double edge_resolution = 0.005;  ///< OMPL motion check step, fraction of the state space extent
  bool simplify = true;

  template <class V>
  void Visit(V& v) {
    v("time_limit_s", time_limit_s, "RRT-Connect time per request, s", config::Positive<double>());
    v("check_step_rad", check_step_rad, "dense path re-check step, rad", config::Positive<double>());
    v("edge_resolution", edge_resolution, "OMPL motion validation step, fraction of the space extent",
      config::InRange<double>(1e-5, 0.5));
    v("simplify", simplify, "shorten and smooth the path");
  }
};

struct PlanResult {
  std::vector<Eigen::VectorXd> path;  ///< waypoints, start first; empty if none
  int goal_index = -1;                ///< which goal it reaches
  double planning_s = 0;
  std::string failure;  ///< why not, when empty
};

class Planner {
 public:
  Planner(const robot::RobotModel& robot, CollisionChecker& checker, const PlannerParams& params);

  /// Plans from `start` to the first reachable of `goals`. Goals in
  /// collision are dropped first (their reason kept for the failure text).
  PlanResult Plan(const Eigen::VectorXd& start, const std::vector<Eigen::VectorXd>& goals);

 private:
  const robot::RobotModel& robot_;
  CollisionChecker& checker_;
  PlannerParams params_;
};

}  // namespace frontel::executive
