#include "arm_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <vector>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/request.h"
#include "frontel/common/joint_motion.h"
#include "frontel/common/time.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/robot/robot_model.h"

namespace frontel::bustool {
namespace {

constexpr double kRestVelocity = 0.01;  // rad/s: "at rest"
constexpr double kKnotStep_s = 0.1;

const char* StateName(int8_t s) {
  switch (s) {
    case arm_status_t::STATE_IDLE:
      return "IDLE";
    case arm_status_t::STATE_MOVING:
      return "MOVING";
    case arm_status_t::STATE_DONE:
      return "DONE";
    case arm_status_t::STATE_REJECTED:
      return "REJECTED";
    case arm_status_t::STATE_FAULT:
      return "FAULT";
    case arm_status_t::STATE_STOPPED:
      return "STOPPED";
    default:
      return "INVALID";
  }
}

std::string Fmt(const char* format, double a, double b = 0, double c = 0) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b, c);
  return buffer;
}

class ArmCheck {
 public:
  ArmCheck(const SystemConfig& system, Bus& bus, const ArmCheckOptions& options)
      : system_(system),
        bus_(bus),
        options_(options),
        robot_params_(system.RobotParams<robot::RobotParams>()),
        robot_(robot::RobotModel::FromUrdfFile(system.ResolvePath(robot_params_.urdf),
                                               robot_params_.base_link, robot_params_.flange_link)) {
    bus_.Subscribe<joint_state_t>(system_.channels.joint_state,
                                  [this](const joint_state_t& m, const MessageInfo&) { OnJointState(m); });
    bus_.Subscribe<arm_status_t>(system_.channels.arm_status,
                                 [this](const arm_status_t& m, const MessageInfo&) {
                                   statuses_.push_back({MonotonicSeconds(), m});
                                   latest_[m.trajectory_id] = m;
                                 });
  }

  int Run() {
    std::printf("frontel-bustool arm-check: %d joints of %s on %s, %s/%s/%s\n", robot_.num_joints(),
                robot_params_.urdf.c_str(), bus_.url().c_str(), system_.channels.joint_state.c_str(),
                system_.channels.arm_trajectory.c_str(), system_.channels.arm_status.c_str());
    CheckStreams();
    const bool can_move = CheckRest();
    if (can_move) {
      const Eigen::VectorXd home = q_;
      CheckSmallMotion(home);
      CheckRepeat();
      CheckRefusals();
      CheckStop(home);
      CheckMovesAfterStop(home);
    } else {
      Skip("small motion, repeat, refusals, stop", "the arm is not at rest inside its limits");
    }
    std::printf("\n%-36s %-6s %s\n", "check", "result", "detail");
    int failed = 0;
    for (const auto& row : rows_) {
      std::printf("%-36s %-6s %s\n", row.name.c_str(), row.result.c_str(), row.detail.c_str());
      failed += row.result != "PASS";
    }
    std::printf("%zu checks: %zu passed, %d failed or not run\n", rows_.size(), rows_.size() - failed,
                failed);
    std::fflush(stdout);
    return failed == 0 ? 0 : 1;
  }

 private:
  struct Row {
    std::string name, result, detail;
  };
  struct Sample {
    double arrival_s;
    int64_t age_us;
    int64_t utime;
  };
  struct StatusAt {
    double arrival_s;
    arm_status_t status;
  };

  void Add(const std::string& name, bool pass, const std::string& detail) {
    rows_.push_back({name, pass ? "PASS" : "FAIL", detail});
  }
  void Skip(const std::string& name, const std::string& why) { rows_.push_back({name, "SKIP", why}); }

  void OnJointState(const joint_state_t& m) {
    const int64_t now = NowUtime();
    samples_.push_back({MonotonicSeconds(), now - m.utime, m.utime});
    const int n = robot_.num_joints();
    names_ok_ = m.num_joints == n && static_cast<int>(m.position.size()) == n &&
                static_cast<int>(m.velocity.size()) == n;
    if (!names_ok_) return;
    Eigen::VectorXd q(n), qd(n);
    for (int i = 0; i < n; ++i) {
      const auto it = std::find(m.names.begin(), m.names.end(), robot_.joints()[i].name);
      if (it == m.names.end()) {
        names_ok_ = false;
        return;
      }
      const auto k = it - m.names.begin();
      q[i] = m.position[k];
      qd[i] = m.velocity[k];
    }
    q_ = q;
    qd_ = qd;
    have_state_ = true;
  }

