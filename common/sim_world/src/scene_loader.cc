#include "frontel/sim_world/scene_loader.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <numbers>
#include <set>

#include "frontel/common/geometry.h"
#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/procedural_meshes.h"
#include "frontel/common/resources.h"

namespace frontel::sim {
namespace {

using config::ConfigError;
using config::internal::Describe;
using config::internal::JoinPath;

void CheckKeys(const YAML::Node& node, const std::string& path, const std::set<std::string>& allowed,
               const std::set<std::string>& required = {}) {
  if (!node.IsMap())
    throw ConfigError(path.empty() ? "(root)" : path, "expected a mapping, got " + Describe(node));
  std::string known;
  for (const auto& k : allowed) known += (known.empty() ? "" : ", ") + k;
  for (const auto& entry : node) {
    const std::string key = config::KeyName(entry.first, path);
    if (!allowed.count(key))
      throw ConfigError(JoinPath(path, key), "unknown key (known here: " + known + ")");
  }
  for (const auto& key : required) {
    if (!node[key] || node[key].IsNull()) throw ConfigError(JoinPath(path, key), "required key missing");
  }
}

struct WallParams {
  Eigen::Vector2d half_extent_m{1.7, 1.7};
  double height_m = 2.2;
  double thickness_m = 0.05;
  template <class V>
  void Visit(V& v) {
    v("half_extent_m", half_extent_m, "inner faces at x = ±a, y = ±b, m",
      config::Check<Eigen::Vector2d>([](const Eigen::Vector2d& s) {
        return (s.array() > 0).all() ? "" : std::string("every entry must be > 0");
      }));
    v("height_m", height_m, "wall height above the floor, m", config::Positive<double>());
    v("thickness_m", thickness_m, "m", config::Positive<double>());
  }
};

struct FloorParams {
  Eigen::Vector2d size{3.0, 3.0};
  double thickness_m = 0.02;
  template <class V>
  void Visit(V& v) {
    v("size", size, "extent along x, y, centred on the world origin, m",
      config::Check<Eigen::Vector2d>([](const Eigen::Vector2d& s) {
        return (s.array() > 0).all() ? "" : std::string("every entry must be > 0");
      }));
    v("thickness_m", thickness_m, "slab below z = 0, m", config::Positive<double>());
  }
};

struct TableParams {
  std::string name;
  Eigen::Vector3d size{0.6, 1.2, 0.75};
  PoseParams pose;
  template <class V>
  void Visit(V& v) {
    v("name", name, "unique name", config::NonEmpty());
    v("size", size, "extents x, y and height z, m", BoxParams::PositiveVector());
    v("pose", pose, "pose of the bottom centre (on the floor)");
  }
};

template <class P>
P LoadRequired(const YAML::Node& node, const std::string& path, const std::set<std::string>& required) {
  if (node.IsMap()) {
    for (const auto& key : required) {
      if (!node[key] || node[key].IsNull()) throw ConfigError(JoinPath(path, key), "required key missing");
    }
  }
  return config::Load<P>(node, path);
}

template <class P>
Mesh Build(const YAML::Node& node, const std::string& path, Mesh (*make)(const P&)) {
  const P params = config::Load<P>(node, path);
  try {
    return make(params);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, e.what());
  }
}

using Maker = std::function<Mesh(const YAML::Node&, const std::string&)>;

const std::map<std::string, Maker>& Makers() {
  static const std::map<std::string, Maker> makers{
      {"box", [](const YAML::Node& n, const std::string& p) { return Build<BoxParams>(n, p, &MakeBox); }},
      {"mug", [](const YAML::Node& n, const std::string& p) { return Build<MugParams>(n, p, &MakeMug); }},
      {"bowl", [](const YAML::Node& n, const std::string& p) { return Build<BowlParams>(n, p, &MakeBowl); }},
      {"l_block",
       [](const YAML::Node& n, const std::string& p) { return Build<LBlockParams>(n, p, &MakeLBlock); }},
      {"stacked_boxes",
       [](const YAML::Node& n, const std::string& p) {
         return Build<StackedBoxesParams>(n, p, &MakeStackedBoxes);
       }},
      {"shelf",
       [](const YAML::Node& n, const std::string& p) { return Build<ShelfParams>(n, p, &MakeShelf); }},
      {"sphere",
       [](const YAML::Node& n, const std::string& p) { return Build<SphereParams>(n, p, &MakeSphere); }},
      {"cylinder",
       [](const YAML::Node& n, const std::string& p) { return Build<CylinderParams>(n, p, &MakeCylinder); }},
  };
  return makers;
}

Eigen::Vector3d ParseScale(const YAML::Node& node, const std::string& path) {
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  if (!node || node.IsNull()) return scale;
  if (node.IsScalar()) {
    scale.setConstant(config::internal::ParseScalar<double>(node, path));
  } else if (node.IsSequence() && node.size() == 3) {
    for (int i = 0; i < 3; ++i)
      scale[i] = config::internal::ParseScalar<double>(node[i], path + "[" + std::to_string(i) + "]");
  } else {
    throw ConfigError(path, "expected a number or a list of 3 numbers, got " + Describe(node));
  }
  if ((scale.array() <= 0).any()) throw ConfigError(path, "every scale factor must be > 0");
  return scale;
}

void AddMeshNode(const aiScene* scene, const aiNode* node, const aiMatrix4x4& X_parent, Mesh& out) {
  const aiMatrix4x4 X = X_parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
    const int offset = static_cast<int>(out.vertices.size());
    for (unsigned i = 0; i < mesh->mNumVertices; ++i) {
      const aiVector3D p = X * mesh->mVertices[i];
      out.vertices.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines left by triangulation
      out.triangles.emplace_back(offset + static_cast<int>(face.mIndices[0]),
                                 offset + static_cast<int>(face.mIndices[1]),
                                 offset + static_cast<int>(face.mIndices[2]));
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) AddMeshNode(scene, node->mChildren[c], X, out);
}

// The problem text of a ConfigError, to re-raise it with the file name.
std::string Problem(const ConfigError& e) {
  const std::string prefix = "config '" + e.key_path() + "': ";
  const std::string what = e.what();
  return what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what;
}

}  // namespace

