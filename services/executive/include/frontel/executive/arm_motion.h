#pragma once
// The NBV loop's real PlanPort: IK for the camera pose (in the base frame:
// X_BC = X_WB^-1 X_WC, the base where SetBasePose put it), then RRT-Connect
// through space known to be free (the fixtures, the arm itself and the
// latest collision map, with the cells the arm has occupied and the task's
// known-free boxes freed in it).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "frontel/executive/collision_checker.h"
#include "frontel/executive/ik.h"
#include "frontel/executive/nbv_ports.h"
#include "frontel/executive/planner.h"
#include "frontel/executive/task_spec.h"
#include "frontel/robot/robot_model.h"

namespace frontel::executive {

class ArmMotion final : public PlanPort {
 public:
  /// X_FC: the camera on the flange (hand-eye). The robot model must outlive this.
  ArmMotion(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC, const std::vector<FixtureBox>& fixtures,
            std::vector<FreeBox> known_free, const IkParams& ik, const CollisionParams& collision,
            const PlannerParams& planner);

  MotionAttempt PlanTo(const Eigen::VectorXd& q0, const Eigen::Isometry3d& X_WC) override;
  MotionAttempt PlanToJoints(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) override;
  bool Reachable(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd& q0) override;
  std::string StraightMoveBlocked(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) override;
  size_t UseCollisionMap(std::shared_ptr<octomap::OcTree> tree) override;
  void ArmWasAt(const Eigen::VectorXd& q) override;
  void SetBasePose(const Eigen::Isometry3d& X_WB) override;

 private:
  Eigen::Isometry3d X_WB_ = Eigen::Isometry3d::Identity();
  std::vector<FreeBox> known_free_;
  double check_step_rad_;
  InverseKinematics ik_;
  CollisionChecker checker_;
  Planner planner_;
  // Where the arm has been (self filter), by the base it stood on.
  std::vector<std::pair<Eigen::Isometry3d, Eigen::VectorXd>> arm_configurations_;
};

}  // namespace frontel::executive