  /// Rest-to-rest cosine move, knots every 0.1 s, in URDF joint order.
  joint_trajectory_t Move(const Eigen::VectorXd& from, const Eigen::VectorXd& to, double duration,
                          int64_t id) const {
    JointTrajectory t{id, robot_.joint_names(), {}};
    const int knots = std::max(2, static_cast<int>(std::ceil(duration / kKnotStep_s)) + 1);
    for (int k = 0; k < knots; ++k) {
      const double s = static_cast<double>(k) / (knots - 1);
      t.points.push_back({s * duration, from + (to - from) * (0.5 - 0.5 * std::cos(M_PI * s)),
                          (to - from) * 0.5 * M_PI * std::sin(M_PI * s) / duration});
    }
    joint_trajectory_t msg = TrajectoryToLcm(t);
    msg.utime = NowUtime();
    return msg;
  }

  bool WaitState(int64_t id, int8_t state, double timeout_s) {
    return bus_.SpinUntil([&] { return latest_.count(id) && latest_[id].state == state; }, timeout_s);
  }
  bool WaitTerminal(int64_t id, double timeout_s) {
    return bus_.SpinUntil(
        [&] {
          if (!latest_.count(id)) return false;
          const int8_t s = latest_[id].state;
          return s != arm_status_t::STATE_MOVING && s != arm_status_t::STATE_IDLE;
        },
        timeout_s);
  }
  bool WaitRest(double timeout_s) {
    return bus_.SpinUntil([&] { return have_state_ && qd_.cwiseAbs().maxCoeff() < kRestVelocity; },
                          timeout_s);
  }
  std::string Status(int64_t id) {
    if (!latest_.count(id)) return "no ARM_STATUS names it";
    std::string s = StateName(latest_[id].state);
    if (!latest_[id].reason.empty()) s += " (" + latest_[id].reason + ")";
    return s;
  }
  bool SawState(int64_t id, int8_t state, double since_s) const {
    for (const auto& s : statuses_)
      if (s.arrival_s >= since_s && s.status.trajectory_id == id && s.status.state == state) return true;
    return false;
  }

  void CheckStreams() {
    samples_.clear();
    statuses_.clear();
    const double window = 2.0;
    bus_.SpinUntil([&] { return have_state_; }, 5.0);
    samples_.clear();
    statuses_.clear();
    const double start = MonotonicSeconds();
    bus_.SpinFor(window);
    const double rate = samples_.size() / window;
    double gap = samples_.empty() ? window : samples_.front().arrival_s - start;
    bool increasing = true;
    std::vector<int64_t> ages;
    for (size_t i = 0; i < samples_.size(); ++i) {
      ages.push_back(std::abs(samples_[i].age_us));
      if (i > 0) {
        gap = std::max(gap, samples_[i].arrival_s - samples_[i - 1].arrival_s);
        increasing &= samples_[i].utime > samples_[i - 1].utime;
      }
    }
    Add("JOINT_STATE rate", rate >= options_.min_joint_state_hz && gap <= 3.0 / options_.min_joint_state_hz,
        Fmt("%.1f Hz (>= %.0f), largest gap %.0f ms", rate, options_.min_joint_state_hz, gap * 1e3));
    Add("JOINT_STATE joints", have_state_ && names_ok_,
        names_ok_ ? "every URDF joint, position and velocity"
                  : "names/sizes do not match the URDF's " + std::to_string(robot_.num_joints()) + " joints");
    std::sort(ages.begin(), ages.end());
    const double median_ms = ages.empty() ? 1e9 : ages[ages.size() / 2] / 1e3;
    Add("JOINT_STATE stamps",
        !ages.empty() && increasing && median_ms <= options_.max_joint_state_age_s * 1e3,
        Fmt("utime increasing, age at receipt median %.1f ms (<= %.0f ms)", median_ms,
            options_.max_joint_state_age_s * 1e3) +
            (increasing ? "" : ", NOT increasing"));
    Add("ARM_STATUS while idle", statuses_.size() >= window * 1.0,
        Fmt("%.1f Hz (>= 1 Hz when nothing changes)", statuses_.size() / window));
  }

