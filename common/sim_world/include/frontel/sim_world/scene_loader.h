#pragma once
// Scene files (config/scenes/*.yaml) -> Scene. The format:
//
//   name: scenario1
//   floor: {size: [3.0, 3.0]}          # optional: a support at z = 0
//   walls: {half_extent_m: [1.7, 1.7], height_m: 2.2}  # optional: the room
//   tables:                            # boxes from the floor up
//     - {name: table_front, size: [0.6, 1.2, 0.75], pose: {xyz: [0.85, 0, 0]}}
//   objects:
//     - name: mug
//       mesh: {mug: {radius_m: 0.045}} # one key: a procedural shape with its
//                                      # parameters, or file: (PLY/OBJ/STL,
//                                      # relative to the scene file, metres)
//       pose: {xyz: [0.8, 0.2, 0.75], rpy_deg: [0, 0, 30]}
//       scale: 1.0                     # or [sx, sy, sz]
//   pois:
//     - {name: mug, center: [0.8, 0.2, 0.8], radius_m: 0.2}
//
// Poses: xyz in metres plus at most one of rpy (rad), rpy_deg, or quaternion
// [w, x, y, z]; roll-pitch-yaw about fixed x, y, z: R = Rz(yaw) Ry(pitch)
// Rx(roll) (URDF). A table's pose is its bottom centre (it stands on the
// floor); a procedural object's frame is the centre of its footprint, so an
// object resting on a table has pose z = table top. Scene.objects holds the
// tables first (file order), then the floor if any, then the four walls if
// any (is_wall), then the objects (file order). Unknown keys, missing required keys and bad values throw
// config::ConfigError naming the key path (e.g. "objects[1].mesh.mug.wall_m").

#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "frontel/common/config.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

/// A pose in a scene file.
struct PoseParams {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::vector<double> rpy;         ///< roll, pitch, yaw, rad (empty: not given)
  std::vector<double> rpy_deg;     ///< roll, pitch, yaw, degrees
  std::vector<double> quaternion;  ///< w, x, y, z
  template <class V>
  void Visit(V& v) {
    v("xyz", xyz, "position, m");
    v("rpy", rpy, "roll, pitch, yaw about fixed x, y, z, rad", Size(3));
    v("rpy_deg", rpy_deg, "roll, pitch, yaw about fixed x, y, z, degrees", Size(3));
    v("quaternion", quaternion, "orientation w, x, y, z (unit)", Size(4));
  }
  /// Throws config::ConfigError (at `path`) when more than one orientation
  /// is given or the quaternion is not unit length.
  Eigen::Isometry3d ToIsometry(const std::string& path) const;

  static config::Check<std::vector<double>> Size(size_t n) {
    return [n](const std::vector<double>& v) {
      return v.empty() || v.size() == n ? std::string() : "expected " + std::to_string(n) + " numbers";
    };
  }
};

/// Meshes a scene file can name under mesh: (besides file:).
const std::vector<std::string>& ProceduralShapeNames();

/// Reads a triangle mesh (PLY, OBJ, STL, anything assimp reads), all its
/// parts in the file's root frame, units as stored (metres expected).
/// Throws std::runtime_error with assimp's message.
Mesh LoadMeshFile(const std::string& file);

/// Builds one mesh from a mesh: node ({file: ...} or {<shape>: {params}}).
/// Relative files are resolved against base_dir.
Mesh MeshFromYaml(const YAML::Node& node, const std::string& path, const std::string& base_dir);

/// Builds a scene from a parsed scene file; key paths in errors start at
/// `path` ("" for the file's root).
Scene SceneFromYaml(const YAML::Node& root, const std::string& base_dir, const std::string& path = "");

/// Reads a scene file; errors name the file and the key path.
Scene LoadScene(const std::string& file);

/// The folder with the scene files: an explicit folder if given, else
/// $FRONTEL_SCENE_DIR, else ./config/scenes, else config/scenes in the
/// nearest folder above the executable. Throws config::ConfigError.
std::string FindSceneDir(const std::string& explicit_dir = "");

}  // namespace frontel::sim
