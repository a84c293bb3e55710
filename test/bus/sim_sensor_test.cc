// frontel-sim and frontel-sensor as processes on the UDP bus (inside
// `frontel isolated`), launched through frontel-sheriff: a scripted trajectory moves the arm; at rest, the
// DEPTH_FRAME poses match FK of the commanded joints; a trajectory over the
// limits is rejected with its reason; an arm driven into the table is
// reported as a contact.

#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>

#include "frontel/arm_status_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/robot/robot_model.h"
#include "support/cosine_move.h"
#include "support/test_support.h"

namespace frontel {
namespace {

constexpr double kPositionTolerance = 0.001;          // m
constexpr double kAngleTolerance = 0.1 * M_PI / 180;  // rad

/// A system.yaml for this test: the repository's, with a small scene (one
/// table, top at 0.75 m, 0.6-1.4 m ahead), a slow noise-free camera and
/// absolute paths.
std::string WriteConfig() {
  const std::string dir = testing::TempDir() + "/sim_sensor_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/scene.yaml")
      << "name: sim_sensor_test\n"
         "tables:\n"
         "  - {name: table_1, size: [0.8, 1.0, 0.75], pose: {xyz: [1.0, 0.0, 0.0]}}\n"
         "pois:\n"
         "  - {name: table, center: [1.0, 0.0, 0.8], radius_m: 0.2}\n";
  YAML::Node root = YAML::LoadFile(test::SourceDir() + "/config/system.yaml");
  root["robot"]["urdf"] = test::SourceDir() + "/config/robots/comau_smart_six.urdf";
  YAML::Node sim;
  sim["scene"] = dir + "/scene.yaml";
  sim["camera"]["rate_hz"] = 5.0;
  sim["camera"]["noise"]["enabled"] = false;
  sim["camera"]["renderer"]["shader_dir"] = test::SourceDir() + "/shaders";
  root["services"]["frontel-sim"] = sim;
  std::ofstream(dir + "/system.yaml") << root;
  return dir + "/system.yaml";
}

joint_trajectory_t Move(const robot::RobotModel& robot, const Eigen::VectorXd& from,
                        const Eigen::VectorXd& to, double duration, int64_t id) {
  return test::CosineMove(robot, from, to, duration, id);
}

TEST(SimSensor, PosesAtRestMatchForwardKinematicsAndContactsAreReported) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string config = WriteConfig();
  const SystemConfig system = SystemConfig::LoadFile(config);
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot =
      robot::RobotModel::FromUrdfFile(robot_params.urdf, robot_params.base_link, robot_params.flange_link);
  const auto& ch = system.channels;
  Bus bus(system.EffectiveLcmUrl());

  std::map<std::string, int8_t> states;
  std::optional<joint_state_t> joints;
  std::map<int64_t, arm_status_t> status;
  std::vector<depth_frame_t> frames;
  bus.Subscribe<heartbeat_t>(ch.heartbeat,
                             [&](const heartbeat_t& m, const MessageInfo&) { states[m.process] = m.state; });
  bus.Subscribe<joint_state_t>(ch.joint_state,
                               [&](const joint_state_t& m, const MessageInfo&) { joints = m; });
  bus.Subscribe<arm_status_t>(
      ch.arm_status, [&](const arm_status_t& m, const MessageInfo&) { status[m.trajectory_id] = m; });
  bus.Subscribe<depth_frame_t>(ch.depth_frame,
                               [&](const depth_frame_t& m, const MessageInfo&) { frames.push_back(m); });