  bool CheckRest() {
    if (!have_state_) {
      Add("at rest inside limits", false, "no JOINT_STATE");
      return false;
    }
    const std::string limits = robot_.CheckPosition(q_);
    const double speed = qd_.cwiseAbs().maxCoeff();
    // Each joint moves away from its nearer limit, and needs the room.
    direction_ = Eigen::VectorXd::Ones(robot_.num_joints());
    bool room = true;
    for (int i = 0; i < robot_.num_joints(); ++i) {
      const auto& j = robot_.joints()[i];
      const double up = j.upper_rad - q_[i], down = q_[i] - j.lower_rad;
      direction_[i] = up >= down ? 1.0 : -1.0;
      room &= std::max(up, down) > 2 * options_.amplitude_rad;
    }
    const bool ok = limits.empty() && speed < kRestVelocity && room;
    Add("at rest inside limits", ok,
        !limits.empty() ? limits
        : !room         ? "a joint has less than 2 x amplitude to both limits"
                        : Fmt("largest speed %.4f rad/s", speed));
    return ok;
  }

  void CheckSmallMotion(const Eigen::VectorXd& home) {
    goal_ = home + direction_ * options_.amplitude_rad;
    small_id_ = NewRequestId();
    small_ = Move(home, goal_, options_.duration_s, small_id_);
    const double sent = MonotonicSeconds();
    bus_.Publish(system_.channels.arm_trajectory, small_);
    const bool heard =
        bus_.SpinUntil([&] { return latest_.count(small_id_) > 0; }, options_.status_latency_s);
    const double heard_s = MonotonicSeconds() - sent;
    Add("trajectory acknowledged", heard,
        heard ? Fmt("first ARM_STATUS after %.0f ms (<= %.0f ms)", heard_s * 1e3,
                    options_.status_latency_s * 1e3)
              : "no ARM_STATUS names it");
    double overshoot = 0;
    auto track = [&] {
      for (int i = 0; i < robot_.num_joints(); ++i) {
        const double lo = std::min(home[i], goal_[i]), hi = std::max(home[i], goal_[i]);
        overshoot = std::max({overshoot, lo - q_[i], q_[i] - hi});
      }
    };
    // Half way, the same trajectory again (what the executive does when it
    // heard no ARM_STATUS): it must not be refused, restarted or run twice.
    double repeated_at = -1;
    const bool done = bus_.SpinUntil(
        [&] {
          track();
          if (repeated_at < 0 && MonotonicSeconds() - sent > 0.5 * options_.duration_s) {
            repeated_at = MonotonicSeconds();
            small_.utime = NowUtime();
            bus_.Publish(system_.channels.arm_trajectory, small_);
          }
          return latest_.count(small_id_) && latest_[small_id_].state != arm_status_t::STATE_MOVING;
        },
        options_.duration_s + 5.0);
    const double took = MonotonicSeconds() - sent;
    const bool finished = done && latest_[small_id_].state == arm_status_t::STATE_DONE;
    bus_.SpinFor(0.1);
    const double error = (q_ - goal_).cwiseAbs().maxCoeff();
    Add("small motion",
        finished && SawState(small_id_, arm_status_t::STATE_MOVING, sent) &&
            error <= options_.position_tolerance_rad && overshoot <= options_.position_tolerance_rad,
        Status(small_id_) +
            Fmt(" after %.2f s (planned %.2f s), end error %.4f rad", took, options_.duration_s, error) +
            Fmt(", overshoot %.4f rad", overshoot) +
            (SawState(small_id_, arm_status_t::STATE_MOVING, sent) ? "" : ", never reported MOVING"));
    Add("DONE only at rest", finished && qd_.cwiseAbs().maxCoeff() < kRestVelocity,
        Fmt("largest speed after DONE %.4f rad/s", qd_.cwiseAbs().maxCoeff()));
    const bool refused_repeat =
        repeated_at >= 0 && SawState(small_id_, arm_status_t::STATE_REJECTED, repeated_at);
    Add("repeat while moving ignored", repeated_at >= 0 && finished && !refused_repeat,
        repeated_at < 0  ? "the motion ended before half its duration"
        : refused_repeat ? "the repeat was reported REJECTED under the running trajectory's id"
                         : "the motion went on and finished DONE");
  }

