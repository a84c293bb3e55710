#include "frontel/executive/arm_motion.h"

#include <octomap/OcTree.h>

#include "frontel/common/time.h"

namespace frontel::executive {

ArmMotion::ArmMotion(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC,
                     const std::vector<FixtureBox>& fixtures, std::vector<FreeBox> known_free, const IkParams& ik,
                     const CollisionParams& collision, const PlannerParams& planner)
    : known_free_(std::move(known_free)),
      check_step_rad_(planner.check_step_rad),
      ik_(robot, X_FC, ik),
      checker_(robot, collision),
      planner_(robot, checker_, planner) {
  checker_.SetFixtures(fixtures);
}

MotionAttempt ArmMotion::PlanTo(const Eigen::VectorXd& q0, const Eigen::Isometry3d& X_WC) {
  MotionAttempt attempt;
  const Stopwatch ik_clock;
  const auto solutions = ik_.Solve(X_WB_.inverse() * X_WC, q0);
  attempt.ik_s = ik_clock.ElapsedSeconds();
  if (solutions.empty()) {
    attempt.failure = "no IK solution";
    return attempt;
  }
  PlanResult plan = planner_.Plan(q0, solutions);
  attempt.planning_s = plan.planning_s;
  attempt.path = std::move(plan.path);
  attempt.failure = std::move(plan.failure);
  return attempt;
}

MotionAttempt ArmMotion::PlanToJoints(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) {
  MotionAttempt attempt;
  PlanResult plan = planner_.Plan(q0, {goal});
  attempt.planning_s = plan.planning_s;
  attempt.path = std::move(plan.path);
  attempt.failure = std::move(plan.failure);
  return attempt;
}

bool ArmMotion::Reachable(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd& q0) {
  // Only the closed form proves a pose unreachable whatever the arm's state;
  // the numeric solver's restarts start from q0, so it may find later what it misses now.
  if (!ik_.analytic()) return true;
  return !ik_.Solve(X_WB_.inverse() * X_WC, q0).empty();
}

std::string ArmMotion::StraightMoveBlocked(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) {
  std::string why;
  if (!checker_.SegmentFree(q0, goal, check_step_rad_, &why)) return why.empty() ? "in collision" : why;
  return "";
}

size_t ArmMotion::UseCollisionMap(std::shared_ptr<octomap::OcTree> tree) {
  if (!tree) {
    checker_.SetCollisionMap(nullptr);
    return 0;
  }
  size_t freed = 0;
  for (size_t i = 0; i < arm_configurations_.size();) {
    // The configurations of one base together.
    std::vector<Eigen::VectorXd> on_base;
    const Eigen::Isometry3d& X_WB = arm_configurations_[i].first;
    for (; i < arm_configurations_.size() && arm_configurations_[i].first.matrix() == X_WB.matrix(); ++i) {
      on_base.push_back(arm_configurations_[i].second);
    }
    checker_.SetBasePose(X_WB);
    freed += checker_.FreeCellsOccupiedByArm(*tree, on_base);
  }
  checker_.SetBasePose(X_WB_);
  for (const auto& box : known_free_) freed += CollisionChecker::FreeCellsInBox(*tree, box.min_W, box.max_W);
  checker_.SetCollisionMap(std::move(tree));
  return freed;
}

void ArmMotion::ArmWasAt(const Eigen::VectorXd& q) { arm_configurations_.emplace_back(X_WB_, q); }

void ArmMotion::SetBasePose(const Eigen::Isometry3d& X_WB) {
  X_WB_ = X_WB;
  checker_.SetBasePose(X_WB);
}

}  // namespace frontel::executive
