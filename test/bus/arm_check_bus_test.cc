// frontel-bustool arm-check against arm drivers, in the private network
// namespace: frontel-sim passes every check (exit 0); a driver that answers
// DONE to everything without moving, and ignores stops, fails (exit 1).

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>

#include "frontel/arm_status_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/robot/robot_model.h"
#include "support/test_support.h"

namespace frontel {
namespace {

std::string WriteConfig() {
  const std::string dir = testing::TempDir() + "/arm_check_bus_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/system.yaml") << "robot:\n  urdf: " << test::SourceDir()
                                      << "/config/robots/comau_smart_six.urdf\n"
                                         "services:\n  frontel-sim:\n    scene: "
                                      << test::SourceDir() << "/config/scenes/scenario1.yaml\n";
  return dir + "/system.yaml";
}

/// Runs arm-check to its end while `bus` keeps spinning (for an in-process driver).
int RunArmCheck(Bus& bus, const std::string& config) {
  test::ChildProcess check(
      {test::BinaryDir() + "/bin/frontel-bustool", "arm-check", "--config", config, "--duration", "1.0"});
  const double start = MonotonicSeconds();
  while (check.Running() && MonotonicSeconds() - start < 100.0) bus.SpinOnce(0.01);
  return check.Wait(5.0);
}

TEST(ArmCheck, TheSimulatorPasses) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string config = WriteConfig();
  const SystemConfig system = SystemConfig::LoadFile(config);
  Bus bus(system.EffectiveLcmUrl());
  bool ready = false;
  bus.Subscribe<heartbeat_t>(system.channels.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    ready |= h.process == "frontel-sim" && h.state == heartbeat_t::STATE_READY;
  });
  test::ChildProcess sim({test::BinaryDir() + "/bin/frontel-sim", "--config", config, "--no-camera"});
  ASSERT_TRUE(bus.SpinUntil([&] { return ready; }, 20.0)) << "frontel-sim did not come up";
  EXPECT_EQ(RunArmCheck(bus, config), 0) << "frontel-sim failed arm-check (its table is in the output above)";
  sim.Signal(SIGTERM);
  EXPECT_EQ(sim.Wait(10.0), 0);
}

TEST(ArmCheck, ADriverThatOnlySaysDoneFails) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string config = WriteConfig();
  const SystemConfig system = SystemConfig::LoadFile(config);
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot =
      robot::RobotModel::FromUrdfFile(robot_params.urdf, robot_params.base_link, robot_params.flange_link);
  Bus bus(system.EffectiveLcmUrl());
  // Joint states at 100 Hz that never change; DONE for every trajectory.
  Eigen::VectorXd q(6);
  q << 0.0, -0.3, -0.3, 0.0, 1.64, 0.0;
  int64_t current = 0;
  int64_t answered = 0;
  bus.AddTimer(0.01, [&] {
    bus.Publish(system.channels.joint_state,
                JointStatesToLcm(JointStates{NowUtime(), robot.joint_names(), q, Eigen::VectorXd::Zero(6)}));
  });
  auto status = [&] {
    arm_status_t s{};
    s.utime = NowUtime();
    s.trajectory_id = current;
    s.state = current == 0 ? arm_status_t::STATE_IDLE : arm_status_t::STATE_DONE;
    bus.Publish(system.channels.arm_status, s);
  };
  bus.AddTimer(0.1, status);
  bus.Subscribe<joint_trajectory_t>(system.channels.arm_trajectory,
                                    [&](const joint_trajectory_t& t, const MessageInfo&) {
                                      current = t.trajectory_id;
                                      ++answered;
                                      status();
                                    });
  EXPECT_EQ(RunArmCheck(bus, config), 1) << "arm-check passed a driver that never moves nor refuses";
  EXPECT_GT(answered, 3);
}

}  // namespace
}  // namespace frontel