  void CheckRepeat() {
    const Eigen::VectorXd before = q_;
    const double sent = MonotonicSeconds();
    small_.utime = NowUtime();
    bus_.Publish(system_.channels.arm_trajectory, small_);
    bus_.SpinFor(1.0);
    const double moved = (q_ - before).cwiseAbs().maxCoeff();
    const bool restarted = SawState(small_id_, arm_status_t::STATE_MOVING, sent);
    const bool refused = SawState(small_id_, arm_status_t::STATE_REJECTED, sent);
    const bool answered = SawState(small_id_, arm_status_t::STATE_DONE, sent);
    Add("repeat after DONE answered, not run", moved <= 1e-3 && !restarted && !refused && answered,
        Fmt("moved %.4f rad", moved) + (restarted ? ", reported MOVING again" : "") +
            (refused ? ", reported REJECTED" : "") + (answered ? ", answered DONE" : ", not answered DONE") +
            "; status " + Status(small_id_));
  }

  /// Sends `t`, expects REJECTED without motion; stops the arm if it moves.
  void ExpectRefused(const std::string& name, const joint_trajectory_t& t) {
    const Eigen::VectorXd before = q_;
    bus_.Publish(system_.channels.arm_trajectory, t);
    const bool answered = WaitTerminal(t.trajectory_id, options_.status_latency_s);
    bool moving =
        latest_.count(t.trajectory_id) && latest_[t.trajectory_id].state == arm_status_t::STATE_MOVING;
    if (!answered) {
      bus_.SpinFor(0.3);
      moving = latest_.count(t.trajectory_id) && latest_[t.trajectory_id].state == arm_status_t::STATE_MOVING;
    }
    if (moving) SendStop(t.trajectory_id, "arm-check: this trajectory should have been refused");
    bus_.SpinFor(0.3);
    const double moved = (q_ - before).cwiseAbs().maxCoeff();
    const bool rejected = latest_.count(t.trajectory_id) &&
                          latest_[t.trajectory_id].state == arm_status_t::STATE_REJECTED &&
                          !latest_[t.trajectory_id].reason.empty();
    Add(name, rejected && moved <= 1e-3, Status(t.trajectory_id) + Fmt(", moved %.4f rad", moved));
  }

  void CheckRefusals() {
    const int n = robot_.num_joints();
    // Over a velocity limit: the slowest joint moves half the amplitude with
    // a knot at 1.5 x its limit.
    int slowest = 0;
    for (int i = 0; i < n; ++i)
      if (robot_.joints()[i].max_velocity_rad_s < robot_.joints()[slowest].max_velocity_rad_s) slowest = i;
    {
      const int fastest = slowest;
      const auto& j = robot_.joints()[fastest];
      const double a = 0.5 * options_.amplitude_rad * -direction_[fastest];
      const double T = std::abs(a) / j.max_velocity_rad_s;
      JointTrajectory t{NewRequestId(), robot_.joint_names(), {}};
      Eigen::VectorXd mid = q_, end = q_, v0 = Eigen::VectorXd::Zero(n), vmid = v0;
      mid[fastest] += a / 2;
      end[fastest] += a;
      vmid[fastest] = std::copysign(1.5 * j.max_velocity_rad_s, a);
      t.points = {{0.0, q_, v0}, {T / 2, mid, vmid}, {T, end, v0}};
      ExpectRefused("over velocity limit refused", TrajectoryToLcm(t));
    }
    // Over a position limit: the joint with the least room, slowly past its
    // limit (a driver that does not check moves ~0.05 rad before the stop).
    {
      int tight = 0;
      double least = 1e9;
      for (int i = 0; i < n; ++i) {
        const auto& j = robot_.joints()[i];
        const double room = std::min(j.upper_rad - q_[i], q_[i] - j.lower_rad);
        if (room < least) least = room, tight = i;
      }
      const auto& j = robot_.joints()[tight];
      Eigen::VectorXd beyond = q_;
      const bool up = j.upper_rad - q_[tight] <= q_[tight] - j.lower_rad;
      beyond[tight] = up ? j.upper_rad + 0.05 : j.lower_rad - 0.05;
      const double duration = std::max(options_.duration_s, std::abs(beyond[tight] - q_[tight]) / 0.1);
      ExpectRefused("over position limit refused", Move(q_, beyond, duration, NewRequestId()));
    }
    // Not starting where the arm is.
    {
      Eigen::VectorXd off = q_;
      off[0] += 10 * options_.position_tolerance_rad * -direction_[0];
      ExpectRefused("wrong start refused", Move(off, off, options_.duration_s, NewRequestId()));
    }
    // A joint the arm does not have.
    {
      joint_trajectory_t t = Move(q_, q_, options_.duration_s, NewRequestId());
      t.joint_names[n - 1] = "no_such_joint";
      ExpectRefused("unknown joint refused", t);
    }
  }

