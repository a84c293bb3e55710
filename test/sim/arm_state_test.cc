// frontel-sim --state-file: a position written is read back exactly, and a
// file that is not one (wrong header, count, numbers, limits) is refused
// naming the file and what is wrong.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "frontel/sim/arm_state.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::sim {
namespace {

namespace fs = std::filesystem;

std::string Write(const std::string& name, const std::string& text) {
  const std::string file = testing::TempDir() + "/arm_state_test_" + name;
  std::ofstream(file) << text;
  return file;
}

void ExpectRefused(const std::string& file, const robot::RobotModel& robot, const std::string& why) {
  try {
    ReadArmState(file, robot);
    ADD_FAILURE() << file << " was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
  }
}

TEST(ArmState, APositionWrittenIsReadBackExactly) {
  const robot::RobotModel robot = test::RepositoryRobot();
  Eigen::VectorXd q(robot.num_joints());
  q << 0.1234567890123, -0.3, -0.9, 1.0 / 3.0, 1.5, -0.25;
  const std::string file = testing::TempDir() + "/arm_state_test_roundtrip";
  WriteArmState(file, q);
  EXPECT_FALSE(fs::exists(file + ".tmp"));
  const std::vector<double> back = ReadArmState(file, robot);
  ASSERT_EQ(back.size(), static_cast<size_t>(q.size()));
  for (Eigen::Index i = 0; i < q.size(); ++i) EXPECT_EQ(back[static_cast<size_t>(i)], q[i]) << "joint " << i;
  // Rewritten in place (rename over the old file).
  q[0] = -0.5;
  WriteArmState(file, q);
  EXPECT_EQ(ReadArmState(file, robot)[0], -0.5);
}

TEST(ArmState, AFileThatIsNotOneIsRefusedNamingWhy) {
  const robot::RobotModel robot = test::RepositoryRobot();
  ExpectRefused(testing::TempDir() + "/arm_state_test_absent", robot, "cannot read");
  ExpectRefused(Write("header", "frontel-sim arm position v2\n0 0 0 0 0 0\n"), robot, "first line");
  ExpectRefused(Write("count", "frontel-sim arm position v1\n0 0 0 0 0\n"), robot, "5 positions for 6 joints");
  ExpectRefused(Write("text", "frontel-sim arm position v1\n0 0 zero 0 0 0\n"), robot, "not a list of numbers");
  ExpectRefused(Write("nan", "frontel-sim arm position v1\n0 0 nan 0 0 0\n"), robot, "");
  ExpectRefused(Write("limits", "frontel-sim arm position v1\n0 0 0 0 100 0\n"), robot, "");
}

}  // namespace
}  // namespace frontel::sim
