// SimService (frontel-sim's arm on the bus) on memq://, without its camera:
// a repeated trajectory_id is never run twice (the executive re-sends a
// trajectory when it heard no ARM_STATUS), and ARM_STOP holds the arm and
// reports the trajectory as STOPPED (docs/arm-driver.md). BASE_MOVE places
// the arm's base (BASE_STATE says where, a repeat never moves it again, a
// bad pose or a moving arm is refused) and the contact check follows it.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <optional>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/base_move_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/time.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/sim_world/procedural_meshes.h"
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
  explicit SimOnMemq(const Scene& scene = Scene{})
      : robot(test::RepositoryRobot()),
        bus("memq://"),
        heartbeat(bus, channels.heartbeat, "frontel-sim", 1.0),
        service(bus, channels, robot, Eigen::Isometry3d::Identity(), scene, SimParams{}, heartbeat,
                nullptr) {
    bus.Subscribe<base_state_t>(channels.base_state, [this](const base_state_t& s, const MessageInfo&) {
      base = s;
      ++base_states;
    });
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
  bool WaitBase(int64_t move_id, double timeout_s) {
    return bus.SpinUntil([&] { return base && base->move_id == move_id; }, timeout_s);
  }
  void MoveBase(int64_t move_id, const Eigen::Isometry3d& X_WB) {
    base_move_t move{};
    move.utime = NowUtime();
    move.move_id = move_id;
    move.X_WB = PoseToLcm(X_WB);
    bus.Publish(channels.base_move, move);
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
  std::optional<base_state_t> base;
  int base_states = 0;
};

Eigen::Isometry3d Pose(const Eigen::Vector3d& p, double yaw_rad) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = p;
  return X;
}

TEST(SimService, BaseMovePlacesTheBaseOnceAndRefusesBadMoves) {
  SimOnMemq sim;
  ASSERT_TRUE(sim.bus.SpinUntil([&] { return sim.base.has_value(); }, 1.0)) << "no BASE_STATE at the status rate";
  EXPECT_EQ(sim.base->state, base_state_t::STATE_IDLE);
  EXPECT_EQ(sim.base->move_id, 0);
  EXPECT_TRUE(PoseFromLcm(sim.base->X_WB).isApprox(Eigen::Isometry3d::Identity()));

  const int64_t before = NowUtime();
  const Eigen::Isometry3d X_WB = Pose({2.0, 1.0, 0.0}, M_PI / 2);
  sim.MoveBase(5, X_WB);
  ASSERT_TRUE(sim.WaitBase(5, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_DONE) << sim.base->reason;
  EXPECT_TRUE(PoseFromLcm(sim.base->X_WB).isApprox(X_WB, 1e-12));
  EXPECT_GE(sim.base->since_utime, before);
  EXPECT_TRUE(sim.service.base_pose().isApprox(X_WB, 1e-12));

  // A repeat of move 5 with another pose is answered and moves nothing.
  sim.base.reset();
  sim.MoveBase(5, Pose({-1.0, 0.0, 0.0}, 0));
  ASSERT_TRUE(sim.WaitBase(5, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_DONE);
  EXPECT_TRUE(sim.service.base_pose().isApprox(X_WB, 1e-12));

  // A quaternion of length 0 and a move_id of 0 are refused, naming why.
  base_move_t bad{};
  bad.move_id = 6;
  bad.X_WB = PoseToLcm(X_WB);
  for (double& c : bad.X_WB.orientation) c = 0;
  sim.bus.Publish(sim.channels.base_move, bad);
  ASSERT_TRUE(sim.WaitBase(6, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_REJECTED);
  EXPECT_NE(sim.base->reason.find("X_WB"), std::string::npos) << sim.base->reason;
  sim.MoveBase(0, Pose({-1.0, 0.0, 0.0}, 0));
  ASSERT_TRUE(sim.WaitBase(0, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_REJECTED);
  EXPECT_NE(sim.base->reason.find("move_id"), std::string::npos) << sim.base->reason;
  EXPECT_TRUE(sim.service.base_pose().isApprox(X_WB, 1e-12));

  // While the arm moves the base stays.
  Eigen::VectorXd goal = sim.q;
  goal[0] += 0.3;
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, sim.q, goal, 1.0, 41));
  ASSERT_TRUE(sim.WaitState(41, arm_status_t::STATE_MOVING, 1.0));
  sim.MoveBase(7, Pose({-1.0, 0.0, 0.0}, 0));
  ASSERT_TRUE(sim.WaitBase(7, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_REJECTED);
  EXPECT_NE(sim.base->reason.find("moving"), std::string::npos) << sim.base->reason;
  EXPECT_TRUE(sim.service.base_pose().isApprox(X_WB, 1e-12));
  EXPECT_EQ(sim.service.contacts(), 0);
}

TEST(SimService, TheContactCheckFollowsTheBase) {
  // A block 5 m away: the arm at the origin touches nothing; with the base
  // placed in the block's middle the arm's links stand inside it.
  Scene scene;
  SceneObject block;
  block.name = "block";
  block.mesh = MakeBox(Eigen::Vector3d(4.7, -0.4, 0.2), Eigen::Vector3d(5.3, 0.4, 1.6));
  scene.objects.push_back(block);
  SimOnMemq sim(scene);
  sim.bus.SpinFor(0.2);
  EXPECT_EQ(sim.service.contacts(), 0);
  sim.MoveBase(8, Pose({5.0, 0.0, 0.0}, 0));
  ASSERT_TRUE(sim.WaitBase(8, 1.0));
  EXPECT_EQ(sim.base->state, base_state_t::STATE_DONE);
  EXPECT_EQ(sim.service.contacts(), 1);
  // Back in the free room: a trajectory there touches nothing.
  sim.MoveBase(9, Pose({0.0, 0.0, 0.0}, 0));
  ASSERT_TRUE(sim.WaitBase(9, 1.0));
  Eigen::VectorXd goal = sim.q;
  goal[0] += 0.2;
  sim.bus.Publish(sim.channels.arm_trajectory, Move(sim.robot, sim.q, goal, 0.3, 42));
  ASSERT_TRUE(sim.WaitState(42, arm_status_t::STATE_DONE, 3.0));
  EXPECT_FALSE(sim.status[42].contact) << sim.status[42].contact_description;
  EXPECT_EQ(sim.service.contacts(), 1);
}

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
