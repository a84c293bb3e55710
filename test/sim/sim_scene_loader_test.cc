// Scene files: the shipped scenarios load with the layout the paper's cell
// needs, mesh files load through assimp, and every bad input names its key.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/scene_loader.h"
#include "support/test_support.h"

namespace frontel::sim {
namespace {

constexpr double kPoseTolerance = 1e-9;

std::string SceneFile(const std::string& name) {
  return test::SourceDir() + "/config/scenes/" + name + ".yaml";
}

std::string ErrorOf(const std::string& yaml) {
  try {
    SceneFromYaml(YAML::Load(yaml), ".");
  } catch (const config::ConfigError& e) {
    return e.key_path() + " | " + e.what();
  }
  return "no error";
}

TEST(SceneLoaderTest, ShippedScenariosMatchThePapersCell) {
  for (const std::string name : {"scenario1", "scenario2", "test_small"}) {
    SCOPED_TRACE(name);
    const Scene scene = LoadScene(SceneFile(name));
    EXPECT_EQ(scene.name, name);
    int tables = 0, objects = 0;
    for (const auto& o : scene.objects) {
      EXPECT_EQ(CountNonManifoldEdges(o.mesh), 0) << o.name;
      if (o.is_wall) continue;
      if (o.is_table) {
        if (o.name == "floor") continue;
        ++tables;
        // Top at 0.7-0.8 m and its nearest edge 0.6-1.1 m from the base.
        const Eigen::AlignedBox3d box = Bounds(Transformed(o.mesh, o.X_WO));
        EXPECT_GE(box.max().z(), 0.7);
        EXPECT_LE(box.max().z(), 0.8);
        const Eigen::Vector2d nearest =
            box.min().head<2>().cwiseMax(Eigen::Vector2d::Zero()).cwiseMin(box.max().head<2>());
        EXPECT_GE(nearest.norm(), 0.59) << o.name;
        EXPECT_LE(nearest.norm(), 1.1) << o.name;
      } else {
        ++objects;
        // Inside the arm's reach (1.4 m) with room to look down from 0.8 m.
        EXPECT_LT(o.X_WO.translation().head<2>().norm(), 1.1) << o.name;
      }
    }
    EXPECT_GE(tables, 1);
    EXPECT_GE(objects, 2);
  }
  const Scene s1 = LoadScene(SceneFile("scenario1"));
  ASSERT_EQ(s1.pois.size(), 3u);
  for (const auto& poi : s1.pois) EXPECT_DOUBLE_EQ(poi.radius_m, 0.2);
  const Scene s2 = LoadScene(SceneFile("scenario2"));
  ASSERT_EQ(s2.pois.size(), 4u);
  std::set<double> radii;
  for (const auto& poi : s2.pois) radii.insert(poi.radius_m);
  EXPECT_EQ(radii.size(), 4u) << "four POIs of different sizes";
}

TEST(SceneLoaderTest, PosesScaleAndOrientationForms) {
  const Scene scene = SceneFromYaml(YAML::Load(R"(
name: poses
objects:
  - {name: a, mesh: {box: {}}, pose: {xyz: [1, 2, 3], rpy_deg: [0, 0, 90]}}
  - {name: b, mesh: {box: {}}, pose: {xyz: [1, 2, 3], rpy: [0, 0, 1.5707963267948966]}}
  - {name: c, mesh: {box: {}}, pose: {xyz: [1, 2, 3], quaternion: [0.7071067811865476, 0, 0, 0.7071067811865476]}}
  - {name: d, mesh: {box: {size: [1, 1, 1]}}, scale: [2, 3, 4]}
)"),
                                    ".");
  ASSERT_EQ(scene.objects.size(), 4u);
  for (int i = 1; i < 3; ++i) {
    EXPECT_TRUE(scene.objects[i].X_WO.isApprox(scene.objects[0].X_WO, kPoseTolerance)) << i;
  }
  EXPECT_TRUE(
      (scene.objects[0].X_WO.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_NEAR(SignedVolume(scene.objects[3].mesh), 24.0, 1e-6);
}

TEST(SceneLoaderTest, LoadsMeshFilesThroughAssimp) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("frontel_sim_mesh_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {  // A unit tetrahedron, outward winding.
    std::ofstream obj(dir / "tet.obj");
    obj << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  }
  {
    std::ofstream scene(dir / "scene.yaml");
    scene << "name: files\nobjects:\n  - {name: tet, mesh: {file: tet.obj}, scale: 0.5}\n";
  }
  {  // The same tetrahedron as PLY and as STL (unshared vertices: assimp joins them).
    std::ofstream ply(dir / "tet.ply");
    ply << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
           "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
           "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    std::ofstream stl(dir / "tet.stl");
    const char* faces[4][3] = {{"0 0 0", "0 1 0", "1 0 0"},
                               {"0 0 0", "1 0 0", "0 0 1"},
                               {"0 0 0", "0 0 1", "0 1 0"},
                               {"1 0 0", "0 1 0", "0 0 1"}};
    stl << "solid tet\n";
    for (const auto& f : faces) {
      stl << "facet normal 0 0 0\nouter loop\n";
      for (const char* v : f) stl << "vertex " << v << "\n";
      stl << "endloop\nendfacet\n";
    }
    stl << "endsolid tet\n";
  }
  for (const char* file : {"tet.ply", "tet.stl"}) {
    const Mesh mesh = LoadMeshFile((dir / file).string());
    EXPECT_EQ(mesh.triangles.size(), 4u) << file;
    EXPECT_EQ(CountNonManifoldEdges(mesh), 0) << file;
    EXPECT_NEAR(SignedVolume(mesh), 1.0 / 6.0, 1e-7) << file;
  }
  const Scene scene = LoadScene((dir / "scene.yaml").string());
  ASSERT_EQ(scene.objects.size(), 1u);
  EXPECT_EQ(CountNonManifoldEdges(scene.objects[0].mesh), 0);
  EXPECT_NEAR(SignedVolume(scene.objects[0].mesh), 0.125 / 6.0, 1e-7);
  EXPECT_THROW(LoadMeshFile((dir / "missing.ply").string()), std::runtime_error);
  const std::string missing = ErrorOf("name: x\nobjects:\n  - {name: m, mesh: {file: /nonexistent/m.stl}}\n");
  EXPECT_NE(missing.find("objects[0].mesh.file |"), std::string::npos) << missing;
  std::filesystem::remove_all(dir);
}

TEST(SceneLoaderTest, ErrorsNameTheKey) {
  const struct {
    const char* yaml;
    const char* key_path;
  } cases[] = {
      {"name: x\ncolour: red\n", "colour"},
      {"objects: []\n", "name"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, colour: red}\n", "objects[0].colour"},
      {"name: x\nobjects:\n  - {name: a}\n", "objects[0].mesh"},
      {"name: x\nobjects:\n  - {name: a, mesh: {teapot: {}}}\n", "objects[0].mesh.teapot"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}, mug: {}}}\n", "objects[0].mesh"},
      {"name: x\nobjects:\n  - {name: a, mesh: {mug: {radius_m: -1}}}\n", "objects[0].mesh.mug.radius_m"},
      {"name: x\nobjects:\n  - {name: a, mesh: {mug: {wall_m: 0.04}}}\n", "objects[0].mesh.mug"},
      {"name: x\nobjects:\n  - {name: a, mesh: {mug: {handle: 1}}}\n", "objects[0].mesh.mug.handle"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, pose: {xyz: [1, 2]}}\n", "objects[0].pose.xyz"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, pose: {rpy: [0, 0, 0], rpy_deg: [0, 0, 0]}}\n",
       "objects[0].pose"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, pose: {quaternion: [1, 1, 0, 0]}}\n",
       "objects[0].pose.quaternion"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, pose: {xyz: [nan, 0, 0]}}\n",
       "objects[0].pose.xyz[0]"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}, scale: 0}\n", "objects[0].scale"},
      {"name: x\nobjects:\n  - {name: a, mesh: {box: {}}}\n  - {name: a, mesh: {box: {}}}\n",
       "objects[1].name"},
      {"name: x\ntables:\n  - {name: t, size: [1, 1, -1]}\n", "tables[0].size"},
      {"name: x\ntables:\n  - {size: [1, 1, 1]}\n", "tables[0].name"},
      {"name: x\npois:\n  - {name: p, center: [0, 0, 1], radius_m: 0}\n", "pois[0].radius_m"},
      {"name: x\npois:\n  - {name: p}\n", "pois[0].center"},
      {"name: x\npois: {name: p}\n", "pois"},
      {"name: x\nfloor: {size: [3]}\n", "floor.size"},
      // A list or a mapping as a key (found by fuzz_config_loaders: it escaped as yaml-cpp's bad conversion).
      {"name: x\n[1, 2]: 3\n", "(root)"},
      {"name: x\nfloor: {size, [3.4, 3.4]}\n", "floor"},
      {"name: x\nobjects:\n  - {name: a, mesh: {[box]: {}}}\n", "objects[0].mesh"},
  };
  for (const auto& c : cases) {
    const std::string error = ErrorOf(c.yaml);
    EXPECT_EQ(error.substr(0, error.find(" | ")), c.key_path) << c.yaml << "\n-> " << error;
  }
}

TEST(SceneLoaderTest, FileErrorsNameTheFile) {
  try {
    LoadScene(SceneFile("does_not_exist"));
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("does_not_exist.yaml"), std::string::npos) << e.what();
  }
  const auto file =
      std::filesystem::temp_directory_path() / ("frontel_bad_scene_" + std::to_string(::getpid()) + ".yaml");
  { std::ofstream(file) << "name: bad\nobjects:\n  - {name: a, mesh: {box: {size: [1, 1, 0]}}}\n"; }
  try {
    LoadScene(file.string());
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key_path(), "objects[0].mesh.box.size");
    EXPECT_NE(std::string(e.what()).find(file.filename().string()), std::string::npos) << e.what();
  }
  std::filesystem::remove(file);
}

TEST(SceneLoaderTest, FindsTheSceneFolder) {
  const std::string dir = FindSceneDir();
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir) / "scenario1.yaml")) << dir;
  EXPECT_THROW(FindSceneDir("/nonexistent/scenes"), config::ConfigError);
}

}  // namespace
}  // namespace frontel::sim
