#include "frontel/robot/robot_model.h"

#include <urdf_parser/urdf_parser.h>
#include <fstream>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <map>
#include <sstream>
#include <stdexcept>

#include "frontel/common/geometry.h"

namespace frontel::robot {
namespace {

KDL::Frame ToKdl(const urdf::Pose& pose) {
  return KDL::Frame(
      KDL::Rotation::Quaternion(pose.rotation.x, pose.rotation.y, pose.rotation.z, pose.rotation.w),
      KDL::Vector(pose.position.x, pose.position.y, pose.position.z));
}

Eigen::Isometry3d ToEigen(const KDL::Frame& f) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = f.M(r, c);
    X.translation()[r] = f.p[r];
  }
  return X;
}

Eigen::Isometry3d ToEigen(const urdf::Pose& pose) { return ToEigen(ToKdl(pose)); }

std::vector<CollisionShape> ShapesOf(const urdf::Link& link) {
  std::vector<CollisionShape> shapes;
  for (const auto& collision : link.collision_array) {
    if (!collision || !collision->geometry) continue;
    CollisionShape shape;
    shape.X_LS = ToEigen(collision->origin);
    switch (collision->geometry->type) {
      case urdf::Geometry::BOX: {
        const auto& box = static_cast<const urdf::Box&>(*collision->geometry);
        shape.type = CollisionShape::Type::kBox;
        shape.size = Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& cylinder = static_cast<const urdf::Cylinder&>(*collision->geometry);
        shape.type = CollisionShape::Type::kCylinder;
        shape.size = Eigen::Vector3d(cylinder.radius, cylinder.length, 0);
        break;
      }
      case urdf::Geometry::SPHERE: {
        const auto& sphere = static_cast<const urdf::Sphere&>(*collision->geometry);
        shape.type = CollisionShape::Type::kSphere;
        shape.size = Eigen::Vector3d(sphere.radius, 0, 0);
        break;
      }
      default:
        throw std::runtime_error("link " + link.name +
                                 ": only box, cylinder and sphere collision shapes are supported");
    }
    shapes.push_back(shape);
  }
  return shapes;
}

}  // namespace

Eigen::Isometry3d RobotParams::HandEye() const {
  return MakePose(hand_eye_position_m, hand_eye_orientation_wxyz);
}

RobotModel RobotModel::FromUrdfFile(const std::string& path, const std::string& base_link,
                                    const std::string& flange_link) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read URDF file " + path);
  std::stringstream xml;
  xml << in.rdbuf();
  return FromUrdfString(xml.str(), base_link, flange_link, path);
}

RobotModel RobotModel::FromUrdfString(const std::string& xml, const std::string& base_link,
                                      const std::string& flange_link, const std::string& where) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  if (!model) throw std::runtime_error("cannot parse " + where + " as URDF");
  if (!model->getLink(base_link)) throw std::runtime_error(where + ": no link '" + base_link + "'");
  if (!model->getLink(flange_link)) throw std::runtime_error(where + ": no link '" + flange_link + "'");

  // Walk up from the flange to the base, then build the chain base -> flange.
  std::vector<urdf::LinkConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr link = model->getLink(flange_link); link; link = link->getParent()) {
    path.push_back(link);
    if (link->name == base_link) break;
  }
  if (path.back()->name != base_link) {
    throw std::runtime_error(where + ": " + flange_link + " is not below " + base_link);
  }
  std::reverse(path.begin(), path.end());

  RobotModel robot;
  // Pose of each chain link at q = 0 relative to the base, for attaching
  // links that hang off the chain by fixed joints (the camera bracket).
  std::map<std::string, std::pair<int, KDL::Frame>> placed;  // link -> (joints before it, X at zero)
  placed[base_link] = {0, KDL::Frame::Identity()};
  KDL::Frame X_zero = KDL::Frame::Identity();
  for (size_t i = 1; i < path.size(); ++i) {
    const urdf::JointConstSharedPtr& joint = path[i]->parent_joint;
    const KDL::Frame X_PJ = ToKdl(joint->parent_to_joint_origin_transform);
    const KDL::Vector axis(joint->axis.x, joint->axis.y, joint->axis.z);
    if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS) {
      if (joint->type == urdf::Joint::REVOLUTE && !joint->limits) {
        throw std::runtime_error(where + ": joint " + joint->name + " has no <limit>");
      }
      robot.chain_.addSegment(KDL::Segment(
          path[i]->name, KDL::Joint(joint->name, X_PJ.p, X_PJ.M * axis, KDL::Joint::RotAxis), X_PJ));
      JointInfo info;
      info.name = joint->name;
      if (joint->type == urdf::Joint::REVOLUTE) {
        info.lower_rad = joint->limits->lower;
        info.upper_rad = joint->limits->upper;
        info.max_velocity_rad_s = joint->limits->velocity;
      } else {
        info.lower_rad = -1e9;
        info.upper_rad = 1e9;
        info.max_velocity_rad_s = joint->limits ? joint->limits->velocity : 0;
      }
      if (!(info.max_velocity_rad_s > 0))
        throw std::runtime_error(where + ": joint " + joint->name + " has no velocity limit");
      robot.joints_.push_back(info);
    } else if (joint->type == urdf::Joint::FIXED) {
      robot.chain_.addSegment(KDL::Segment(path[i]->name, KDL::Joint(joint->name, KDL::Joint::None), X_PJ));
    } else {
      throw std::runtime_error(where + ": joint " + joint->name + " is neither revolute nor fixed");
    }
    X_zero = X_zero * X_PJ;
    placed[path[i]->name] = {static_cast<int>(robot.joints_.size()), X_zero};
  }

  // Links: the chain's, then links fixed to them (e.g. the camera bracket).
  std::vector<urdf::LinkSharedPtr> all;
  model->getLinks(all);
  bool grew = true;
  while (grew) {
    grew = false;
    for (const auto& link : all) {
      if (placed.count(link->name) || !link->parent_joint) continue;
      const auto parent = placed.find(link->parent_joint->parent_link_name);
      if (parent == placed.end() || link->parent_joint->type != urdf::Joint::FIXED) continue;
      placed[link->name] = {
          parent->second.first,
          parent->second.second * ToKdl(link->parent_joint->parent_to_joint_origin_transform)};
      grew = true;
    }
  }
  for (const auto& [name, where_placed] : placed) {
    LinkGeometry geometry;
    geometry.link = name;
    geometry.moved_by_joints = where_placed.first;
    geometry.X_FL_at_zero = ToEigen(where_placed.second);
    geometry.shapes = ShapesOf(*model->getLink(name));
    robot.links_.push_back(std::move(geometry));
  }
  return robot;
}

