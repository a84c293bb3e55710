#include "frontel/executive/planner.h"

#include <algorithm>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateProjections.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include "frontel/common/time.h"

namespace frontel::executive {
namespace ob = ompl::base;
namespace og = ompl::geometric;
namespace {

// The joint space. RealVectorStateSpace's default projection is a random one
// orthonormalised through Eigen's SVD, whose code OMPL and KDL both carry on two
// Eigen layouts (kdl_linkage.h): with KDL loaded first, OMPL would run KDL's.
// RRT-Connect projects nothing, so the first two joints serve (one on a
// one-joint arm), and no SVD runs.
class JointSpace : public ob::RealVectorStateSpace {
 public:
  using RealVectorStateSpace::RealVectorStateSpace;
  void registerProjections() override {
    std::vector<unsigned> joints = {0, 1};
    joints.resize(std::min<size_t>(joints.size(), getDimension()));
    registerDefaultProjection(std::make_shared<ob::RealVectorOrthogonalProjectionEvaluator>(this, joints));
  }
};

}  // namespace

Planner::Planner(const robot::RobotModel& robot, CollisionChecker& checker, const PlannerParams& params)
    : robot_(robot), checker_(checker), params_(params) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
}

PlanResult Planner::Plan(const Eigen::VectorXd& start, const std::vector<Eigen::VectorXd>& goals) {
  PlanResult result;
  const Stopwatch clock;
  const int n = robot_.num_joints();
  std::string why;
  if (checker_.InCollision(start, &why)) {
    result.failure = "start in collision: " + why;
    return result;
  }
  auto space = std::make_shared<JointSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (int i = 0; i < n; ++i) {
    const auto& j = robot_.joints()[i];
    // Joint 6 turns endlessly in practice: planning within ±π keeps the tree small.
    const double lo = i == n - 1 ? std::max(j.lower_rad, -M_PI) : j.lower_rad;
    const double hi = i == n - 1 ? std::min(j.upper_rad, M_PI) : j.upper_rad;
    bounds.setLow(i, std::min(lo, start[i]));
    bounds.setHigh(i, std::max(hi, start[i]));
  }
  space->setBounds(bounds);
  og::SimpleSetup setup(space);
  setup.setStateValidityChecker([&](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    return !checker_.InCollision(Eigen::Map<const Eigen::VectorXd>(v->values, n));
  });
  setup.getSpaceInformation()->setStateValidityCheckingResolution(params_.edge_resolution);

  auto goal_states = std::make_shared<ob::GoalStates>(setup.getSpaceInformation());
  std::vector<int> goal_ids;
  std::string rejected;
  for (size_t g = 0; g < goals.size(); ++g) {
    if (checker_.InCollision(goals[g], &why)) {
      if (rejected.empty()) rejected = "goal " + std::to_string(g) + " in collision: " + why;
      continue;
    }
    bool inside = true;
    for (int i = 0; i < n; ++i) inside &= goals[g][i] >= bounds.low[i] && goals[g][i] <= bounds.high[i];
    if (!inside) continue;
    ob::ScopedState<> state(space);
    for (int i = 0; i < n; ++i) state[i] = goals[g][i];
    goal_states->addState(state);
    goal_ids.push_back(static_cast<int>(g));
  }
  if (goal_ids.empty()) {
    result.failure = rejected.empty() ? "no goal within the planning bounds" : rejected;
    result.planning_s = clock.ElapsedSeconds();
    return result;
  }
  ob::ScopedState<> from(space);
  for (int i = 0; i < n; ++i) from[i] = start[i];
  setup.setStartState(from);
  setup.setGoal(goal_states);
  setup.setPlanner(std::make_shared<og::RRTConnect>(setup.getSpaceInformation()));
  const ob::PlannerStatus status = setup.solve(params_.time_limit_s);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    result.failure =
        "no exact path within " + std::to_string(params_.time_limit_s) + " s (" + status.asString() + ")";
    result.planning_s = clock.ElapsedSeconds();
    return result;
  }
  if (params_.simplify) setup.simplifySolution();
  const og::PathGeometric& path = setup.getSolutionPath();
  for (size_t k = 0; k < path.getStateCount(); ++k) {
    const auto* v = path.getState(k)->as<ob::RealVectorStateSpace::StateType>();
    result.path.emplace_back(Eigen::Map<const Eigen::VectorXd>(v->values, n));
  }
  // Dense re-check: OMPL's resolution is relative; this one is in radians.
  for (size_t k = 1; k < result.path.size(); ++k) {
    if (!checker_.SegmentFree(result.path[k - 1], result.path[k], params_.check_step_rad, &why)) {
      result.failure = "path failed the dense re-check: " + why;
      result.path.clear();
      result.planning_s = clock.ElapsedSeconds();
      return result;
    }
  }
  double best = 1e300;
  for (size_t g = 0; g < goal_ids.size(); ++g) {
    const double d = (goals[goal_ids[g]] - result.path.back()).norm();
    if (d < best) {
      best = d;
      result.goal_index = goal_ids[g];
    }
  }
  result.path.back() = goals[result.goal_index];
  result.planning_s = clock.ElapsedSeconds();
  return result;
}

}  // namespace frontel::executive
