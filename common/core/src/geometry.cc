#include "frontel/common/geometry.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace frontel {

bool IsFinite(const Isometry3& X) { return X.matrix().allFinite(); }

Isometry3 MakePose(const Eigen::Vector3d& p_AB, const Eigen::Vector4d& q_AB_wxyz) {
  if (!p_AB.allFinite() || !q_AB_wxyz.allFinite()) {
    throw std::invalid_argument("pose has a non-finite position or orientation");
  }
  const double norm = q_AB_wxyz.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream message;
    message << "pose orientation is not a unit quaternion (norm " << norm << ")";
    throw std::invalid_argument(message.str());
  }
  const Eigen::Quaterniond q(q_AB_wxyz[0], q_AB_wxyz[1], q_AB_wxyz[2], q_AB_wxyz[3]);
  Isometry3 X = Isometry3::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = p_AB;
  return X;
}

Isometry3 LookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W, double roll_rad) {
  const Eigen::Vector3d axis = target_W - eye_W;
  if (!axis.allFinite() || axis.norm() < 1e-9) {
    throw std::invalid_argument("LookAt: eye and target coincide or are not finite");
  }
  const Eigen::Vector3d z_C = axis.normalized();
  const Eigen::Vector3d down_W(0, 0, -1);
  Eigen::Vector3d y_C = down_W - down_W.dot(z_C) * z_C;
  if (y_C.norm() < 1e-9) {
    throw std::invalid_argument("LookAt: optical axis is vertical, image orientation undefined");
  }
  y_C.normalize();
  const Eigen::Vector3d x_C = y_C.cross(z_C);
  Eigen::Matrix3d R_WC;
  R_WC.col(0) = x_C;
  R_WC.col(1) = y_C;
  R_WC.col(2) = z_C;
  Isometry3 X_WC = Isometry3::Identity();
  X_WC.linear() = R_WC * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_WC.translation() = eye_W;
  return X_WC;
}

}  // namespace frontel
