#pragma once
// The simulated world: triangle meshes placed in the world frame W (robot
// base, z up), loaded from config/scenes/*.yaml. The depth camera renders it
// and the arm driver checks the arm against it (the ground truth).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "frontel/common/poi.h"

namespace frontel::sim {

/// An indexed triangle mesh; vertices in metres.
struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  ///< counter-clockwise seen from outside
};

/// One rigid body of the scene: its mesh in its own frame O and its pose X_WO.
struct SceneObject {
  std::string name;
  Mesh mesh;  ///< in the object frame O, already scaled
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  bool is_table = false;  ///< supports (tables, floor): scene generator drops objects onto these
  bool is_wall = false;   ///< the room's walls: static background, neither a support nor a scanned object
};

struct Scene {
  std::string name;
  std::vector<SceneObject> objects;
  std::vector<Poi> pois;  ///< what the scenario reconstructs
};

}  // namespace frontel::sim
