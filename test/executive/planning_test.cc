// Collision checking and planning for the executive: fixtures, self
// collision and the collision map block; RRT-Connect finds paths that the
// dense re-check, the simulated arm driver and the simulator's ground-truth
// contact check all accept.

#include <gtest/gtest.h>

#include "frontel/common/geometry.h"
#include "frontel/common/system_config.h"
#include "frontel/executive/collision_checker.h"
#include "frontel/executive/ik.h"
#include "frontel/executive/planner.h"
#include "frontel/executive/time_parametrization.h"
#include "frontel/sim/arm_driver.h"
#include "frontel/sim/contact_checker.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {


/// Scenario 1's two tables (0.75 m high) and the floor as boxes.
std::vector<FixtureBox> Tables() {
  auto box = [](std::string name, Eigen::Vector3d center, Eigen::Vector3d size) {
    FixtureBox b;
    b.name = std::move(name);
    b.X_WB.translation() = center;
    b.size = size;
    return b;
  };
  return {box("table_front", {0.85, 0, 0.375}, {0.5, 1.0, 0.75}),
          box("table_left", {0.1, 0.85, 0.375}, {1.0, 0.5, 0.75}), box("floor", {0, 0, -0.05}, {4, 4, 0.1})};
}

sim::Mesh BoxMesh(const FixtureBox& b) {
  sim::Mesh m;
  const Eigen::Vector3d h = b.size / 2;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back(
        (b.X_WB * Eigen::Vector3d(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z()))
            .cast<float>());
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

Eigen::VectorXd Start() {
  const sim::ArmDriverParams p;
  return Eigen::Map<const Eigen::VectorXd>(p.initial_positions_rad.data(), 6);
}

TEST(CollisionChecker, FixturesAndSelfCollisionBlock) {
  const auto robot = test::RepositoryRobot();
  CollisionChecker checker(robot, CollisionParams());
  checker.SetFixtures(Tables());
  std::string what;
  EXPECT_FALSE(checker.InCollision(Start(), &what)) << what;
  Eigen::VectorXd into_table(6);
  into_table << 0, 1.2, -0.6, 0, 1.2, 0;
  EXPECT_TRUE(checker.InCollision(into_table, &what));
  EXPECT_NE(what.find("table_front"), std::string::npos) << what;
  Eigen::VectorXd folded(6);
  folded << 0, -0.3, -2.95, 0, 0, 0;  // forearm folded back onto the upper arm
  EXPECT_TRUE(checker.InCollision(folded, &what));
  EXPECT_NE(what.find("link_"), std::string::npos) << what;
}

TEST(CollisionChecker, UnknownSpaceInTheCollisionMapBlocks) {
  const auto robot = test::RepositoryRobot();
  const robot::RobotParams robot_params;
  CollisionChecker checker(robot, CollisionParams());
  // The tsdf stores unknown cells as occupied; a 20 cm block of them where the camera is.
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  const Eigen::Vector3d camera = (robot.Flange(Start()) * robot_params.HandEye()).translation();
  for (double x = -0.1; x <= 0.1; x += 0.05) {
    for (double y = -0.1; y <= 0.1; y += 0.05) {
      for (double z = -0.1; z <= 0.1; z += 0.05)
        tree->updateNode(camera.x() + x, camera.y() + y, camera.z() + z, true);
    }
  }
  checker.SetCollisionMap(tree);
  std::string what;
  EXPECT_TRUE(checker.InCollision(Start(), &what));
  EXPECT_NE(what.find("collision map"), std::string::npos) << what;
  Planner planner(robot, checker, PlannerParams());
  Eigen::VectorXd elsewhere = Start();
  elsewhere[0] += 0.8;
  const PlanResult result = planner.Plan(elsewhere, {Start()});
  EXPECT_TRUE(result.path.empty());
  EXPECT_NE(result.failure.find("goal 0 in collision"), std::string::npos) << result.failure;
  checker.SetCollisionMap(nullptr);
  EXPECT_FALSE(checker.InCollision(Start()));
}

TEST(Planner, PathsPassTheDenseCheckTheDriverAndTheGroundTruth) {
  const auto robot = test::RepositoryRobot();
  const robot::RobotParams robot_params;
  CollisionChecker checker(robot, CollisionParams());
  checker.SetFixtures(Tables());
  PlannerParams planner_params;
  planner_params.time_limit_s = 5.0;
  Planner planner(robot, checker, planner_params);
  // A view of the left table's bowl from above-right: IK gives the goals.
  InverseKinematics ik(robot, robot_params.HandEye(), IkParams());
  const Eigen::Vector3d bowl(0.2, 0.85, 0.78);
  const Eigen::Isometry3d X_WC = LookAt(bowl + Eigen::Vector3d(0.45, -0.3, 0.55), bowl);
  const auto goals = ik.Solve(X_WC, Start());
  ASSERT_FALSE(goals.empty());
  const PlanResult result = planner.Plan(Start(), goals);
  ASSERT_FALSE(result.path.empty()) << result.failure;
  EXPECT_EQ(result.path.front(), Start());
  EXPECT_EQ(result.path.back(), goals[result.goal_index]);

  const JointTrajectory trajectory = TimeParametrize(robot, result.path, TimingParams(), 1);
  sim::ArmDriver driver(robot, sim::ArmDriverParams());
  EXPECT_EQ(driver.Validate(trajectory), "");

  // The simulator's Bullet check of the true (same) tables agrees: no contact.
  sim::Scene scene;
  for (const auto& box : Tables()) {
    sim::SceneObject object;
    object.name = box.name;
    object.mesh = BoxMesh(box);
    scene.objects.push_back(object);
  }
  sim::ContactChecker ground_truth(robot, scene);
  ASSERT_EQ(driver.Start(trajectory, 0.0), "");
  for (double t = 0; t <= trajectory.Duration() + 0.05; t += 0.05) {
    for (const auto& q : driver.Update(t)) {
      const auto contacts = ground_truth.Contacts(q);
      ASSERT_TRUE(contacts.empty()) << "at t = " << t << ": " << contacts.front();
    }
  }
}

}  // namespace
}  // namespace frontel::executive
