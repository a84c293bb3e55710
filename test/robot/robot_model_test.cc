// The Comau SMART SiX URDF through urdfdom -> KDL: forward kinematics against
// poses worked out by hand from the link lengths, limits, link poses.

#include <gtest/gtest.h>

#include <cmath>

#include "frontel/common/system_config.h"
#include "frontel/robot/robot_model.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::robot {
namespace {

constexpr double kPositionTolerance = 1e-9;  // m: exact arithmetic up to rounding
constexpr double kDeg = M_PI / 180;

// Link lengths of the SMART SiX (the URDF's source facts).
constexpr double kShoulderHeight = 0.450, kShoulderOffset = 0.150, kUpperArm = 0.590, kElbowOffset = 0.130,
                 kForearm = 0.647, kFlange = 0.095;


Eigen::VectorXd Q(double q1, double q2, double q3, double q4, double q5, double q6) {
  Eigen::VectorXd q(6);
  q << q1 * kDeg, q2 * kDeg, q3 * kDeg, q4 * kDeg, q5 * kDeg, q6 * kDeg;
  return q;
}

TEST(RobotModel, JointsAndLimitsFromTheUrdf) {
  const RobotModel robot = test::RepositoryRobot();
  ASSERT_EQ(robot.num_joints(), 6);
  EXPECT_EQ(robot.joints()[0].name, "joint_1");
  EXPECT_NEAR(robot.joints()[1].lower_rad, -85 * kDeg, 1e-6);
  EXPECT_NEAR(robot.joints()[1].upper_rad, 155 * kDeg, 1e-6);
  EXPECT_NEAR(robot.joints()[2].upper_rad, 0.0, 1e-6);
  EXPECT_NEAR(robot.joints()[5].upper_rad, 2700 * kDeg, 1e-5);
  EXPECT_NEAR(robot.joints()[3].max_velocity_rad_s, 450 * kDeg, 1e-6);
}

struct FkCase {
  Eigen::VectorXd q;
  Eigen::Vector3d p_WF;      // flange position, by hand
  Eigen::Vector3d x_axis_W;  // flange x axis (the camera's optical axis), by hand
};

TEST(RobotModel, ForwardKinematicsMatchesHandComputedPoses) {
  const RobotModel robot = test::RepositoryRobot();
  const double reach_x = kShoulderOffset + kForearm + kFlange;
  const double top_z = kShoulderHeight + kUpperArm + kElbowOffset;
  const std::vector<FkCase> cases = {
      // Upper arm up, forearm forward.
      {Q(0, 0, 0, 0, 0, 0), {reach_x, 0, top_z}, {1, 0, 0}},
      // Turned 90 degrees about the base.
      {Q(90, 0, 0, 0, 0, 0), {0, reach_x, top_z}, {0, 1, 0}},
      // Upper arm tipped forward to horizontal: forearm points down.
      {Q(0, 90, 0, 0, 0, 0),
       {kShoulderOffset + kUpperArm + kElbowOffset, 0, kShoulderHeight - kForearm - kFlange},
       {0, 0, -1}},
      // Forearm raised to vertical: the elbow offset now points backwards.
      {Q(0, 0, -90, 0, 0, 0),
       {kShoulderOffset - kElbowOffset, 0, kShoulderHeight + kUpperArm + kForearm + kFlange},
       {0, 0, 1}},
      // Wrist bent down 90 degrees.
      {Q(0, 0, 0, 0, 90, 0), {kShoulderOffset + kForearm, 0, top_z - kFlange}, {0, 0, -1}},
      // Forearm roll with the wrist bent: the flange swings sideways.
      {Q(0, 0, 0, 90, 90, 0), {kShoulderOffset + kForearm, kFlange, top_z}, {0, 1, 0}},
      // Flange roll changes nothing of the position or the axis.
      {Q(0, 0, 0, 0, 0, 123), {reach_x, 0, top_z}, {1, 0, 0}},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    const Eigen::Isometry3d X_WF = robot.Flange(cases[i].q);
    EXPECT_LT((X_WF.translation() - cases[i].p_WF).norm(), kPositionTolerance)
        << "case " << i << ": " << X_WF.translation().transpose();
    EXPECT_LT((X_WF.linear().col(0) - cases[i].x_axis_W).norm(), 1e-9) << "case " << i;
  }
}

TEST(RobotModel, LinkPosesFollowTheChain) {
  const RobotModel robot = test::RepositoryRobot();
  const Eigen::VectorXd q = Q(30, 40, -60, 20, 50, 70);
  const auto poses = robot.LinkPoses(q);
  ASSERT_EQ(poses.size(), robot.links().size());
  const Eigen::Isometry3d X_WF = robot.Flange(q);
  bool saw_bracket = false, saw_link2 = false;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto& link = robot.links()[i];
    if (link.link == "link_6" || link.link == "camera_bracket") {
      EXPECT_TRUE(poses[i].isApprox(X_WF, 1e-12)) << link.link;
      saw_bracket |= link.link == "camera_bracket";
    }
    if (link.link == "link_2") {
      // The shoulder turns with joint 1 only; its origin is the joint-2 axis.
      const Eigen::Vector3d expected(kShoulderOffset * std::cos(30 * kDeg),
                                     kShoulderOffset * std::sin(30 * kDeg), kShoulderHeight);
      EXPECT_LT((poses[i].translation() - expected).norm(), kPositionTolerance);
      saw_link2 = true;
    }
    if (link.link == "base_link") {
      EXPECT_TRUE(poses[i].isApprox(Eigen::Isometry3d::Identity()));
    }
  }
  EXPECT_TRUE(saw_bracket);
  EXPECT_TRUE(saw_link2);
  for (const auto& link : robot.links())
    EXPECT_FALSE(link.shapes.empty()) << link.link << " has no collision shape";
}

TEST(RobotModel, CheckPositionNamesTheJoint) {
  const RobotModel robot = test::RepositoryRobot();
  EXPECT_EQ(robot.CheckPosition(Q(0, 0, -90, 0, 0, 0)), "");
  EXPECT_NE(robot.CheckPosition(Q(0, 0, 10, 0, 0, 0)).find("joint_3"), std::string::npos);
  Eigen::VectorXd q = Q(0, 0, -90, 0, 0, 0);
  q[4] = NAN;
  EXPECT_NE(robot.CheckPosition(q).find("joint_5 position is not finite"), std::string::npos);
  EXPECT_NE(robot.CheckPosition(Eigen::VectorXd(3)).find("expected 6"), std::string::npos);
}

TEST(RobotModel, HandEyeLooksAlongTheFlange) {
  const RobotParams params;
  const Eigen::Isometry3d X_FC = params.HandEye();
  EXPECT_TRUE(X_FC.linear().col(2).isApprox(Eigen::Vector3d::UnitX(), 1e-12));   // optical axis
  EXPECT_TRUE(X_FC.linear().col(1).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));  // image down
}

TEST(RobotModel, BadUrdfIsAClearError) {
  EXPECT_THROW(RobotModel::FromUrdfFile("/nonexistent.urdf", "base_link", "link_6"), std::runtime_error);
  EXPECT_THROW(RobotModel::FromUrdfString("<robot name='x'><link name='a'/></robot>", "a", "b"),
               std::runtime_error);
  try {
    RobotModel::FromUrdfString("not xml", "a", "b", "test.urdf");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("test.urdf"), std::string::npos);
  }
}

}  // namespace
}  // namespace frontel::robot
