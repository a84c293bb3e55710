#include "frontel/bus/lcm_conversions.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace frontel {

Isometry3 PoseFromLcm(const pose_t& pose) {
  return MakePose(
      Eigen::Vector3d(pose.position[0], pose.position[1], pose.position[2]),
      Eigen::Vector4d(pose.orientation[0], pose.orientation[1], pose.orientation[2], pose.orientation[3]));
}

pose_t PoseToLcm(const Isometry3& X) {
  pose_t pose{};
  const Eigen::Quaterniond q(X.rotation());
  for (int i = 0; i < 3; ++i) pose.position[i] = X.translation()[i];
  pose.orientation[0] = q.w();
  pose.orientation[1] = q.x();
  pose.orientation[2] = q.y();
  pose.orientation[3] = q.z();
  return pose;
}

PinholeCamera CameraFromLcm(const camera_intrinsics_t& m) {
  PinholeCamera camera{m.width, m.height, m.fx, m.fy, m.cx, m.cy, m.min_range_m, m.max_range_m};
  camera.Validate();
  return camera;
}

camera_intrinsics_t CameraToLcm(const PinholeCamera& c) {
  camera_intrinsics_t m{};
  m.width = c.width;
  m.height = c.height;
  m.fx = c.fx;
  m.fy = c.fy;
  m.cx = c.cx;
  m.cy = c.cy;
  m.min_range_m = static_cast<float>(c.min_range_m);
  m.max_range_m = static_cast<float>(c.max_range_m);
  return m;
}

namespace {

std::vector<double> ToVector(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
Eigen::VectorXd FromVector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

Poi PoiFromLcm(const poi_t& poi) {
  return Poi{poi.name, Eigen::Vector3d(poi.center_W[0], poi.center_W[1], poi.center_W[2]), poi.radius_m};
}

poi_t PoiToLcm(const Poi& poi) {
  poi_t out{};
  out.name = poi.name;
  for (int i = 0; i < 3; ++i) out.center_W[i] = poi.center_W[i];
  out.radius_m = poi.radius_m;
  return out;
}

JointStates JointStatesFromLcm(const joint_state_t& msg) {
  const size_t n = static_cast<size_t>(std::max(0, msg.num_joints));
  if (msg.num_joints < 0 || msg.names.size() != n || msg.position.size() != n || msg.velocity.size() != n) {
    throw std::invalid_argument("joint state: num_joints disagrees with the arrays");
  }
  return JointStates{msg.utime, msg.names, FromVector(msg.position), FromVector(msg.velocity)};
}

joint_state_t JointStatesToLcm(const JointStates& states) {
  joint_state_t msg{};
  msg.utime = states.utime;
  msg.num_joints = static_cast<int32_t>(states.names.size());
  msg.names = states.names;
  msg.position = ToVector(states.position);
  msg.velocity = ToVector(states.velocity);
  return msg;
}

JointTrajectory TrajectoryFromLcm(const joint_trajectory_t& msg) {
  if (msg.num_joints < 0 || static_cast<int>(msg.joint_names.size()) != msg.num_joints ||
      msg.num_points < 0 || static_cast<int>(msg.points.size()) != msg.num_points) {
    throw std::invalid_argument("trajectory: num_joints or num_points disagrees with the arrays");
  }
  JointTrajectory trajectory{msg.trajectory_id, msg.joint_names, {}};
  trajectory.points.reserve(msg.points.size());
  for (size_t p = 0; p < msg.points.size(); ++p) {
    const joint_trajectory_point_t& point = msg.points[p];
    if (point.num_joints != msg.num_joints || static_cast<int>(point.positions.size()) != msg.num_joints ||
        static_cast<int>(point.velocities.size()) != msg.num_joints) {
      throw std::invalid_argument("trajectory: point " + std::to_string(p) + " has " +
                                  std::to_string(point.num_joints) + " joints, the trajectory " +
                                  std::to_string(msg.num_joints));
    }
    trajectory.points.push_back({point.time_from_start_s, FromVector(point.positions), FromVector(point.velocities)});
  }
  return trajectory;
}

joint_trajectory_t TrajectoryToLcm(const JointTrajectory& trajectory) {
  joint_trajectory_t msg{};
  msg.trajectory_id = trajectory.id;
  msg.num_joints = static_cast<int32_t>(trajectory.joint_names.size());
  msg.joint_names = trajectory.joint_names;
  msg.num_points = static_cast<int32_t>(trajectory.points.size());
  for (const JointTrajectoryPoint& point : trajectory.points) {
    joint_trajectory_point_t out{};
    out.time_from_start_s = point.time_from_start_s;
    out.num_joints = static_cast<int32_t>(point.positions.size());
    out.positions = ToVector(point.positions);
    out.velocities = ToVector(point.velocities);
    msg.points.push_back(std::move(out));
  }
  return msg;
}

std::vector<ScoringView> ScoringViewsFromLcm(const score_request_t& request) {
  const size_t n = static_cast<size_t>(std::max(0, request.num_views));
  if (request.num_views < 0 || request.X_WC.size() != n || request.volume_center_W.size() != n ||
      request.volume_size_m.size() != n) {
    throw std::invalid_argument("num_views " + std::to_string(request.num_views) +
                                " disagrees with the arrays (X_WC " + std::to_string(request.X_WC.size()) +
                                ", volume_center_W " + std::to_string(request.volume_center_W.size()) +
                                ", volume_size_m " + std::to_string(request.volume_size_m.size()) + ")");
  }
  std::vector<ScoringView> views(n);
  for (size_t v = 0; v < n; ++v) {
    const std::string which = "view " + std::to_string(v) + ": ";
    try {
      views[v].X_WC = PoseFromLcm(request.X_WC[v]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(which + "bad X_WC: " + e.what());
    }
    const auto& c = request.volume_center_W[v];
    views[v].volume_center_W = Eigen::Vector3d(c[0], c[1], c[2]);
    if (!views[v].volume_center_W.allFinite()) throw std::invalid_argument(which + "volume_center_W is not finite");
    views[v].volume_size_m = request.volume_size_m[v];
    if (!std::isfinite(views[v].volume_size_m) || views[v].volume_size_m <= 0) {
      throw std::invalid_argument(which + "volume_size_m must be finite and > 0");
    }
  }
  return views;
}

void AppendScoringView(const ScoringView& view, score_request_t* request) {
  request->X_WC.push_back(PoseToLcm(view.X_WC));
  request->volume_center_W.push_back({view.volume_center_W.x(), view.volume_center_W.y(), view.volume_center_W.z()});
  request->volume_size_m.push_back(static_cast<float>(view.volume_size_m));
  request->num_views = static_cast<int32_t>(request->X_WC.size());
}

}  // namespace frontel
