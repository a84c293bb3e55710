#pragma once
// What the executive is asked to do: a task file (config/tasks/*.yaml). No
// bus: the NBV loop (nbv_loop.h) runs it through its ports.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/config_checks.h"
#include "frontel/common/poi.h"
#include "frontel/common/view_sampling.h"
#include "frontel/executive/collision_checker.h"

namespace frontel::executive {

/// How candidate views are scored: the paper's three scorings and the
/// baselines of `./frontel bench nbv`.
enum class ScoringMethod { kSrp, kRcp, kRcv, kOracle, kRandom };

/// "SRP", "RCP", "RCV", "oracle", "random".
const char* MethodLabel(ScoringMethod method);

/// The virtual sensor the views are scored with (paper Sec. IV-A: 560x540, F = 528).
struct VirtualCameraParams {
  int width = 560;
  int height = 540;
  double f_px = 528.0;
  double min_range_m = 0.5;
  double max_range_m = 4.0;

  template <class V>
  void Visit(V& v) {
    v("width", width, "pixels", config::InRange<int>(1, 8192));
    v("height", height, "pixels", config::InRange<int>(1, 8192));
    v("f_px", f_px, "focal length, pixels", config::Positive<double>());
    v("min_range_m", min_range_m, "nearest depth that counts, m", config::NonNegative<double>());
    v("max_range_m", max_range_m, "farthest depth that counts, m", config::Positive<double>());
  }
  PinholeCamera Camera() const;
};

/// A fixed obstacle of the cell as the robot knows it (a table): a box by
/// its centre, orientation and edges.
struct TaskBox {
  std::string name;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      ///< edges along the box's own x, y, z, m
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();  ///< centre in W, m
  /// Roll, pitch, yaw about fixed x, y, z (R = Rz Ry Rx, as URDF), degrees.
  Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();

  template <class V>
  void Visit(V& v) {
    v("name", name, "label in collision reports", config::NonEmpty());
    v("size", size, "edges along the box's x, y, z, m", config::Check<Eigen::Vector3d>([](const Eigen::Vector3d& e) {
        return (e.array() > 0).all() ? std::string() : std::string("every edge must be > 0");
      }));
    v("center", center_W, "box centre in W, m");
    v("rpy_deg", rpy_deg, "orientation: roll, pitch, yaw about fixed x, y, z, degrees");
  }
};

/// The cell's fixed obstacles, which the planner keeps the arm out of from
/// the start (before anything is observed): the lab's description of its
/// cell, not the simulator's scene.
struct TaskFixtures {
  double floor_z_m = 0.0;        ///< height of the floor's top in W, m (a 10 x 10 m slab below it)
  std::vector<TaskBox> boxes;    ///< tables and other fixed boxes

  template <class V>
  void Visit(V& v) {
    v("floor_z_m", floor_z_m, "height of the floor's top in W, m");
    v("boxes", boxes, "fixed boxes of the cell (tables): name, size, center, rpy_deg");
  }
};

/// A box of space known to be empty (e.g. the robot's own cell).
struct FreeBox {
  Eigen::Vector3d min_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_W = Eigen::Vector3d::Zero();

  template <class V>
  void Visit(V& v) {
    v("min", min_W, "lowest corner in W, m");
    v("max", max_W, "highest corner in W, m");
  }
};

/// A place the arm's base is set down at (a mobile base), with what the
/// arm does there: its own initial scan, then NBV views of the POIs it
/// serves. The map, the TSDF volume and its shifts carry over from one
/// station to the next.
struct TaskStation {
  std::string name;
  Eigen::Vector3d base_xyz = Eigen::Vector3d::Zero();      ///< the base frame's origin in W, m
  Eigen::Vector3d base_rpy_deg = Eigen::Vector3d::Zero();  ///< its orientation (fixed x, y, z), degrees
  /// Names of the POIs served here; empty: every POI no station lists and
  /// no earlier station serves that is reachable from here (some
  /// min_reachable_viewpoints of its viewpoints have an IK solution).
  std::vector<std::string> pois;
  /// The station's initial scan, joint positions; empty: the task's
  /// initial_scan_rad.
  std::vector<std::vector<double>> initial_scan_rad;
  int max_views = 0;  ///< views at this station at most (0: only the task's max_iterations)