std::vector<std::string> RobotModel::joint_names() const {
  std::vector<std::string> names;
  for (const auto& j : joints_) names.push_back(j.name);
  return names;
}

Eigen::Isometry3d RobotModel::Flange(const Eigen::VectorXd& q) const {
  if (q.size() != num_joints())
    throw std::invalid_argument("forward kinematics needs " + std::to_string(num_joints()) + " joint values");
  KDL::JntArray joints(num_joints());
  for (int i = 0; i < num_joints(); ++i) joints(i) = q[i];
  KDL::ChainFkSolverPos_recursive solver(chain_);
  KDL::Frame X;
  if (solver.JntToCart(joints, X) < 0) throw std::runtime_error("KDL forward kinematics failed");
  return ToEigen(X);
}

std::vector<Eigen::Isometry3d> RobotModel::LinkPoses(const Eigen::VectorXd& q) const {
  if (q.size() != num_joints())
    throw std::invalid_argument("link poses need " + std::to_string(num_joints()) + " joint values");
  // Pose of the chain after k joints (k = 0..n), then each link relative to it.
  KDL::JntArray joints(num_joints());
  for (int i = 0; i < num_joints(); ++i) joints(i) = q[i];
  std::vector<KDL::Frame> after(num_joints() + 1, KDL::Frame::Identity());
  std::vector<KDL::Frame> after_zero(num_joints() + 1, KDL::Frame::Identity());
  KDL::Frame X = KDL::Frame::Identity(), X0 = KDL::Frame::Identity();
  int k = 0;
  for (const auto& segment : chain_.segments) {
    const bool moving = segment.getJoint().getType() != KDL::Joint::None;
    X = X * segment.pose(moving ? joints(k) : 0.0);
    X0 = X0 * segment.pose(0.0);
    if (moving) {
      ++k;
      after[k] = X;
      after_zero[k] = X0;
    }
  }
  std::vector<Eigen::Isometry3d> poses;
  for (const auto& link : links_) {
    const int j = link.moved_by_joints;
    // X_WL = X_W(after j joints) * (X_W(after j joints at zero))^-1 * X_WL(at zero)
    poses.push_back(ToEigen(after[j]) * ToEigen(after_zero[j]).inverse() * link.X_FL_at_zero);
  }
  return poses;
}

std::string RobotModel::CheckPosition(const Eigen::VectorXd& q, double tolerance_rad) const {
  if (q.size() != num_joints()) {
    return "expected " + std::to_string(num_joints()) + " joint values, got " + std::to_string(q.size());
  }
  for (int i = 0; i < num_joints(); ++i) {
    const auto& j = joints_[i];
    std::ostringstream why;
    if (!std::isfinite(q[i])) {
      why << j.name << " position is not finite";
      return why.str();
    }
    if (q[i] < j.lower_rad - tolerance_rad || q[i] > j.upper_rad + tolerance_rad) {
      why << j.name << " position " << q[i] << " rad outside [" << j.lower_rad << ", " << j.upper_rad << "]";
      return why.str();
    }
  }
  return "";
}

}  // namespace frontel::robot
