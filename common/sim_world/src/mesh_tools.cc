#include "frontel/sim_world/mesh_tools.h"

#include <map>
#include <numeric>
#include <utility>

namespace frontel::sim {

double SignedVolume(const Mesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

int CountNonManifoldEdges(const Mesh& mesh) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& t : mesh.triangles) {
    for (int i = 0; i < 3; ++i) {
      const int a = t[i], b = t[(i + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  int bad = 0;
  for (const auto& [edge, count] : uses) bad += count != 2;
  return bad;
}

int CountInconsistentEdges(const Mesh& mesh) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& t : mesh.triangles) {
    for (int i = 0; i < 3; ++i) ++uses[{t[i], t[(i + 1) % 3]}];
  }
  int bad = 0;
  for (const auto& [edge, count] : uses) bad += count > 1;
  return bad;
}

void Append(Mesh& mesh, const Mesh& part) {
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), part.vertices.begin(), part.vertices.end());
  for (const auto& t : part.triangles) mesh.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
}

Mesh Transformed(const Mesh& mesh, const Eigen::Isometry3d& X_AB) {
  Mesh out = mesh;
  for (auto& v : out.vertices) v = (X_AB * v.cast<double>()).cast<float>();
  return out;
}

Mesh Scaled(const Mesh& mesh, const Eigen::Vector3d& scale) {
  Mesh out = mesh;
  for (auto& v : out.vertices) v = (v.cast<double>().cwiseProduct(scale)).cast<float>();
  if (scale.prod() < 0) {
    for (auto& t : out.triangles) std::swap(t[1], t[2]);
  }
  return out;
}

Eigen::AlignedBox3d Bounds(const Mesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v.cast<double>());
  return box;
}

std::vector<Mesh> ConnectedComponents(const Mesh& mesh) {
  std::vector<int> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& t : mesh.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::map<int, int> component_of_root;
  std::vector<Mesh> parts;
  std::vector<std::map<int, int>> index_maps;
  for (const auto& t : mesh.triangles) {
    const int root = find(t[0]);
    auto [it, added] = component_of_root.try_emplace(root, static_cast<int>(parts.size()));
    if (added) {
      parts.emplace_back();
      index_maps.emplace_back();
    }
    Mesh& part = parts[it->second];
    auto& index_map = index_maps[it->second];
    Eigen::Vector3i local;
    for (int i = 0; i < 3; ++i) {
      auto [vit, new_vertex] = index_map.try_emplace(t[i], static_cast<int>(part.vertices.size()));
      if (new_vertex) part.vertices.push_back(mesh.vertices[t[i]]);
      local[i] = vit->second;
    }
    part.triangles.push_back(local);
  }
  return parts;
}

double SurfaceArea(const Mesh& mesh) {
  double area = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

}  // namespace frontel::sim