  void SendStop(int64_t trajectory_id, const std::string& reason) {
    arm_stop_t stop{};
    stop.utime = NowUtime();
    stop.stop_id = NewRequestId();
    stop.trajectory_id = trajectory_id;
    stop.reason = reason;
    bus_.Publish(system_.channels.arm_stop, stop);
  }

  void CheckStop(const Eigen::VectorXd& home) {
    stop_from_ = q_;
    const double slow = 3 * options_.duration_s;
    const int64_t id = NewRequestId();
    bus_.Publish(system_.channels.arm_trajectory, Move(q_, home, slow, id));
    if (!WaitState(id, arm_status_t::STATE_MOVING, options_.status_latency_s)) {
      Add("stop", false, "the stop's trajectory never reported MOVING: " + Status(id));
      return;
    }
    bus_.SpinFor(0.3 * slow);
    const double sent = MonotonicSeconds();
    SendStop(0, "arm-check");
    const bool stopped = WaitState(id, arm_status_t::STATE_STOPPED, options_.stop_latency_s);
    const double stopped_s = MonotonicSeconds() - sent;
    const bool rest = WaitRest(options_.stop_latency_s + 0.5);
    const double rest_s = MonotonicSeconds() - sent;
    const Eigen::VectorXd held = q_;
    bus_.SpinFor(0.5);
    const double drift = (q_ - held).cwiseAbs().maxCoeff();
    double outside = 0;
    for (int i = 0; i < robot_.num_joints(); ++i) {
      const double lo = std::min(home[i], stop_from_[i]), hi = std::max(home[i], stop_from_[i]);
      outside = std::max({outside, lo - held[i], held[i] - hi});
    }
    Add("stop", stopped && rest && drift <= 1e-3 && outside <= options_.position_tolerance_rad,
        Status(id) +
            Fmt(" after %.0f ms, at rest after %.0f ms, then moved %.4f rad", stopped_s * 1e3, rest_s * 1e3,
                drift) +
            Fmt(", %.4f rad off the path", outside));
    stopped_at_ = q_;
  }

  void CheckMovesAfterStop(const Eigen::VectorXd& home) {
    const int64_t id = NewRequestId();
    bus_.Publish(system_.channels.arm_trajectory, Move(q_, home, options_.duration_s, id));
    const bool done =
        WaitTerminal(id, options_.duration_s + 5.0) && latest_[id].state == arm_status_t::STATE_DONE;
    bus_.SpinFor(0.1);
    const double error = (q_ - home).cwiseAbs().maxCoeff();
    Add("moves after a stop (back home)", done && error <= options_.position_tolerance_rad,
        Status(id) + Fmt(", %.4f rad from where arm-check found the arm", error));
  }

  const SystemConfig& system_;
  Bus& bus_;
  ArmCheckOptions options_;
  robot::RobotParams robot_params_;
  robot::RobotModel robot_;
  std::vector<Row> rows_;
  std::vector<Sample> samples_;
  std::vector<StatusAt> statuses_;
  std::map<int64_t, arm_status_t> latest_;
  bool have_state_ = false, names_ok_ = false;
  Eigen::VectorXd q_, qd_, direction_, goal_, stop_from_, stopped_at_;
  int64_t small_id_ = 0;
  joint_trajectory_t small_{};
};

}  // namespace

int RunArmCheck(const SystemConfig& system, Bus& bus, const ArmCheckOptions& options) {
  ArmCheck check(system, bus, options);
  return check.Run();
}

}  // namespace frontel::bustool