  template <class V>
  void Visit(V& v) {
    v("name", name, "label of the station in the report and TASK_STATUS", config::NonEmpty());
    v("base_xyz", base_xyz, "the base's origin in W, m");
    v("base_rpy_deg", base_rpy_deg, "the base's orientation: roll, pitch, yaw about fixed x, y, z, degrees");
    v("pois", pois, "names of the POIs served here ([]: those reachable from here that no station lists)");
    v("initial_scan_rad", initial_scan_rad, "the station's initial scan ([]: the task's initial_scan_rad)");
    v("max_views", max_views, "views at this station at most (0: no limit but max_iterations)",
      config::InRange<int>(0, 1000));
  }
  /// X_WB: the base frame in W.
  Eigen::Isometry3d X_WB() const;
};

/// A task file.
struct TaskSpec {
  std::string task_id;          ///< "" = the file's name without extension
  /// The simulated world the demo runs this task in (config/scenes/NAME.yaml,
  /// for frontel-sim and frontel-eval); a label only to the executive, which
  /// never reads it ("" for a real cell).
  std::string scene;
  std::vector<Poi> pois;    ///< at least one
  TaskFixtures fixtures;        ///< required: the cell's tables and floor
  /// srp | rcp | rcv: the paper's scorings; random | oracle: the baselines
  /// of `./frontel bench nbv` (random: the candidates in a seeded random
  /// order; oracle: frontel-eval's ground-truth gain, an upper bound).
  std::string method = "srp";
  int64_t seed = 1;             ///< random: the order's seed (with the view number)
  int max_iterations = 10;      ///< views taken at most, over every station (paper: 10)
  double min_gain_m2 = 0.002;   ///< stop below this best gain, SRP and RCP (paper)
  double min_gain_voxels = 237; ///< stop below this best gain, RCV (paper)
  double min_gain_points = 1;   ///< stop below this best gain, oracle (true points)
  ViewSphereParams views;
  VirtualCameraParams virtual_camera;
  /// The TSDF volume each view is predicted with (paper Sec. III-C): centred
  /// on the view's POI as frontel-tsdf will centre it (snapped to the grid
  /// it announces in TSDF_STATUS), trimmed by 2 voxels a face, since the
  /// frontels on the volume's faces bound what lies outside it, which no
  /// view can observe (VolumeGrid::PredictedEdge). 0: that edge; else this
  /// edge, m, on the same centre.
  double predicted_volume_m = 0;
  int observe_frames = 3;              ///< frames at rest fused per view
  /// Where the arm goes before the first view (empty: where it is).
  std::vector<double> start_positions_rad;
  /// The predefined scan of the environment before the POIs are cleared
  /// (paper Sec. IV-A): joint positions visited in order by straight joint
  /// moves (checked against the fixtures and the arm itself only: nothing
  /// is observed yet), with an OBSERVE at each.
  std::vector<std::vector<double>> initial_scan_rad;
  /// Space the lab knows is empty although the camera may never see it
  /// (around and below the arm): never an obstacle in the collision map.
  std::vector<FreeBox> known_free;
  /// Score only the viewpoints with some roll that has an IK solution (the
  /// same view is chosen as without: see NbvLoop::BuildCandidates; a no-op
  /// for an arm without closed-form IK). The paper scores all.
  bool prefilter_reachable = true;
  int max_candidates = 100000;       ///< candidates tried per iteration before giving up (IK is cheap; most fail there)
  /// The base's stations, visited in order (a mobile base). Empty: the
  /// base stands where it is, at W, and serves every POI (no BASE_MOVE).
  std::vector<TaskStation> stations;
  /// Where the arm goes before the base moves to a station (a pose that
  /// fits every station; empty: the arm stays as it is).
  std::vector<double> travel_rad;
  /// A POI is reachable from a station when this many of its viewpoints
  /// (latitude, longitude) have a roll with an IK solution there.
  int min_reachable_viewpoints = 12;
  /// The space frontel-tsdf's COLLISION_MAP must cover for this task (its
  /// collision.workspace_min_W / max_W; the planner takes space outside the
  /// map for free): `./frontel demo` writes it into the run's system
  /// configuration (scripts/run_folder.sh). A label to the executive; an
  /// empty box: the system's own.
  FreeBox collision_workspace;

