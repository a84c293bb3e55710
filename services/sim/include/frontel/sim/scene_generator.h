#pragma once
// Scene generator: drops a scene's objects onto its tables with Bullet rigid
// body dynamics (single-threaded, fixed step: the same seed gives the same
// poses) and writes the settled poses back to a scene file.
//
// Objects collide as compounds of the convex hulls of their connected
// components (a mug = body hull + handle hull); supports (tables, floor)
// as their bounding boxes. Each object starts at its file pose, moved by a
// seeded random xy offset and yaw about its vertical axis and lifted by
// drop_height_m.

#include <yaml-cpp/yaml.h>

#include <string>

#include "frontel/common/config.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

struct SceneGeneratorParams {
  int seed = 1;
  double xy_jitter_m = 0.03;      ///< uniform in [-j, j] along x and y
  double yaw_jitter_deg = 180.0;  ///< uniform in [-j, j] about the vertical
  double drop_height_m = 0.03;
  double time_step_s = 1.0 / 240.0;
  double max_time_s = 8.0;
  double settle_speed = 0.005;  ///< m/s and rad/s below which a body counts as at rest
  double settle_time_s = 0.5;   ///< every body at rest this long ends the run
  double friction = 0.8;
  double density_kg_m3 = 600.0;
  double collision_margin_m = 0.001;

  template <class V>
  void Visit(V& v) {
    v("seed", seed, "random seed of the drop poses", config::NonNegative<int>());
    v("xy_jitter_m", xy_jitter_m, "random xy offset, uniform in [-j, j], m", config::NonNegative<double>());
    v("yaw_jitter_deg", yaw_jitter_deg, "random yaw, uniform in [-j, j], degrees",
      config::InRange<double>(0, 180));
    v("drop_height_m", drop_height_m, "lift above the file pose before the drop, m",
      config::NonNegative<double>());
    v("time_step_s", time_step_s, "physics step, s", config::InRange<double>(1e-5, 0.05));
    v("max_time_s", max_time_s, "simulated time limit, s", config::Positive<double>());
    v("settle_speed", settle_speed, "speed below which a body is at rest, m/s and rad/s",
      config::Positive<double>());
    v("settle_time_s", settle_time_s, "all bodies at rest this long ends the drop, s",
      config::Positive<double>());
    v("friction", friction, "friction coefficient of every body", config::NonNegative<double>());
    v("density_kg_m3", density_kg_m3, "density of the objects, kg/m^3", config::Positive<double>());
    v("collision_margin_m", collision_margin_m, "Bullet collision margin of the objects, m",
      config::InRange<double>(0.0, 0.05));
  }
};

struct SettleResult {
  double simulated_s = 0;
  bool settled = false;  ///< false: max_time_s ran out first
};

/// Drops every non-support object of `scene` and stores the settled X_WO in
/// it. Throws std::invalid_argument for an object without triangles.
SettleResult SettleScene(Scene& scene, const SceneGeneratorParams& params);

/// `root` (a parsed scene file) with each objects[i].pose replaced by the
/// pose of the i-th non-support object of `scene` (xyz + quaternion w, x, y,
/// z) and relative mesh files re-based from in_dir to out_dir.
YAML::Node WithSettledPoses(const YAML::Node& root, const Scene& scene, const std::string& in_dir,
                            const std::string& out_dir);

/// Reads in_file, settles it, writes out_file (with a header comment naming
/// the source and seed); returns the settled scene.
Scene GenerateScene(const std::string& in_file, const SceneGeneratorParams& params,
                    const std::string& out_file);

}  // namespace frontel::sim
