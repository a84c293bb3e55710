// SimService (frontel-sim's arm on the bus) on memq://, without its camera:
// a repeated trajectory_id is never run twice (the executive re-sends a
// trajectory when it heard no ARM_STATUS), and ARM_STOP holds the arm and
// reports the trajectory as STOPPED (docs/arm-driver.md).

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/time.h"
#include "frontel/joint_state_t.hpp"
#include "services/sim/service/sim_service.h"
#include "support/cosine_move.h"
#include "support/robot_fixture.h"

namespace frontel::sim {
namespace {

joint_trajectory_t Move(const robot::RobotModel& robot, const Eigen::VectorXd& from,
                        const Eigen::VectorXd& to, double duration, int64_t id) {
  return test::CosineMove(robot, from, to, duration, id);
}

struct SimOnMemq {
  SimOnMemq()
      : robot(test::RepositoryRobot()),
        bus("memq://"),
        heartbeat(bus, channels.heartbeat, "frontel-sim", 1.0),
        service(bus, channels, robot, Eigen::Isometry3d::Identity(), Scene{}, SimParams{}, heartbeat,
                nullptr) {
    bus.Subscribe<arm_status_t>(channels.arm_status, [this](const arm_status_t& s, const MessageInfo&) {
      status[s.trajectory_id] = s;
      history[s.trajectory_id].push_back(s.state);
    });
    bus.Subscribe<joint_state_t>(channels.joint_state, [this](const joint_state_t& s, const MessageInfo&) {
      q = Eigen::Map<const Eigen::VectorXd>(s.position.data(), s.num_joints);
      qd = Eigen::Map<const Eigen::VectorXd>(s.velocity.data(), s.num_joints);
    });
    bus.SpinUntil([&] { return q.size() > 0; }, 2.0);
  }
  bool WaitState(int64_t id, int8_t state, double timeout_s) {
    return bus.SpinUntil([&] { return status.count(id) && status[id].state == state; }, timeout_s);
  }

  robot::RobotModel robot;
  ChannelNames channels;
  Bus bus;
  Heartbeat heartbeat;
  SimService service;
  std::map<int64_t, arm_status_t> status;
  std::map<int64_t, std::vector<int8_t>> history;
  Eigen::VectorXd q, qd;
};

TEST(SimService, ARepeatedTrajectoryIsNotRunAgain) {
  SimOnMemq sim;
  ASSERT_EQ(sim.q.size(), 6);
  const Eigen::VectorXd start = sim.q;
  Eigen::VectorXd goal = start;
  goal[0] += 0.2;
  const joint_trajectory_t move = Move(sim.robot, start, goal, 0.5, 11);
  sim.bus.Publish(sim.channels.arm_trajectory, move);
  ASSERT_TRUE(sim.WaitState(11, arm_status_t::STATE_DONE, 3.0));
  sim.history.clear();
  // The same message again, as the executive re-sends it: answered with its
  // status, the arm stays (the old simulator refused it: "first point is
  // 0.2 rad from the arm's position").
  sim.bus.Publish(sim.channels.arm_trajectory, move);
  sim.bus.SpinFor(0.3);
  ASSERT_FALSE(sim.history[11].empty()) << "a repeat must be answered";
  for (const int8_t s : sim.history[11]) EXPECT_EQ(s, arm_status_t::STATE_DONE);
  EXPECT_LT((sim.q - goal).cwiseAbs().maxCoeff(), 1e-9);
  // Once another trajectory ran, a repeat of the older one still gets its own status.
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, goal, start, 0.5, 12));
  ASSERT_TRUE(sim.WaitState(12, arm_status_t::STATE_DONE, 3.0));
  sim.history.clear();
  sim.bus.Publish(sim.channels.arm_trajectory, move);
  sim.bus.SpinFor(0.3);
  ASSERT_EQ(sim.history[11].size(), 1u);
  EXPECT_EQ(sim.history[11][0], arm_status_t::STATE_DONE);
  EXPECT_LT((sim.q - start).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SimService, ARepeatWhileMovingDoesNotRefuseTheRunningTrajectory) {
  SimOnMemq sim;
  ASSERT_EQ(sim.q.size(), 6);
  const Eigen::VectorXd start = sim.q;
  Eigen::VectorXd goal = start;
  goal[0] += 0.2;
  const joint_trajectory_t move = Move(sim.robot, start, goal, 1.0, 31);
  sim.bus.Publish(sim.channels.arm_trajectory, move);
  ASSERT_TRUE(sim.WaitState(31, arm_status_t::STATE_MOVING, 1.0));
  sim.bus.SpinFor(0.3);
  // The old simulator answered "trajectory 31 arrived while 31 is still
  // moving" as REJECTED under the running trajectory's own id.
  sim.bus.Publish(sim.channels.arm_trajectory, move);
  ASSERT_TRUE(sim.WaitState(31, arm_status_t::STATE_DONE, 3.0));
  for (const int8_t s : sim.history[31]) EXPECT_NE(s, arm_status_t::STATE_REJECTED);
  EXPECT_LT((sim.q - goal).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SimService, StopHoldsTheArmAndIsReported) {
  SimOnMemq sim;
  ASSERT_EQ(sim.q.size(), 6);
  const Eigen::VectorXd start = sim.q;
  Eigen::VectorXd goal = start;
  goal[0] += 0.4;
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, start, goal, 2.0, 21));
  ASSERT_TRUE(sim.WaitState(21, arm_status_t::STATE_MOVING, 1.0));
  sim.bus.SpinFor(0.5);
  arm_stop_t stop{};
  stop.utime = NowUtime();
  stop.stop_id = 99;
  stop.reason = "test";
  sim.bus.Publish(sim.channels.arm_stop, stop);
  ASSERT_TRUE(sim.WaitState(21, arm_status_t::STATE_STOPPED, 0.5));
  EXPECT_NE(sim.status[21].reason.find("ARM_STOP 99: test"), std::string::npos) << sim.status[21].reason;
  sim.bus.SpinFor(0.1);
  const Eigen::VectorXd held = sim.q;
  EXPECT_EQ(sim.qd.norm(), 0.0);
  EXPECT_GT(held[0], start[0] + 0.01);  // it had moved ...
  EXPECT_LT(held[0], goal[0] - 0.01);   // ... and not arrived
  sim.bus.SpinFor(1.8);                 // past the abandoned trajectory's end
  EXPECT_EQ(sim.q, held);
  // Repeats of the stopped trajectory do not restart it; a stop of an arm at
  // rest is answered and changes nothing.
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, start, goal, 2.0, 21));
  sim.bus.Publish(sim.channels.arm_stop, stop);
  sim.bus.SpinFor(0.3);
  EXPECT_EQ(sim.status[21].state, arm_status_t::STATE_STOPPED);
  EXPECT_EQ(sim.q, held);
  // A new trajectory from where it stopped runs.
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, held, start, 0.5, 22));
  EXPECT_TRUE(sim.WaitState(22, arm_status_t::STATE_DONE, 3.0));
  EXPECT_LT((sim.q - start).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace frontel::sim
