#include "frontel/executive/ik.h"

#include <kdl/chainiksolverpos_lma.hpp>
#include <random>
#include <stdexcept>

#include "frontel/common/time.h"
#include "frontel/executive/kdl_linkage.h"

namespace frontel::executive {
namespace {

KDL::Frame ToKdl(const Eigen::Isometry3d& X) {
  KDL::Frame f;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) f.M(r, c) = X.linear()(r, c);
    f.p[r] = X.translation()[r];
  }
  return f;
}

Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

}  // namespace

InverseKinematics::InverseKinematics(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC,
                                     const IkParams& params)
    : robot_(robot), X_FC_(X_FC), params_(params) {
  // Checked for every arm: a link line that hands KDL another library's Eigen
  // is a defect of the build even while the closed form serves.
  if (const std::string problem = KdlSvdLinkageProblem(); !problem.empty()) throw std::runtime_error(problem);
  // The closed form needs joint axes z, y, y, x, y, x, frames aligned with
  // the base at q = 0, and links 2..6 in one vertical plane: the SMART SiX
  // layout. Read the lengths off the chain rather than trusting constants.
  if (robot.num_joints() != 6) return;
  const KDL::Vector expected_axes[6] = {{0, 0, 1}, {0, 1, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
  std::vector<Eigen::Vector3d> origins;
  KDL::Frame X = KDL::Frame::Identity();
  int k = 0;
  for (const auto& segment : robot.chain().segments) {
    const KDL::Joint& joint = segment.getJoint();
    if (joint.getType() != KDL::Joint::None) {
      const KDL::Vector axis = X.M * joint.JointAxis();
      if ((axis - expected_axes[k]).Norm() > 1e-9) return;
      const KDL::Vector origin = X * joint.JointOrigin();
      origins.emplace_back(origin.x(), origin.y(), origin.z());
      ++k;
    }
    X = X * segment.pose(0.0);
  }
  if (!X.M.UnitX().x() || (X.M.UnitX() - KDL::Vector(1, 0, 0)).Norm() > 1e-9) return;
  const Eigen::Vector3d flange(X.p.x(), X.p.y(), X.p.z());
  const Eigen::Vector3d &p2 = origins[1], &p3 = origins[2], &p5 = origins[4];
  const bool planar = std::abs(p2.y()) < 1e-9 && std::abs(p3.y()) < 1e-9 && std::abs(p5.y()) < 1e-9 &&
                      std::abs(flange.y()) < 1e-9 && std::abs(origins[0].x()) < 1e-9;
  const bool upright = std::abs(p3.x() - p2.x()) < 1e-9 && std::abs(flange.z() - p5.z()) < 1e-9;
  const bool wrist_on_axis =
      std::abs(origins[3].z() - p5.z()) < 1e-9 && std::abs(origins[5].z() - p5.z()) < 1e-9;
  if (!planar || !upright || !wrist_on_axis) return;
  shoulder_offset_ = p2.x();
  shoulder_height_ = p2.z();
  upper_arm_ = p3.z() - p2.z();
  wrist_from_elbow_ = Eigen::Vector2d(p5.x() - p3.x(), p5.z() - p3.z());
  flange_length_ = flange.x() - p5.x();
  analytic_ = params_.method == "auto" && upper_arm_ > 0 && wrist_from_elbow_.norm() > 0;
}

std::vector<Eigen::VectorXd> InverseKinematics::AnalyticBranches(const Eigen::Isometry3d& X_WF,
                                                                 const Eigen::VectorXd& q_current) const {
  std::vector<Eigen::VectorXd> branches;
  if (upper_arm_ <= 0) return branches;  // not the layout the closed form needs
  const Eigen::Vector3d wrist = X_WF.translation() - flange_length_ * X_WF.linear().col(0);
  const double a = upper_arm_, L = wrist_from_elbow_.norm();
  const double beta = std::atan2(wrist_from_elbow_.y(), wrist_from_elbow_.x());
  const double radial = std::hypot(wrist.x(), wrist.y());
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    // Facing the wrist, or turned away from it and reaching over backwards.
    const double q1 =
        radial < 1e-12 ? q_current[0] : std::atan2(wrist.y(), wrist.x()) + (shoulder ? M_PI : 0.0);
    const double rho = (shoulder ? -radial : radial) - shoulder_offset_;
    const double h = wrist.z() - shoulder_height_;
    // Law of cosines: sin(q2 - psi) = (d^2 - a^2 - L^2) / (2 a L), psi the forearm's pitch.
    const double s = (rho * rho + h * h - a * a - L * L) / (2 * a * L);
    if (std::abs(s) > 1.0 + 1e-12) continue;
    const double delta0 = std::asin(std::clamp(s, -1.0, 1.0));
    for (double delta : {delta0, M_PI - delta0}) {
      const double A = a + L * std::sin(delta), B = L * std::cos(delta);
      const double q2 = std::atan2(A * rho - B * h, B * rho + A * h);
      const double q3 = beta - delta;
      // The wrist: R_36 = Rx(q4) Ry(q5) Rx(q6).
      const Eigen::Matrix3d R = (Rz(q1) * Ry(q2 + q3)).transpose() * X_WF.linear();
      const double q5a = std::acos(std::clamp(R(0, 0), -1.0, 1.0));
      for (double q5 : {q5a, -q5a}) {
        double q4, q6;
        if (std::abs(std::sin(q5)) < 1e-9) {
          // Wrist singular: only q4 + q6 is fixed; keep q4 where it is.
          q4 = q_current[3];
          q6 = std::atan2(R(2, 1), R(1, 1)) - (q5 > 0 || R(0, 0) > 0 ? q4 : -q4);
        } else {
          const double sign = std::sin(q5) > 0 ? 1.0 : -1.0;
          q4 = std::atan2(sign * R(1, 0), -sign * R(2, 0));
          q6 = std::atan2(sign * R(0, 1), sign * R(0, 2));
        }
        Eigen::VectorXd q(6);
        q << q1, q2, q3, q4, q5, q6;
        branches.push_back(q);
      }
    }
  }
  return branches;
}

std::optional<Eigen::VectorXd> InverseKinematics::IntoLimits(const Eigen::VectorXd& q,
                                                             const Eigen::VectorXd& q_current) const {
  Eigen::VectorXd out = q;
  for (int i = 0; i < robot_.num_joints(); ++i) {
    const auto& j = robot_.joints()[i];
    double value = q[i] + 2 * M_PI * std::round((q_current[i] - q[i]) / (2 * M_PI));
    while (value > j.upper_rad) value -= 2 * M_PI;
    while (value < j.lower_rad) value += 2 * M_PI;
    if (value > j.upper_rad) return std::nullopt;
    out[i] = value;
  }
  return out;
}

bool InverseKinematics::Matches(const Eigen::VectorXd& q, const Eigen::Isometry3d& X_WF) const {
  const Eigen::Isometry3d X = robot_.Flange(q);
  return (X.translation() - X_WF.translation()).norm() <= params_.position_tolerance_m &&
         Eigen::AngleAxisd(X.linear().transpose() * X_WF.linear()).angle() <= params_.angle_tolerance_rad;
}

std::vector<Eigen::VectorXd> InverseKinematics::SolveNumeric(const Eigen::Isometry3d& X_WF,
                                                             const Eigen::VectorXd& q_current) {
  const int n = robot_.num_joints();
  const KDL::Frame goal = ToKdl(X_WF);
  // Position and orientation errors weighted alike (the KDL default under-weights rotation).
  Eigen::Matrix<double, 6, 1> weights;
  weights << 1, 1, 1, 0.5, 0.5, 0.5;
  KDL::ChainIkSolverPos_LMA solver(robot_.chain(), weights, 1e-10, 300);
  std::mt19937 random(params_.seed + static_cast<unsigned>(draws_++));
  std::vector<Eigen::VectorXd> found;
  const double deadline = MonotonicSeconds() + params_.time_budget_s;
  for (int attempt = 0; attempt < params_.max_restarts && MonotonicSeconds() < deadline; ++attempt) {
    KDL::JntArray seed(n), out(n);
    for (int i = 0; i < n; ++i) {
      const auto& j = robot_.joints()[i];
      // The first seed is the current state: usually the nearest solution.
      seed(i) = attempt == 0 ? q_current[i]
                             : std::uniform_real_distribution<double>(std::max(j.lower_rad, -M_PI),
                                                                      std::min(j.upper_rad, M_PI))(random);
    }
    solver.CartToJnt(seed, goal, out);
    found.push_back(Eigen::Map<const Eigen::VectorXd>(out.data.data(), n));
  }
  return found;
}

std::vector<Eigen::VectorXd> InverseKinematics::Solve(const Eigen::Isometry3d& X_WC,
                                                      const Eigen::VectorXd& q_current) {
  const Eigen::Isometry3d X_WF = FlangeFor(X_WC);
  const auto candidates = analytic_ ? AnalyticBranches(X_WF, q_current) : SolveNumeric(X_WF, q_current);
  std::vector<Eigen::VectorXd> solutions;
  for (const auto& candidate : candidates) {
    const auto q = IntoLimits(candidate, q_current);
    if (!q || !Matches(*q, X_WF)) continue;
    bool known = false;
    for (const auto& s : solutions) known |= (s - *q).cwiseAbs().maxCoeff() < params_.distinct_rad;
    if (!known) solutions.push_back(*q);
  }
  std::sort(solutions.begin(), solutions.end(), [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a - q_current).norm() < (b - q_current).norm();
  });
  return solutions;
}

}  // namespace frontel::executive
