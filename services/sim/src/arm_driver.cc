#include "frontel/sim/arm_driver.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace frontel::sim {
namespace {

// Cubic Hermite basis on s in [0, 1] over a segment of duration h.
void Hermite(const Eigen::VectorXd& q0, const Eigen::VectorXd& v0, const Eigen::VectorXd& q1,
             const Eigen::VectorXd& v1, double h, double s, Eigen::VectorXd* q, Eigen::VectorXd* qd) {
  const double s2 = s * s, s3 = s2 * s;
  *q = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * h * v0 + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * h * v1;
  *qd = ((6 * s2 - 6 * s) * q0 + (3 * s2 - 4 * s + 1) * h * v0 + (-6 * s2 + 6 * s) * q1 +
         (3 * s2 - 2 * s) * h * v1) /
        h;
}

}  // namespace

ArmDriver::ArmDriver(const robot::RobotModel& robot, const ArmDriverParams& params)
    : robot_(robot), params_(params) {
  if (static_cast<int>(params.initial_positions_rad.size()) != robot.num_joints()) {
    throw std::invalid_argument("arm driver: initial_positions_rad needs " +
                                std::to_string(robot.num_joints()) + " values");
  }
  q_ = Eigen::Map<const Eigen::VectorXd>(params.initial_positions_rad.data(), robot.num_joints());
  qd_ = Eigen::VectorXd::Zero(robot.num_joints());
  const std::string problem = robot.CheckPosition(q_);
  if (!problem.empty()) throw std::invalid_argument("arm driver: initial position: " + problem);
}

std::string ArmDriver::Parse(const JointTrajectory& t, std::vector<Knot>* knots) const {
  const int n = robot_.num_joints();
  std::ostringstream why;
  if (static_cast<int>(t.joint_names.size()) != n) {
    why << "trajectory has " << t.joint_names.size() << " joints, the arm " << n;
    return why.str();
  }
  // Map the trajectory's joint order onto the URDF's.
  std::vector<int> index(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k) {
      if (t.joint_names[k] == robot_.joints()[i].name) index[i] = k;
    }
    if (index[i] < 0) return "trajectory lacks joint " + robot_.joints()[i].name;
  }
  if (t.points.empty()) return "trajectory has no points";
  knots->clear();
  for (size_t p = 0; p < t.points.size(); ++p) {
    const JointTrajectoryPoint& point = t.points[p];
    if (point.positions.size() != n || point.velocities.size() != n) {
      why << "point " << p << " has " << point.positions.size() << " joints, the arm " << n;
      return why.str();
    }
    Knot knot{point.time_from_start_s, Eigen::VectorXd(n), Eigen::VectorXd(n)};
    if (!std::isfinite(knot.t) || knot.t < 0 || (p > 0 && knot.t <= knots->back().t)) {
      why << "point " << p << ": time_from_start_s " << knot.t << " is not finite, >= 0 and increasing";
      return why.str();
    }
    for (int i = 0; i < n; ++i) {
      knot.q[i] = point.positions[index[i]];
      knot.qd[i] = point.velocities[index[i]];
      if (!std::isfinite(knot.qd[i])) {
        why << "point " << p << ": " << robot_.joints()[i].name << " velocity is not finite";
        return why.str();
      }
    }
    knots->push_back(std::move(knot));
  }
  return "";
}

