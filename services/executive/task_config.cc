#include "services/executive/task_config.h"

#include <filesystem>

#include "frontel/common/config.h"
#include "frontel/sim_world/scene_loader.h"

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

int8_t TaskSpec::Method() const {
  if (method == "srp") return score_request_t::METHOD_SRP;
  if (method == "rcp") return score_request_t::METHOD_RCP;
  if (method == "rcv") return score_request_t::METHOD_RCV;
  if (method == "oracle") return score_request_t::METHOD_ORACLE;
  return score_request_t::METHOD_INVALID;
}

double TaskSpec::MinGain() const {
  if (method == "rcv") return min_gain_voxels;
  if (method == "oracle") return min_gain_points;
  if (method == "random") return 0;
  return min_gain_m2;
}

TaskSpec LoadTask(const std::string& file) {
  namespace fs = std::filesystem;
  TaskSpec task;
  try {
    task = config::Load<TaskSpec>(config::LoadYamlFile(file), "");
  } catch (const config::ConfigError& e) {
    throw config::ConfigError(file + ": " + e.key_path(), std::string(e.what()).substr(e.key_path().size() + 11));
  }
  if (task.task_id.empty()) task.task_id = fs::path(file).stem().string();
  const bool is_path = task.scene.find('/') != std::string::npos || fs::path(task.scene).has_extension();
  if (is_path) {
    const fs::path p(task.scene);
    task.scene_file = p.is_absolute() ? p.string() : (fs::path(file).parent_path() / p).string();
  } else {
    task.scene_file = (fs::path(sim::FindSceneDir()) / (task.scene + ".yaml")).string();
  }
  if (!fs::exists(task.scene_file)) {
    throw config::ConfigError(file + ": scene", "no scene file " + task.scene_file);
  }
  if (task.pois.empty()) {
    for (const auto& p : sim::LoadScene(task.scene_file).pois) {
      task.pois.push_back(TaskPoi{p.name, p.center_W, p.radius_m});
    }
    if (task.pois.empty()) throw config::ConfigError(file + ": pois", "neither the task nor its scene has POIs");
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
  if (task.views.min_latitude_rad >= task.views.max_latitude_rad) {
    throw config::ConfigError(file + ": views", "min_latitude_rad must be below max_latitude_rad");
  }
  return task;
}

std::vector<poi_t> PoisToLcm(const std::vector<TaskPoi>& pois) {
  std::vector<poi_t> out;
  for (const auto& p : pois) {
    poi_t m{};
    m.name = p.name;
    for (int i = 0; i < 3; ++i) m.center_W[i] = p.center_W[i];
    m.radius_m = p.radius_m;
    out.push_back(m);
  }
  return out;
}

}  // namespace frontel::executive