  template <class V>
  void Visit(V& v) {
    v("task_id", task_id, "name of the task in TASK_STATUS and the report (\"\" = file name)");
    v("scene", scene, "the simulated world of the demo (config/scenes/NAME.yaml); not read by the executive");
    v("pois", pois, "points of interest: name, center, radius_m (at least one)");
    v("fixtures", fixtures, "the cell's fixed obstacles: floor_z_m and boxes (required)");
    v("method", method,
      "view scoring: srp (surfel rendering), rcp or rcv (ray casting); baselines: random, oracle "
      "(frontel-eval's ground truth)",
      config::OneOf(kMethods()));
    v("seed", seed, "random: seed of the candidates' order", config::NonNegative<int64_t>());
    v("max_iterations", max_iterations, "views taken at most", config::InRange<int>(1, 1000));
    v("min_gain_m2", min_gain_m2, "stop when the best SRP/RCP gain is below this, m^2",
      config::NonNegative<double>());
    v("min_gain_voxels", min_gain_voxels, "stop when the best RCV gain is below this, voxels",
      config::NonNegative<double>());
    v("min_gain_points", min_gain_points, "stop when the best oracle gain is below this, true points",
      config::NonNegative<double>());
    v("views", views, "candidate views around each POI");
    v("virtual_camera", virtual_camera, "the virtual sensor of the scoring");
    v("predicted_volume_m", predicted_volume_m,
      "TSDF volume edge assumed at each view, m (0: frontel-tsdf's announced edge, less 2 voxels a face)",
      config::NonNegative<double>());
    v("observe_frames", observe_frames, "depth frames at rest fused per view", config::InRange<int>(1, 1000));
    v("start_positions_rad", start_positions_rad, "joint positions to move to before the first view");
    v("initial_scan_rad", initial_scan_rad,
      "joint positions of the initial scan, visited in order with an OBSERVE at each, before POI_INIT");
    v("known_free", known_free, "boxes known to be empty: not obstacles even where unknown");
    v("prefilter_reachable", prefilter_reachable,
      "score only viewpoints with some roll that IK reaches (the same view is chosen; false: score all, as the paper)");
    v("max_candidates", max_candidates, "candidates tried per iteration at most",
      config::InRange<int>(1, 1000000));
    v("stations", stations,
      "the base's stations, visited in order: name, base_xyz, base_rpy_deg, pois, initial_scan_rad, max_views "
      "([]: the base stays at W)");
    v("travel_rad", travel_rad, "joint positions the arm takes before the base moves ([]: as it is)");
    v("collision_workspace", collision_workspace,
      "the box frontel-tsdf's COLLISION_MAP must cover (the demo sets it in the run's system configuration; "
      "min = max: the system's)");
    v("min_reachable_viewpoints", min_reachable_viewpoints,
      "viewpoints of a POI with an IK solution from a station that make it reachable from there",
      config::InRange<int>(1, 100000));
  }

  static std::vector<std::string> kMethods() { return {"srp", "rcp", "rcv", "random", "oracle"}; }
  /// The scoring (kRandom: nothing scores).
  ScoringMethod Method() const;
  bool Scored() const { return method != "random"; }
  /// The stop rule's threshold in the method's unit (random: none).
  double MinGain() const;
};

/// Loads a task file. Throws config::ConfigError naming the file and key
/// (also when `pois` or `fixtures` is missing: the executive has no other
/// source for them).
TaskSpec LoadTask(const std::string& file);

/// The collision checker's boxes for the task's fixtures: its boxes, then
/// the floor as a 10 x 10 x 0.1 m slab whose top is at floor_z_m.
std::vector<FixtureBox> FixtureBoxes(const TaskFixtures& fixtures);

}  // namespace frontel::executive