std::string ArmDriver::Validate(const JointTrajectory& trajectory) const {
  std::vector<Knot> knots;
  std::string problem = Parse(trajectory, &knots);
  if (!problem.empty()) return problem;
  const int n = robot_.num_joints();
  std::ostringstream why;
  const double start_gap = (knots.front().q - q_).cwiseAbs().maxCoeff();
  if (!(start_gap <= params_.start_tolerance_rad)) {
    why << "first point is " << start_gap << " rad from the arm's position (tolerance "
        << params_.start_tolerance_rad << ")";
    return why.str();
  }
  if (knots.back().qd.cwiseAbs().maxCoeff() > params_.end_velocity_tolerance_rad_s) {
    return "trajectory does not end at rest";
  }
  auto check = [&](const Eigen::VectorXd& q, const Eigen::VectorXd& qd, double t) -> std::string {
    const std::string limit = robot_.CheckPosition(q, 1e-9);
    if (!limit.empty()) {
      std::ostringstream w;
      w << "at t = " << t << " s: " << limit;
      return w.str();
    }
    for (int i = 0; i < n; ++i) {
      const double vmax = robot_.joints()[i].max_velocity_rad_s * (1 + params_.velocity_tolerance);
      if (std::abs(qd[i]) > vmax) {
        std::ostringstream w;
        w << "at t = " << t << " s: " << robot_.joints()[i].name << " velocity " << std::abs(qd[i])
          << " rad/s over the limit " << robot_.joints()[i].max_velocity_rad_s << " rad/s";
        return w.str();
      }
    }
    return "";
  };
  for (const auto& k : knots) {
    problem = check(k.q, k.qd, k.t);
    if (!problem.empty()) return problem;
  }
  // The interpolant between knots, too: Hermite curves can overshoot.
  for (size_t s = 0; s + 1 < knots.size(); ++s) {
    const double h = knots[s + 1].t - knots[s].t;
    for (int j = 1; j < params_.samples_per_segment; ++j) {
      Eigen::VectorXd q, qd;
      const double u = static_cast<double>(j) / params_.samples_per_segment;
      Hermite(knots[s].q, knots[s].qd, knots[s + 1].q, knots[s + 1].qd, h, u, &q, &qd);
      problem = check(q, qd, knots[s].t + u * h);
      if (!problem.empty()) return problem;
    }
  }
  return "";
}

std::string ArmDriver::Start(const JointTrajectory& trajectory, double now_s) {
  if (state_ == ArmState::kMoving) {
    reason_ = "trajectory " + std::to_string(trajectory.id) + " arrived while " +
              std::to_string(trajectory_id_) + " is still moving";
    return reason_;  // the running trajectory keeps going; the new one is refused
  }
  trajectory_id_ = trajectory.id;
  reason_ = Validate(trajectory);
  if (!reason_.empty()) {
    state_ = ArmState::kRejected;
    return reason_;
  }
  Parse(trajectory, &knots_);
  knots_.front().q = q_;  // start exactly where the arm is
  start_s_ = now_s;
  last_update_s_ = now_s;
  state_ = ArmState::kMoving;
  return "";
}

bool ArmDriver::Stop(double now_s, const std::string& why) {
  if (state_ != ArmState::kMoving) return false;
  Update(now_s);
  if (state_ != ArmState::kMoving) return false;  // it finished on its own just now
  state_ = ArmState::kStopped;
  qd_.setZero();
  knots_.clear();
  reason_ = why;
  return true;
}

void ArmDriver::Sample(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd) const {
  if (t <= knots_.front().t) {
    *q = knots_.front().q;
    *qd = Eigen::VectorXd::Zero(q->size());
    return;
  }
  if (t >= knots_.back().t) {
    *q = knots_.back().q;
    *qd = Eigen::VectorXd::Zero(q->size());
    return;
  }
  const auto after =
      std::upper_bound(knots_.begin(), knots_.end(), t, [](double v, const Knot& k) { return v < k.t; });
  const Knot& a = *(after - 1);
  const Knot& b = *after;
  const double h = b.t - a.t;
  Hermite(a.q, a.qd, b.q, b.qd, h, (t - a.t) / h, q, qd);
}

std::vector<Eigen::VectorXd> ArmDriver::Update(double now_s) {
  std::vector<Eigen::VectorXd> passed;
  if (state_ != ArmState::kMoving) {
    qd_.setZero();
    passed.push_back(q_);
    return passed;
  }
  const double t0 = last_update_s_ - start_s_, t1 = now_s - start_s_;
  // Sub-steps so no joint moves more than max_check_step_rad between checks.
  Eigen::VectorXd q_end, qd_end;
  Sample(t1, &q_end, &qd_end);
  const double travel = (q_end - q_).cwiseAbs().maxCoeff();
  const double peak_speed = std::max(qd_.cwiseAbs().maxCoeff(), qd_end.cwiseAbs().maxCoeff());
  const int steps = std::max(
      1, static_cast<int>(std::ceil(std::max(travel, peak_speed * (t1 - t0)) / params_.max_check_step_rad)));
  for (int s = 1; s <= steps; ++s) {
    Eigen::VectorXd q, qd;
    Sample(t0 + (t1 - t0) * s / steps, &q, &qd);
    passed.push_back(q);
  }
  q_ = q_end;
  qd_ = qd_end;
  last_update_s_ = now_s;
  if (t1 >= knots_.back().t) {
    state_ = ArmState::kDone;
    qd_.setZero();
  }
  return passed;
}

}  // namespace frontel::sim
