#pragma once
// The arm from its URDF: a KDL chain from the base (world frame W) to the
// flange, joint limits and speeds, forward kinematics, and the collision
// primitives of every link. Built with liburdfdom and our own URDF -> KDL
// conversion (Debian's kdl_parser drags in ROS).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <memory>
#include <string>
#include <vector>

#include "frontel/common/config_checks.h"

namespace frontel::robot {

struct JointInfo {
  std::string name;
  double lower_rad = 0;
  double upper_rad = 0;
  double max_velocity_rad_s = 0;
};

/// A collision primitive fixed to a link, X_LS its pose in the link frame.
struct CollisionShape {
  enum class Type { kBox, kCylinder, kSphere };
  Type type = Type::kBox;
  Eigen::Vector3d size =
      Eigen::Vector3d::Zero();  ///< box: x y z edges; cylinder: radius, length (along z); sphere: radius
  Eigen::Isometry3d X_LS = Eigen::Isometry3d::Identity();
};

struct LinkGeometry {
  std::string link;
  int moved_by_joints = 0;  ///< the link moves with the first this-many chain joints
  Eigen::Isometry3d X_FL_at_zero = Eigen::Isometry3d::Identity();
  std::vector<CollisionShape> shapes;
};

/// Which robot and where its camera is (config section `robot`).
struct RobotParams {
  std::string urdf = "robots/comau_smart_six.urdf";  ///< relative to the config folder, or absolute
  std::string base_link = "base_link";
  std::string flange_link = "link_6";
  /// Hand-eye X_FC: camera pose in the flange frame (camera z = flange x,
  /// image up = flange z; 6 cm above and 5 cm ahead of the flange).
  Eigen::Vector3d hand_eye_position_m = Eigen::Vector3d(0.05, 0.0, 0.06);
  Eigen::Vector4d hand_eye_orientation_wxyz = Eigen::Vector4d(0.5, -0.5, 0.5, -0.5);

  template <class V>
  void Visit(V& v) {
    v("urdf", urdf, "URDF file, relative to the folder of system.yaml or absolute", config::NonEmpty());
    v("base_link", base_link, "URDF link that is the world frame W", config::NonEmpty());
    v("flange_link", flange_link, "URDF link the camera is mounted on", config::NonEmpty());
    v("hand_eye_position_m", hand_eye_position_m, "X_FC translation: camera origin in the flange frame, m");
    v("hand_eye_orientation_wxyz", hand_eye_orientation_wxyz, "X_FC rotation, unit quaternion w x y z");
  }

  /// X_FC; throws std::invalid_argument if the quaternion is not unit length.
  Eigen::Isometry3d HandEye() const;
};

class RobotModel {
 public:
  /// Throws std::runtime_error naming the file and the problem (unreadable,
  /// not URDF, no chain between the links, a joint without limits).
  static RobotModel FromUrdfFile(const std::string& path, const std::string& base_link,
                                 const std::string& flange_link);
  /// `where` names the source in error messages.
  static RobotModel FromUrdfString(const std::string& xml, const std::string& base_link,
                                   const std::string& flange_link, const std::string& where = "URDF text");

  int num_joints() const { return static_cast<int>(joints_.size()); }
  const std::vector<JointInfo>& joints() const { return joints_; }
  std::vector<std::string> joint_names() const;
  const KDL::Chain& chain() const { return chain_; }
  const std::vector<LinkGeometry>& links() const { return links_; }

  /// X_WF, the flange in the world (base) frame. q in chain order.
  Eigen::Isometry3d Flange(const Eigen::VectorXd& q) const;
  /// X_WL of every link in links(), same order.
  std::vector<Eigen::Isometry3d> LinkPoses(const Eigen::VectorXd& q) const;

  /// "" when q has num_joints finite values within the limits (plus
  /// tolerance_rad); else the first violation, naming the joint.
  std::string CheckPosition(const Eigen::VectorXd& q, double tolerance_rad = 0.0) const;

 private:
  RobotModel() = default;
  std::vector<JointInfo> joints_;
  KDL::Chain chain_;
  std::vector<LinkGeometry> links_;
};

}  // namespace frontel::robot