Eigen::Isometry3d PoseParams::ToIsometry(const std::string& path) const {
  const int given = !rpy.empty() + !rpy_deg.empty() + !quaternion.empty();
  if (given > 1) throw ConfigError(path, "give at most one of rpy, rpy_deg, quaternion");
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = xyz;
  if (!quaternion.empty()) {
    try {
      return MakePose(xyz, Eigen::Vector4d(quaternion[0], quaternion[1], quaternion[2], quaternion[3]));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(JoinPath(path, "quaternion"), e.what());
    }
  }
  std::vector<double> angles = rpy;
  if (!rpy_deg.empty()) {
    angles = rpy_deg;
    for (auto& a : angles) a *= std::numbers::pi / 180;
  }
  if (!angles.empty()) {
    X.linear() = (Eigen::AngleAxisd(angles[2], Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(angles[1], Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(angles[0], Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  }
  return X;
}

const std::vector<std::string>& ProceduralShapeNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [name, maker] : Makers()) n.push_back(name);
    return n;
  }();
  return names;
}

Mesh LoadMeshFile(const std::string& file) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw std::runtime_error("cannot read mesh '" + file + "': " + importer.GetErrorString());
  }
  Mesh mesh;
  AddMeshNode(scene, scene->mRootNode, aiMatrix4x4(), mesh);
  if (mesh.triangles.empty()) throw std::runtime_error("mesh '" + file + "' has no triangles");
  return mesh;
}

Mesh MeshFromYaml(const YAML::Node& node, const std::string& path, const std::string& base_dir) {
  std::set<std::string> allowed{"file"};
  for (const auto& name : ProceduralShapeNames()) allowed.insert(name);
  CheckKeys(node, path, allowed);
  if (node.size() != 1) throw ConfigError(path, "expected exactly one of file or a shape name");
  const std::string key = config::KeyName(node.begin()->first, path);
  const std::string key_path = JoinPath(path, key);
  if (key == "file") {
    const std::string name = config::internal::ParseScalar<std::string>(node["file"], key_path);
    std::filesystem::path file(name);
    if (file.is_relative()) file = std::filesystem::path(base_dir) / file;
    try {
      return LoadMeshFile(file.string());
    } catch (const std::runtime_error& e) {
      throw ConfigError(key_path, e.what());
    }
  }
  return Makers().at(key)(node[key], key_path);
}

