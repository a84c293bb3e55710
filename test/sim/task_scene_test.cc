// The executive reads only its task file, the simulator and the evaluation
// only the scene: the cell is written twice. Every shipped task's POIs and
// fixtures (boxes, floor) must agree with its scene's POIs, tables and floor
// within 1 mm, so the two files cannot drift apart silently; a copy with
// one number changed by 2 mm, in either file, must be caught.

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "frontel/executive/task_spec.h"
#include "frontel/sim_world/scene_loader.h"
#include "support/test_support.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;
constexpr double kToleranceM = 0.001;

/// The scene file a task's `scene` names: config/scenes/NAME.yaml, or a path
/// relative to the task file.
std::string SceneFileOf(const std::string& task_file, const std::string& scene) {
  if (scene.find('/') != std::string::npos || fs::path(scene).has_extension()) {
    const fs::path p(scene);
    return p.is_absolute() ? p.string() : (fs::path(task_file).parent_path() / p).string();
  }
  return test::SourceDir() + "/config/scenes/" + scene + ".yaml";
}

/// True when every point of a has one of b within the tolerance and back.
bool SamePoints(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  auto covered = [](const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
    for (const auto& p : from) {
      bool near = false;
      for (const auto& q : to) near |= (p - q).norm() <= kToleranceM;
      if (!near) return false;
    }
    return true;
  };
  return covered(a, b) && covered(b, a);
}

/// What disagrees between a task and its scene, one line each ("" none).
std::vector<std::string> Disagreements(const executive::TaskSpec& task, const sim::Scene& scene) {
  std::vector<std::string> out;
  // POIs, by name.
  for (const auto& s : scene.pois) {
    const auto it = std::find_if(task.pois.begin(), task.pois.end(),
                                 [&](const Poi& p) { return p.name == s.name; });
    if (it == task.pois.end()) {
      out.push_back("POI " + s.name + ": in the scene, not in the task");
    } else if ((it->center_W - s.center_W).norm() > kToleranceM ||
               std::abs(it->radius_m - s.radius_m) > kToleranceM) {
      out.push_back("POI " + s.name + ": centre or radius differ");
    }
  }
  for (const auto& p : task.pois) {
    if (std::none_of(scene.pois.begin(), scene.pois.end(),
                     [&](const Poi& s) { return s.name == p.name; })) {
      out.push_back("POI " + p.name + ": in the task, not in the scene");
    }
  }
  // Tables against the task's boxes, by name: the box's corners against the table mesh's vertices in W.
  const auto boxes = executive::FixtureBoxes(task.fixtures);
  bool scene_floor = false;
  for (const auto& object : scene.objects) {
    if (!object.is_table) continue;
    std::vector<Eigen::Vector3d> vertices;
    for (const auto& v : object.mesh.vertices) vertices.push_back(object.X_WO * v.cast<double>());
    if (object.name == "floor") {
      scene_floor = true;
      double top = -1e9;
      for (const auto& v : vertices) top = std::max(top, v.z());
      if (std::abs(top - task.fixtures.floor_z_m) > kToleranceM) {
        out.push_back("floor: the scene's top is at " + std::to_string(top) + " m, the task's floor_z_m " +
                      std::to_string(task.fixtures.floor_z_m));
      }
      continue;
    }
    const auto it = std::find_if(boxes.begin(), boxes.end(),
                                 [&](const executive::FixtureBox& b) { return b.name == object.name; });
    if (it == boxes.end()) {
      out.push_back("table " + object.name + ": in the scene, not a fixture of the task");
      continue;
    }
    std::vector<Eigen::Vector3d> corners;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d sign(c & 1 ? 0.5 : -0.5, c & 2 ? 0.5 : -0.5, c & 4 ? 0.5 : -0.5);
      corners.push_back(it->X_WB * sign.cwiseProduct(it->size));
    }
    if (!SamePoints(corners, vertices)) out.push_back("table " + object.name + ": the boxes' corners differ");
  }
  if (!scene_floor) out.push_back("floor: the scene has none, the task's fixtures always do");
  for (const auto& b : boxes) {
    if (b.name == "floor") continue;
    if (std::none_of(scene.objects.begin(), scene.objects.end(),
                     [&](const sim::SceneObject& o) { return o.is_table && o.name == b.name; })) {
      out.push_back("fixture " + b.name + ": in the task, not a table of the scene");
    }
  }
  return out;
}

