#pragma once
// Ground-truth safety check of the simulator: does the arm, at a joint
// position, touch the TRUE scene? Bullet collision detection between the
// URDF's link primitives and the scene's triangle meshes.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "frontel/robot/robot_model.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

class ContactChecker {
 public:
  /// `ignored_links` never count (the base stands on the floor).
  ContactChecker(const robot::RobotModel& robot, const Scene& scene,
                 std::vector<std::string> ignored_links = {"base_link"});
  ~ContactChecker();
  ContactChecker(const ContactChecker&) = delete;
  ContactChecker& operator=(const ContactChecker&) = delete;

  /// The (link, scene object) pairs in contact at q, as "link / object".
  std::vector<std::string> Contacts(const Eigen::VectorXd& q);

  /// Where the arm's base stands in the scene's frame W from now on
  /// (identity: the base is W).
  void SetBasePose(const Eigen::Isometry3d& X_WB) { X_WB_ = X_WB; }

 private:
  struct World;
  const robot::RobotModel& robot_;
  Eigen::Isometry3d X_WB_ = Eigen::Isometry3d::Identity();
  std::unique_ptr<World> world_;
};

}  // namespace frontel::sim