Scene SceneFromYaml(const YAML::Node& root, const std::string& base_dir, const std::string& path) {
  CheckKeys(root, path, {"name", "floor", "walls", "tables", "objects", "pois"}, {"name"});
  Scene scene;
  scene.name = config::internal::ParseScalar<std::string>(root["name"], JoinPath(path, "name"));
  std::set<std::string> names;
  auto unique = [&names](const std::string& name, const std::string& at) {
    if (!names.insert(name).second) throw ConfigError(at, "duplicate object name '" + name + "'");
  };
  auto list = [&root, &path](const char* key) {
    const YAML::Node node = root[key];
    if (node && !node.IsNull() && !node.IsSequence()) {
      throw ConfigError(JoinPath(path, key), "expected a list, got " + Describe(node));
    }
    return node;
  };

  const YAML::Node tables = list("tables");
  for (size_t i = 0; tables && i < tables.size(); ++i) {
    const std::string at = JoinPath(path, "tables") + "[" + std::to_string(i) + "]";
    const auto table = LoadRequired<TableParams>(tables[i], at, {"name", "size"});
    unique(table.name, JoinPath(at, "name"));
    SceneObject object;
    object.name = table.name;
    object.mesh = MakeBox(BoxParams{table.size});
    object.X_WO = table.pose.ToIsometry(JoinPath(at, "pose"));
    object.is_table = true;
    scene.objects.push_back(std::move(object));
  }
  if (const YAML::Node floor = root["floor"]; floor) {
    const auto params = config::Load<FloorParams>(floor, JoinPath(path, "floor"));
    unique("floor", JoinPath(path, "floor"));
    SceneObject object;
    object.name = "floor";
    object.mesh = MakeBox(Eigen::Vector3d(-params.size.x() / 2, -params.size.y() / 2, -params.thickness_m),
                          Eigen::Vector3d(params.size.x() / 2, params.size.y() / 2, 0));
    object.is_table = true;
    scene.objects.push_back(std::move(object));
  }
  if (const YAML::Node walls = root["walls"]; walls) {
    // Four walls around the origin: what a camera sees across the room, so
    // free space gets carved (depth pixels with no return carve nothing).
    const auto params = config::Load<WallParams>(walls, JoinPath(path, "walls"));
    const double x = params.half_extent_m.x(), y = params.half_extent_m.y(), t = params.thickness_m,
                 h = params.height_m;
    const std::pair<const char*, std::pair<Eigen::Vector3d, Eigen::Vector3d>> sides[] = {
        {"wall_x+", {{x, -y - t, 0}, {x + t, y + t, h}}},
        {"wall_x-", {{-x - t, -y - t, 0}, {-x, y + t, h}}},
        {"wall_y+", {{-x, y, 0}, {x, y + t, h}}},
        {"wall_y-", {{-x, -y - t, 0}, {x, -y, h}}}};
    for (const auto& [name, corners] : sides) {
      unique(name, JoinPath(path, "walls"));
      SceneObject object;
      object.name = name;
      object.mesh = MakeBox(corners.first, corners.second);
      object.is_wall = true;
      scene.objects.push_back(std::move(object));
    }
  }
  const YAML::Node objects = list("objects");
  for (size_t i = 0; objects && i < objects.size(); ++i) {
    const std::string at = JoinPath(path, "objects") + "[" + std::to_string(i) + "]";
    const YAML::Node node = objects[i];
    CheckKeys(node, at, {"name", "mesh", "pose", "scale"}, {"name", "mesh"});
    SceneObject object;
    object.name = config::internal::ParseScalar<std::string>(node["name"], JoinPath(at, "name"));
    if (object.name.empty()) throw ConfigError(JoinPath(at, "name"), "must not be empty");
    unique(object.name, JoinPath(at, "name"));
    const Eigen::Vector3d scale = ParseScale(node["scale"], JoinPath(at, "scale"));
    object.mesh = Scaled(MeshFromYaml(node["mesh"], JoinPath(at, "mesh"), base_dir), scale);
    object.X_WO =
        config::Load<PoseParams>(node["pose"], JoinPath(at, "pose")).ToIsometry(JoinPath(at, "pose"));
    scene.objects.push_back(std::move(object));
  }
  const YAML::Node pois = list("pois");
  std::set<std::string> poi_names;
  for (size_t i = 0; pois && i < pois.size(); ++i) {
    const std::string at = JoinPath(path, "pois") + "[" + std::to_string(i) + "]";
    const auto poi = LoadRequired<Poi>(pois[i], at, {"name", "center"});
    if (!poi_names.insert(poi.name).second)
      throw ConfigError(JoinPath(at, "name"), "duplicate POI name '" + poi.name + "'");
    scene.pois.push_back(poi);
  }
  return scene;
}

Scene LoadScene(const std::string& file) {
  const YAML::Node root = config::LoadYamlFile(file);
  try {
    return SceneFromYaml(root, std::filesystem::path(file).parent_path().string());
  } catch (const ConfigError& e) {
    throw ConfigError(e.key_path(), "in " + file + ": " + Problem(e));
  }
}

std::string FindSceneDir(const std::string& explicit_dir) {
  return FindResourceDir(explicit_dir, "FRONTEL_SCENE_DIR", "config/scenes");
}

}  // namespace frontel::sim
