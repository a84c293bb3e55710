#include "frontel/executive/task_spec.h"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <set>

#include "frontel/common/config.h"

namespace frontel::executive {

PinholeCamera VirtualCameraParams::Camera() const {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = f_px;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  c.min_range_m = min_range_m;
  c.max_range_m = max_range_m;
  return c;
}

const char* MethodLabel(ScoringMethod method) {
  switch (method) {
    case ScoringMethod::kSrp:
      return "SRP";
    case ScoringMethod::kRcp:
      return "RCP";
    case ScoringMethod::kRcv:
      return "RCV";
    case ScoringMethod::kOracle:
      return "oracle";
    case ScoringMethod::kRandom:
      break;
  }
  return "random";
}

ScoringMethod TaskSpec::Method() const {
  if (method == "srp") return ScoringMethod::kSrp;
  if (method == "rcp") return ScoringMethod::kRcp;
  if (method == "rcv") return ScoringMethod::kRcv;
  if (method == "oracle") return ScoringMethod::kOracle;
  return ScoringMethod::kRandom;
}

double TaskSpec::MinGain() const {
  if (method == "rcv") return min_gain_voxels;
  if (method == "oracle") return min_gain_points;
  if (method == "random") return 0;
  return min_gain_m2;
}

Eigen::Isometry3d TaskStation::X_WB() const {
  const Eigen::Vector3d rpy = base_rpy_deg * (M_PI / 180);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = base_xyz;
  return X;
}

namespace {

/// Keys LoadTask needs from the file itself: defaults would be a cell that
/// is not the user's (a missing table is a collision the planner never sees).
void RequireKeys(const YAML::Node& root, const std::string& file) {
  auto require = [&](const YAML::Node& node, const std::string& at, const char* key, const char* what) {
    const YAML::Node child = node.IsMap() ? node[key] : YAML::Node();
    if (!child.IsDefined() || child.IsNull()) {
      throw config::ConfigError(file + ": " + config::internal::JoinPath(at, key), std::string("required: ") + what);
    }
  };
  require(root, "", "pois", "the points of interest (name, center, radius_m), at least one");
  if (!root["pois"].IsSequence() || root["pois"].size() == 0) {
    throw config::ConfigError(file + ": pois", "expected a list of at least one POI");
  }
  for (size_t i = 0; i < root["pois"].size(); ++i) {
    require(root["pois"][i], "pois[" + std::to_string(i) + "]", "center", "the sphere's centre in W, m");
    require(root["pois"][i], "pois[" + std::to_string(i) + "]", "radius_m", "the sphere's radius, m");
  }
  require(root, "", "fixtures",
          "the cell's fixed obstacles as the robot knows them: {floor_z_m: Z, boxes: [{name, size, center}, ..]}");
  const YAML::Node fixtures = root["fixtures"];
  require(fixtures, "fixtures", "floor_z_m", "the height of the floor's top in W, m");
  require(fixtures, "fixtures", "boxes", "the cell's fixed boxes (tables); [] for none");
  const YAML::Node boxes = fixtures["boxes"];
  for (size_t i = 0; boxes.IsSequence() && i < boxes.size(); ++i) {
    const std::string at = "fixtures.boxes[" + std::to_string(i) + "]";
    require(boxes[i], at, "size", "the box's edges, m");
    require(boxes[i], at, "center", "the box's centre in W, m");
  }
}

}  // namespace

TaskSpec LoadTask(const std::string& file) {
  namespace fs = std::filesystem;
  TaskSpec task;
  try {
    const YAML::Node root = config::LoadYamlFile(file);
    task = config::Load<TaskSpec>(root, "");
    RequireKeys(root, file);
  } catch (const config::ConfigError& e) {
    if (e.key_path().rfind(file + ": ", 0) == 0) throw;
    // (Not cut out of what(): a key holding a NUL byte ends what() early.)
    throw config::ConfigError(file + ": " + e.key_path(), e.problem());
  }
  if (task.task_id.empty()) task.task_id = fs::path(file).stem().string();
  std::set<std::string> names;
  for (size_t i = 0; i < task.fixtures.boxes.size(); ++i) {
    const std::string& name = task.fixtures.boxes[i].name;
    if (!names.insert(name).second || name == "floor") {
      throw config::ConfigError(file + ": fixtures.boxes[" + std::to_string(i) + "].name",
                                "'" + name + "' is taken (names are unique; \"floor\" is the floor's)");
    }
  }
  try {
    task.virtual_camera.Camera().Validate();
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(file + ": virtual_camera", e.what());
  }
  for (size_t i = 0; i < task.known_free.size(); ++i) {
    const auto& b = task.known_free[i];
    if (!(b.min_W.array() < b.max_W.array()).all()) {
      throw config::ConfigError(file + ": known_free[" + std::to_string(i) + "]", "min must be below max on every axis");
    }
  }
  {
    const FreeBox& w = task.collision_workspace;
    if (!(w.min_W == w.max_W) && !(w.min_W.array() < w.max_W.array()).all()) {
      throw config::ConfigError(file + ": collision_workspace", "min must be below max on every axis");
    }
  }
  std::set<std::string> poi_names, station_names, listed;
  for (size_t i = 0; i < task.pois.size(); ++i) {
    if (!poi_names.insert(task.pois[i].name).second && !task.stations.empty()) {
      throw config::ConfigError(file + ": pois[" + std::to_string(i) + "].name",
                                "'" + task.pois[i].name + "' is taken (with stations, POI names are unique)");
    }
  }
  for (size_t i = 0; i < task.stations.size(); ++i) {
    const TaskStation& station = task.stations[i];
    const std::string at = file + ": stations[" + std::to_string(i) + "]";
    if (!station_names.insert(station.name).second) {
      throw config::ConfigError(at + ".name", "'" + station.name + "' is taken (station names are unique)");
    }
    for (size_t k = 0; k < station.pois.size(); ++k) {
      const std::string& name = station.pois[k];
      const std::string key = at + ".pois[" + std::to_string(k) + "]";
      if (!poi_names.count(name)) throw config::ConfigError(key, "no POI named '" + name + "' in pois");
      if (!listed.insert(name).second) {
        throw config::ConfigError(key, "POI '" + name + "' is listed by another station (one station serves a POI)");
      }
    }
  }
  if (task.views.min_latitude_rad >= task.views.max_latitude_rad) {
    throw config::ConfigError(file + ": views", "min_latitude_rad must be below max_latitude_rad");
  }
  return task;
}

std::vector<FixtureBox> FixtureBoxes(const TaskFixtures& fixtures) {
  std::vector<FixtureBox> boxes;
  for (const auto& b : fixtures.boxes) {
    const Eigen::Vector3d rpy = b.rpy_deg * (M_PI / 180);
    FixtureBox box;
    box.name = b.name;
    box.X_WB.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                         Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                         Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                            .toRotationMatrix();
    box.X_WB.translation() = b.center_W;
    box.size = b.size;
    boxes.push_back(box);
  }
  FixtureBox floor;
  floor.name = "floor";
  floor.X_WB.translation() = Eigen::Vector3d(0, 0, fixtures.floor_z_m - 0.05);
  floor.size = Eigen::Vector3d(10, 10, 0.1);
  boxes.push_back(floor);
  return boxes;
}

}  // namespace frontel::executive
