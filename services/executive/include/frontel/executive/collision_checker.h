#pragma once
// Collision checking for planning (FCL): the arm's link primitives (padded)
// against the known fixtures (tables, floor), the COLLISION_MAP octree (where
// occupied and unknown cells are both stored occupied, as FCL takes missing
// nodes for free), and itself (all link pairs but adjacent and allowed ones).
// Links that no joint moves (the base) are left out: they stand where they are.

#include <octomap/OcTree.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/robot/robot_model.h"

namespace frontel::executive {

/// A known fixture: a box in the world.
struct FixtureBox {
  std::string name;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< box centre pose
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          ///< edges, m
};

struct CollisionParams {
  double padding_m = 0.02;  ///< added around every robot primitive
  /// Link pairs never checked against each other (besides parent-child).
  std::vector<std::string> allowed_pairs = {"link_3/link_5", "link_4/link_6", "link_4/camera_bracket",
                                            "link_5/camera_bracket", "link_1/link_3"};

  template <class V>
  void Visit(V& v) {
    v("padding_m", padding_m, "safety margin around the arm, m", config::NonNegative<double>());
    v("allowed_pairs", allowed_pairs, "link pairs 'a/b' not checked for self-collision");
  }
};

class CollisionChecker {
 public:
  CollisionChecker(const robot::RobotModel& robot, const CollisionParams& params);
  ~CollisionChecker();
  CollisionChecker(const CollisionChecker&) = delete;
  CollisionChecker& operator=(const CollisionChecker&) = delete;

  void SetFixtures(const std::vector<FixtureBox>& boxes);
  /// Where the arm's base stands in W from now on (identity until told):
  /// the link poses are X_WB times the model's.
  void SetBasePose(const Eigen::Isometry3d& X_WB);
  /// The octree of the latest COLLISION_MAP (nullptr: none).
  void SetCollisionMap(std::shared_ptr<const octomap::OcTree> tree);

  /// Marks free the octree cells the arm's padded primitives
  /// overlap at any of `configurations`: the arm has been there, so that
  /// space is not an obstacle even where the camera never saw it (a self
  /// filter; without it the unknown space around the arm would hold it in
  /// place). Returns the cells freed. Call before SetCollisionMap.
  size_t FreeCellsOccupiedByArm(octomap::OcTree& tree, const std::vector<Eigen::VectorXd>& configurations);

  /// Marks free every octree cell inside the box [min, max] (space the lab
  /// knows to be empty, such as the robot's own cell). Returns the cells freed.
  static size_t FreeCellsInBox(octomap::OcTree& tree, const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W);

  /// True when q is in collision; `what` (if given) names the pair.
  bool InCollision(const Eigen::VectorXd& q, std::string* what = nullptr);

  /// Checks the straight joint-space segment a -> b at steps of at most
  /// step_rad; returns false (and the pair) at the first collision.
  bool SegmentFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double step_rad,
                   std::string* what = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace frontel::executive