  // Launched as users do: a process set run by the sheriff with an embedded deputy.
  const std::string set = testing::TempDir() + "/sim_sensor_test/sim_sensor.cfg";
  std::ofstream(set) << "cmd \"sim\" { exec = \"frontel-sim --config " << config
                     << "\"; deputy = \"localhost\"; stop_signal = 15; }\n"
                     << "cmd \"sensor\" { exec = \"frontel-sensor --config " << config
                     << "\"; deputy = \"localhost\"; stop_signal = 15; }\n";
  test::ChildProcess sheriff(
      {test::BinaryDir() + "/bin/frontel-sheriff", set, "--lone", "--start", "all", "--no-table"});
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return states["frontel-sim"] == heartbeat_t::STATE_READY &&
               states["frontel-sensor"] == heartbeat_t::STATE_READY && joints.has_value();
      },
      30.0))
      << "frontel-sim and frontel-sensor did not come up";

  Eigen::VectorXd start(6);
  for (int i = 0; i < 6; ++i) start[i] = joints->position[i];
  Eigen::VectorXd goal = start;
  goal[0] += 0.3;
  goal[4] -= 0.2;
  bus.Publish(ch.arm_trajectory, Move(robot, start, goal, 1.5, 101));
  ASSERT_TRUE(
      bus.SpinUntil([&] { return status.count(101) && status[101].state == arm_status_t::STATE_DONE; }, 15.0))
      << "trajectory 101 did not finish";
  EXPECT_FALSE(status[101].contact) << status[101].contact_description;
  const int64_t done_utime = NowUtime();

  // Frames exposed after the arm came to rest carry the FK pose of the goal.
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return std::count_if(frames.begin(), frames.end(), [&](const depth_frame_t& f) {
                 return f.arm_at_rest && f.image.sensor_utime > done_utime;
               }) >= 2;
      },
      20.0))
      << "no posed frames at rest";
  const Eigen::Isometry3d expected = robot.Flange(goal) * robot_params.HandEye();
  for (const auto& f : frames) {
    if (!f.arm_at_rest || f.image.sensor_utime <= done_utime) continue;
    const Eigen::Isometry3d X_WC = PoseFromLcm(f.X_WC);
    EXPECT_LT((X_WC.translation() - expected.translation()).norm(), kPositionTolerance);
    EXPECT_LT(Eigen::AngleAxisd(X_WC.linear().transpose() * expected.linear()).angle(), kAngleTolerance);
    EXPECT_GT(cv::countNonZero(DecodeDepth(f.image)), 1000) << "the camera should see the table";
  }

  // Over the velocity limit: rejected with the reason.
  Eigen::VectorXd far = goal;
  far[0] += 2.0;
  bus.Publish(ch.arm_trajectory, Move(robot, goal, far, 0.5, 102));
  ASSERT_TRUE(bus.SpinUntil([&] { return status.count(102); }, 5.0));
  EXPECT_EQ(status[102].state, arm_status_t::STATE_REJECTED);
  EXPECT_NE(status[102].reason.find("joint_1 velocity"), std::string::npos) << status[102].reason;

  // Into the table: the simulator reports the contact.
  Eigen::VectorXd into_table(6);
  into_table << 0, 1.2, -0.6, 0, 1.2, 0;
  bus.Publish(ch.arm_trajectory, Move(robot, goal, into_table, 3.0, 103));
  ASSERT_TRUE(bus.SpinUntil(
      [&] { return status.count(103) && status[103].state == arm_status_t::STATE_DONE; }, 20.0));
  EXPECT_TRUE(status[103].contact);
  EXPECT_NE(status[103].contact_description.find("table_1"), std::string::npos)
      << status[103].contact_description;

  // The sheriff stops its commands (SIGTERM each) before it exits.
  sheriff.Signal(SIGTERM);
  EXPECT_EQ(sheriff.Wait(20), 0);
  const int64_t stopped_utime = NowUtime();
  int64_t newest_sim_beat = 0;
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& m, const MessageInfo&) {
    if (m.process == "frontel-sim") newest_sim_beat = std::max(newest_sim_beat, m.utime);
  });
  bus.SpinFor(1.5);  // frontel-sim beats at 1 Hz while it runs
  EXPECT_LT(newest_sim_beat, stopped_utime) << "frontel-sim still runs after the sheriff stopped";
}

}  // namespace
}  // namespace frontel
