// The executive's motion pieces: IK round trips on the SMART SiX, and time
// parametrised trajectories that the simulated arm driver accepts.

#include <gtest/gtest.h>

#include <random>

#include "frontel/common/system_config.h"
#include "frontel/executive/ik.h"
#include "frontel/executive/kdl_linkage.h"
#include "frontel/executive/time_parametrization.h"
#include "frontel/sim/arm_driver.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

constexpr int kIkSamples = 100;
constexpr double kIkSuccessRate = 0.97;

struct Arm {
  robot::RobotModel robot;
  Eigen::Isometry3d X_FC;
};

Arm Comau() { return {test::RepositoryRobot(), test::RepositoryRobotParams().HandEye()}; }

/// Random joint positions within the limits (joint 1 stops at ±170°), in the part of the range where views
/// are taken, away from the wrist singularity.
Eigen::VectorXd RandomQ(std::mt19937& random) {
  auto u = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(random); };
  Eigen::VectorXd q(6);
  q << u(-2.9, 2.9), u(-0.6, 1.3), u(-2.2, -0.1), u(-M_PI, M_PI), u(0.2, 2.0) * (u(0, 1) < 0.5 ? -1 : 1),
      u(-M_PI, M_PI);
  return q;
}

// The executive's link line loads KDL ahead of OMPL, so KDL's solver runs its
// own Eigen SVD code (kdl_linkage_test shows the other order failing).
TEST(InverseKinematics, KdlRunsItsOwnEigenSvdCode) { EXPECT_EQ(KdlSvdLinkageProblem(), ""); }

TEST(InverseKinematics, NumericSolverRoundTripsCameraPoses) {
  const Arm arm = Comau();
  IkParams params;
  params.method = "numeric";
  params.time_budget_s = 0.05;
  InverseKinematics ik(arm.robot, arm.X_FC, params);
  std::mt19937 random(3);
  int solved = 0;
  for (int s = 0; s < kIkSamples; ++s) {
    const Eigen::VectorXd q_true = RandomQ(random);
    const Eigen::Isometry3d X_WC = arm.robot.Flange(q_true) * arm.X_FC;
    const Eigen::VectorXd q_now = RandomQ(random);
    const auto solutions = ik.Solve(X_WC, q_now);
    if (!solutions.empty()) ++solved;
    for (size_t k = 0; k < solutions.size(); ++k) {
      EXPECT_EQ(arm.robot.CheckPosition(solutions[k]), "");
      const Eigen::Isometry3d X = arm.robot.Flange(solutions[k]) * arm.X_FC;
      EXPECT_LT((X.translation() - X_WC.translation()).norm(), 2e-4);
      if (k > 0) {
        EXPECT_LE((solutions[k - 1] - q_now).norm(), (solutions[k] - q_now).norm());
      }
    }
  }
  EXPECT_GE(solved, static_cast<int>(kIkSuccessRate * kIkSamples)) << solved << " of " << kIkSamples;
}

TEST(InverseKinematics, ClosedFormFindsTheOriginalAmongAllBranches) {
  const Arm arm = Comau();
  InverseKinematics ik(arm.robot, arm.X_FC, IkParams());
  ASSERT_TRUE(ik.analytic()) << "the SMART SiX is ortho-parallel with a spherical wrist";
  std::mt19937 random(5);
  for (int s = 0; s < kIkSamples; ++s) {
    const Eigen::VectorXd q_true = RandomQ(random);
    const auto solutions = ik.Solve(arm.robot.Flange(q_true) * arm.X_FC, q_true);
    ASSERT_FALSE(solutions.empty()) << "sample " << s;
    EXPECT_LT((solutions.front() - q_true).cwiseAbs().maxCoeff(), 1e-6) << "sample " << s;
  }
}

TEST(InverseKinematics, EveryClosedFormBranchIsExact) {
  const Arm arm = Comau();
  InverseKinematics ik(arm.robot, arm.X_FC, IkParams());
  std::mt19937 random(9);
  int agree = 0;
  for (int s = 0; s < 10; ++s) {
    const Eigen::VectorXd q_true = RandomQ(random);
    const Eigen::Isometry3d X_WF = arm.robot.Flange(q_true);
    for (const auto& q : ik.AnalyticBranches(X_WF, q_true)) {
      const Eigen::Isometry3d X = arm.robot.Flange(q);
      EXPECT_LT((X.translation() - X_WF.translation()).norm(), 1e-9);
      EXPECT_LT(Eigen::AngleAxisd(X.linear().transpose() * X_WF.linear()).angle(), 1e-9);
      ++agree;
    }
  }
  EXPECT_GE(agree, 60) << "most poses should have 8 (or at least 6) exact branches";
}

TEST(InverseKinematics, UnreachablePoseHasNoSolution) {
  const Arm arm = Comau();
  InverseKinematics ik(arm.robot, arm.X_FC, IkParams());
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0, 0.5);
  EXPECT_TRUE(ik.Solve(far, Eigen::VectorXd::Zero(6)).empty());
}

TEST(TimeParametrization, TrajectoriesPassTheArmDriversChecks) {
  const Arm arm = Comau();
  const sim::ArmDriverParams driver_params;
  sim::ArmDriver driver(arm.robot, driver_params);
  const Eigen::VectorXd start = driver.position();
  Eigen::VectorXd a = start, b = start;
  a[0] += 1.2;
  a[3] -= 2.0;
  b[1] += 0.4;
  b[5] += 3.0;
  const TimingParams timing;
  const JointTrajectory t = TimeParametrize(arm.robot, {start, a, b}, timing, 7);
  EXPECT_EQ(driver.Validate(t), "");
  // Endpoints exact, at rest; the slowest joint sets each segment's time.
  EXPECT_EQ(t.points.back().positions, b);
  EXPECT_TRUE(t.points.back().velocities.isZero(0.0));
  const double min_first = 2.0 / (arm.robot.joints()[3].max_velocity_rad_s * timing.velocity_scale);
  const double min_second = 3.0 / (arm.robot.joints()[5].max_velocity_rad_s * timing.velocity_scale);
  EXPECT_GE(t.Duration(), min_first + min_second);
  EXPECT_LT(t.Duration(), min_first + min_second + 4.0);
  ASSERT_EQ(driver.Start(t, 0.0), "");
  driver.Update(t.Duration() + 0.1);
  EXPECT_LT((driver.position() - b).norm(), 1e-9);
}

TEST(TimeParametrization, RefusesWaypointsOutsideTheLimits) {
  const Arm arm = Comau();
  Eigen::VectorXd bad = Eigen::VectorXd::Zero(6);
  bad[2] = 0.5;  // joint_3 stops at 0
  EXPECT_THROW(TimeParametrize(arm.robot, {Eigen::VectorXd::Zero(6), bad}, TimingParams(), 1),
               std::invalid_argument);
  EXPECT_THROW(TimeParametrize(arm.robot, {}, TimingParams(), 1), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::executive
