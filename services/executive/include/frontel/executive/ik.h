#pragma once
// Inverse kinematics for a camera pose: every solution within the joint
// limits, sorted by joint distance from the current state. For an
// ortho-parallel arm with a spherical wrist (the SMART SiX) the closed form
// gives all eight branches exactly; any other arm falls back to KDL's
// Levenberg-Marquardt solver from random restarts inside a time budget.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/robot/robot_model.h"

namespace frontel::executive {

struct IkParams {
  double time_budget_s = 0.02;         ///< per pose
  int max_restarts = 200;              ///< random seeds tried at most
  double position_tolerance_m = 1e-4;  ///< a solution's FK must be this close
  double angle_tolerance_rad = 1e-3;
  double distinct_rad = 1e-2;  ///< solutions closer than this (max joint difference) are one
  unsigned seed = 1;
  std::string method = "auto";  ///< auto: closed form where it applies; numeric: always KDL LMA

  template <class V>
  void Visit(V& v) {
    v("method", method, "auto (closed form where the arm allows) or numeric (KDL LMA)",
      config::OneOf({"auto", "numeric"}));
    v("time_budget_s", time_budget_s, "IK time per pose, s", config::Positive<double>());
    v("max_restarts", max_restarts, "random restarts per pose at most", config::InRange<int>(1, 100000));
    v("position_tolerance_m", position_tolerance_m, "FK of a solution must be this close, m",
      config::Positive<double>());
    v("angle_tolerance_rad", angle_tolerance_rad, "and this close in angle, rad", config::Positive<double>());
    v("distinct_rad", distinct_rad, "solutions closer than this are the same", config::Positive<double>());
    v("seed", seed, "random seed");
  }
};

class InverseKinematics {
 public:
  InverseKinematics(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC, const IkParams& params);

  /// Joint solutions putting the camera at X_WC, nearest to q_current first.
  /// Each joint is taken at the 2π-equivalent nearest q_current within its limits.
  std::vector<Eigen::VectorXd> Solve(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd& q_current);

  /// True when the closed form applies to this arm.
  bool analytic() const { return analytic_; }

  /// The closed-form branches for a flange pose (shoulder, elbow, wrist),
  /// before limits; empty where the pose is out of reach.
  std::vector<Eigen::VectorXd> AnalyticBranches(const Eigen::Isometry3d& X_WF,
                                                const Eigen::VectorXd& q_current) const;

  /// The flange pose for a camera pose.
  Eigen::Isometry3d FlangeFor(const Eigen::Isometry3d& X_WC) const { return X_WC * X_FC_.inverse(); }

 private:
  std::vector<Eigen::VectorXd> SolveNumeric(const Eigen::Isometry3d& X_WF, const Eigen::VectorXd& q_current);
  /// q at the 2π-equivalent nearest q_current within the limits, if any.
  std::optional<Eigen::VectorXd> IntoLimits(const Eigen::VectorXd& q, const Eigen::VectorXd& q_current) const;
  bool Matches(const Eigen::VectorXd& q, const Eigen::Isometry3d& X_WF) const;

  const robot::RobotModel& robot_;
  Eigen::Isometry3d X_FC_;
  // Closed-form geometry, read off the URDF at q = 0.
  bool analytic_ = false;
  double shoulder_offset_ = 0, shoulder_height_ = 0, upper_arm_ = 0;
  Eigen::Vector2d wrist_from_elbow_ = Eigen::Vector2d::Zero();  // (along forearm, up) at q = 0
  double flange_length_ = 0;
  IkParams params_;
  unsigned long draws_ = 0;
};

}  // namespace frontel::executive
