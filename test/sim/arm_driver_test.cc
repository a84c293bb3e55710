// The simulated arm: trajectories over the limits are refused with the
// reason, sound ones are followed, and the ground-truth contact check sees
// the arm touch a table; a stop holds the arm where it is.

#include <gtest/gtest.h>

#include <cmath>

#include "frontel/common/system_config.h"
#include "frontel/sim/arm_driver.h"
#include "frontel/sim/contact_checker.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::sim {
namespace {

/// A rest-to-rest move from `from` to `to` over `duration` s, as knots every
/// 0.1 s on a smooth (cosine) profile.
JointTrajectory Move(const robot::RobotModel& robot, const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                     double duration, int64_t id = 1) {
  JointTrajectory t{id, robot.joint_names(), {}};
  const int knots = std::max(2, static_cast<int>(std::ceil(duration / 0.1)) + 1);
  for (int k = 0; k < knots; ++k) {
    const double s = static_cast<double>(k) / (knots - 1);
    const double shape = 0.5 - 0.5 * std::cos(M_PI * s);
    const double shape_rate = 0.5 * M_PI * std::sin(M_PI * s) / duration;
    t.points.push_back({s * duration, from + (to - from) * shape, (to - from) * shape_rate});
  }
  return t;
}

Eigen::VectorXd Start(const ArmDriverParams& params) {
  return Eigen::Map<const Eigen::VectorXd>(params.initial_positions_rad.data(),
                                           params.initial_positions_rad.size());
}

TEST(ArmDriver, FollowsASoundTrajectory) {
  const auto robot = test::RepositoryRobot();
  const ArmDriverParams params;
  ArmDriver arm(robot, params);
  EXPECT_EQ(arm.state(), ArmState::kIdle);
  const Eigen::VectorXd from = Start(params);
  Eigen::VectorXd to = from;
  to[0] += 0.5;
  to[2] += 0.3;
  ASSERT_EQ(arm.Start(Move(robot, from, to, 1.0), 10.0), "");
  EXPECT_EQ(arm.state(), ArmState::kMoving);
  arm.Update(10.5);
  EXPECT_NEAR(arm.position()[0], from[0] + 0.25, 1e-3);  // half way on a symmetric profile
  EXPECT_GT(arm.velocity()[0], 0.5);
  const auto passed = arm.Update(11.2);
  EXPECT_EQ(arm.state(), ArmState::kDone);
  EXPECT_LT((arm.position() - to).norm(), 1e-12);
  EXPECT_EQ(arm.velocity().norm(), 0);
  for (size_t i = 1; i < passed.size(); ++i) {
    EXPECT_LE((passed[i] - passed[i - 1]).cwiseAbs().maxCoeff(), params.max_check_step_rad + 1e-9);
  }
}

TEST(ArmDriver, RefusesTrajectoriesOverTheLimits) {
  const auto robot = test::RepositoryRobot();
  const ArmDriverParams params;
  ArmDriver arm(robot, params);
  const Eigen::VectorXd from = Start(params);

  Eigen::VectorXd fast = from;
  fast[1] += 1.5;  // 1.5 rad in 0.5 s: peaks near 4.7 rad/s, over joint_2's 2.79 rad/s
  std::string why = arm.Start(Move(robot, from, fast, 0.5), 0);
  EXPECT_NE(why.find("joint_2 velocity"), std::string::npos) << why;
  EXPECT_EQ(arm.state(), ArmState::kRejected);

  Eigen::VectorXd beyond = from;
  beyond[2] = 0.2;  // joint_3 stops at 0
  why = arm.Validate(Move(robot, from, beyond, 3.0));
  EXPECT_NE(why.find("joint_3 position"), std::string::npos) << why;

  Eigen::VectorXd elsewhere = from;
  elsewhere[0] += 0.3;
  why = arm.Validate(Move(robot, elsewhere, from, 3.0));
  EXPECT_NE(why.find("first point"), std::string::npos) << why;

  auto t = Move(robot, from, from, 1.0);
  t.points[3].time_from_start_s = t.points[2].time_from_start_s;
  EXPECT_NE(arm.Validate(t).find("increasing"), std::string::npos);

  t = Move(robot, from, from, 1.0);
  t.joint_names[4] = "elbow";
  EXPECT_NE(arm.Validate(t).find("lacks joint joint_5"), std::string::npos);

  t = Move(robot, from, from, 1.0);
  t.points.back().velocities[0] = 0.5;
  EXPECT_NE(arm.Validate(t).find("rest"), std::string::npos);

  t = Move(robot, from, from, 1.0);
  t.points[2].positions[1] = NAN;
  EXPECT_NE(arm.Validate(t).find("not finite"), std::string::npos);

  t = Move(robot, from, from, 1.0);
  t.points[1].positions.conservativeResize(5);
  EXPECT_NE(arm.Validate(t).find("point 1 has 5 joints"), std::string::npos) << arm.Validate(t);
}

TEST(ArmDriver, ReordersJointsByName) {
  const auto robot = test::RepositoryRobot();
  const ArmDriverParams params;
  ArmDriver arm(robot, params);
  const Eigen::VectorXd from = Start(params);
  Eigen::VectorXd to = from;
  to[5] += 1.0;
  auto t = Move(robot, from, to, 2.0);
  std::reverse(t.joint_names.begin(), t.joint_names.end());
  for (auto& p : t.points) {
    p.positions.reverseInPlace();
    p.velocities.reverseInPlace();
  }
  ASSERT_EQ(arm.Start(t, 0), "");
  arm.Update(5);
  EXPECT_NEAR(arm.position()[5], to[5], 1e-12);
}

Mesh Box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

TEST(ContactChecker, SeesTheArmTouchATable) {
  const auto robot = test::RepositoryRobot();
  Scene scene;
  SceneObject table;
  table.name = "table_1";
  table.is_table = true;
  table.mesh = Box({-0.4f, -0.5f, -0.04f}, {0.4f, 0.5f, 0.0f});
  table.X_WO.translation() = Eigen::Vector3d(1.0, 0.0, 0.75);  // top at 0.75 m, 0.6-1.4 m ahead
  scene.objects.push_back(table);
  ContactChecker checker(robot, scene);

  const ArmDriverParams params;
  EXPECT_TRUE(checker.Contacts(Start(params)).empty()) << "the start position must be clear of the table";
  // Wrist bent straight down with the upper arm leaned forward: the flange
  // and camera bracket go through the table top.
  Eigen::VectorXd down(6);
  down << 0, 1.2, -0.6, 0, 1.2, 0;
  const Eigen::Vector3d flange = robot.Flange(down).translation();
  ASSERT_LT(flange.z(), 0.75) << "test pose should reach below the table top: " << flange.transpose();
  const auto contacts = checker.Contacts(down);
  ASSERT_FALSE(contacts.empty());
  bool named = false;
  for (const auto& c : contacts) named |= c.find("table_1") != std::string::npos;
  EXPECT_TRUE(named);
}

TEST(ArmDriver, StopHoldsTheArmWhereItIs) {
  const auto robot = test::RepositoryRobot();
  const ArmDriverParams params;
  ArmDriver arm(robot, params);
  const Eigen::VectorXd from = Start(params);
  Eigen::VectorXd to = from;
  to[0] += 0.5;
  EXPECT_FALSE(arm.Stop(0.0, "nothing runs")) << "a stop of an idle arm changes nothing";
  EXPECT_EQ(arm.state(), ArmState::kIdle);
  ASSERT_EQ(arm.Start(Move(robot, from, to, 1.0), 10.0), "");
  ASSERT_TRUE(arm.Stop(10.5, "operator"));
  EXPECT_EQ(arm.state(), ArmState::kStopped);
  EXPECT_EQ(arm.reason(), "operator");
  EXPECT_NEAR(arm.position()[0], from[0] + 0.25, 1e-3);  // where the trajectory had brought it
  EXPECT_EQ(arm.velocity().norm(), 0);
  const Eigen::VectorXd held = arm.position();
  arm.Update(12.0);  // past the abandoned trajectory's end
  EXPECT_EQ(arm.position(), held);
  EXPECT_FALSE(arm.Stop(12.5, "again"));
  // A new trajectory from where it stopped is accepted.
  EXPECT_EQ(arm.Start(Move(robot, held, from, 1.0), 13.0), "");
  arm.Update(14.5);
  EXPECT_EQ(arm.state(), ArmState::kDone);
  EXPECT_LT((arm.position() - from).norm(), 1e-12);
}

}  // namespace
}  // namespace frontel::sim