std::vector<std::string> ShippedTasks() {
  std::vector<std::string> files;
  for (const char* dir : {"/config/tasks", "/test/executive/e2e"}) {
    for (const auto& entry : fs::directory_iterator(test::SourceDir() + dir)) {
      if (entry.path().extension() == ".yaml") files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += "  " + l + "\n";
  return s;
}

TEST(TaskScene, EveryShippedTaskDescribesItsScenesCell) {
  const auto files = ShippedTasks();
  ASSERT_GE(files.size(), 3u) << "scenario1, scenario2 and the CI task";
  for (const auto& file : files) {
    const executive::TaskSpec task = executive::LoadTask(file);
    ASSERT_FALSE(task.scene.empty()) << file << ": a shipped task names the scene the demo runs it in";
    const sim::Scene scene = sim::LoadScene(SceneFileOf(file, task.scene));
    EXPECT_FALSE(task.fixtures.boxes.empty()) << file;
    const auto problems = Disagreements(task, scene);
    EXPECT_TRUE(problems.empty()) << file << " against scene " << task.scene << ":\n" << Joined(problems);
  }
}

/// Every number of a task's pois and fixtures, as (YAML node, label).
void ForEachNumber(YAML::Node root, const std::function<void(YAML::Node, const std::string&)>& f) {
  for (size_t i = 0; i < root["pois"].size(); ++i) {
    YAML::Node poi = root["pois"][i];
    for (int k = 0; k < 3; ++k)
      f(poi["center"][k], "pois[" + std::to_string(i) + "].center[" + std::to_string(k) + "]");
    f(poi["radius_m"], "pois[" + std::to_string(i) + "].radius_m");
  }
  f(root["fixtures"]["floor_z_m"], "fixtures.floor_z_m");
  for (size_t i = 0; i < root["fixtures"]["boxes"].size(); ++i) {
    YAML::Node box = root["fixtures"]["boxes"][i];
    for (const char* key : {"size", "center"}) {
      for (int k = 0; k < 3; ++k) {
        f(box[key][k], "fixtures.boxes[" + std::to_string(i) + "]." + key + "[" + std::to_string(k) + "]");
      }
    }
  }
}

TEST(TaskScene, ANumberChangedBy2mmInTheTaskOrTheSceneIsCaught) {
  const std::string dir = testing::TempDir() + "/task_scene_test";
  fs::create_directories(dir);
  const std::string task_file = test::SourceDir() + "/config/tasks/scenario2.yaml";
  const std::string scene_file = test::SourceDir() + "/config/scenes/scenario2.yaml";
  const sim::Scene scene = sim::LoadScene(scene_file);
  auto load_changed_task = [&](const std::string& label, double delta) {
    YAML::Node root = YAML::LoadFile(task_file);
    ForEachNumber(root, [&](YAML::Node n, const std::string& l) {
      if (l == label) n = n.as<double>() + delta;
    });
    std::ofstream(dir + "/task.yaml") << root;
    return executive::LoadTask(dir + "/task.yaml");
  };
  int numbers = 0;
  ForEachNumber(YAML::LoadFile(task_file), [&](YAML::Node, const std::string& label) {
    ++numbers;
    EXPECT_FALSE(Disagreements(load_changed_task(label, 0.002), scene).empty())
        << label << " + 2 mm went unseen";
    EXPECT_TRUE(Disagreements(load_changed_task(label, 0.0005), scene).empty())
        << label << " + 0.5 mm is within 1 mm";
  });
  EXPECT_EQ(numbers, 4 * 4 + 1 + 2 * 6) << "4 POIs, the floor, 2 boxes";

  // And in the scene: a table's height, a POI's centre, the floor.
  const executive::TaskSpec task = executive::LoadTask(task_file);
  auto changed_scene = [&](const std::function<void(YAML::Node)>& change) {
    YAML::Node root = YAML::LoadFile(scene_file);
    change(root);
    std::ofstream(dir + "/scene.yaml") << root;
    return sim::LoadScene(dir + "/scene.yaml");
  };
  EXPECT_FALSE(Disagreements(task, changed_scene([](YAML::Node r) {
                               r["tables"][1]["size"][2] = r["tables"][1]["size"][2].as<double>() + 0.002;
                             }))
                   .empty());
  EXPECT_FALSE(Disagreements(task, changed_scene([](YAML::Node r) {
                               r["tables"][0]["pose"]["xyz"][0] =
                                   r["tables"][0]["pose"]["xyz"][0].as<double>() - 0.002;
                             }))
                   .empty());
  EXPECT_FALSE(Disagreements(task, changed_scene([](YAML::Node r) {
                               r["pois"][3]["center"][1] = r["pois"][3]["center"][1].as<double>() + 0.002;
                             }))
                   .empty());
  EXPECT_TRUE(
      Disagreements(task, changed_scene([](YAML::Node r) { r["floor"]["thickness_m"] = 0.05; })).empty())
      << "the floor's thickness lies below its top";
  EXPECT_FALSE(Disagreements(task, changed_scene([](YAML::Node r) { r.remove("floor"); })).empty());
  EXPECT_FALSE(Disagreements(task, changed_scene([](YAML::Node r) {
                               r["tables"][0]["pose"]["rpy_deg"] = std::vector<double>{0, 0, 90};
                             }))
                   .empty())
      << "a table turned a quarter";
}

}  // namespace
}  // namespace frontel
