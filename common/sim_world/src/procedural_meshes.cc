#include "frontel/sim_world/procedural_meshes.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "frontel/sim_world/mesh_tools.h"

namespace frontel::sim {
namespace {

constexpr double kPi = std::numbers::pi;

void AddQuad(Mesh& mesh, int a, int b, int c, int d) {
  mesh.triangles.emplace_back(a, b, c);
  mesh.triangles.emplace_back(a, c, d);
}

// A tube of square section swept along a polyline (closed at both ends).
// Winding follows the path's handedness, so the part is flipped to face out.
Mesh MakeSquareTube(const std::vector<Eigen::Vector3d>& path, const Eigen::Vector3d& binormal, double side) {
  Mesh tube;
  const double h = side / 2;
  for (size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector3d tangent =
        (path[std::min(i + 1, path.size() - 1)] - path[i > 0 ? i - 1 : 0]).normalized();
    const Eigen::Vector3d normal = binormal.cross(tangent).normalized();
    for (const auto& [sn, sb] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
      tube.vertices.push_back((path[i] + h * (sn * normal + sb * binormal)).cast<float>());
    }
  }
  const int rings = static_cast<int>(path.size());
  for (int i = 0; i + 1 < rings; ++i) {
    for (int k = 0; k < 4; ++k) {
      const int a = 4 * i + k, b = 4 * i + (k + 1) % 4;
      AddQuad(tube, a, b, b + 4, a + 4);
    }
  }
  AddQuad(tube, 3, 2, 1, 0);
  const int last = 4 * (rings - 1);
  AddQuad(tube, last, last + 1, last + 2, last + 3);
  if (SignedVolume(tube) < 0) {
    for (auto& t : tube.triangles) std::swap(t[1], t[2]);
  }
  return tube;
}

}  // namespace

Mesh MakeBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Mesh box;
  for (int i = 0; i < 8; ++i) {
    box.vertices.emplace_back(static_cast<float>(i & 1 ? hi.x() : lo.x()),
                              static_cast<float>(i & 2 ? hi.y() : lo.y()),
                              static_cast<float>(i & 4 ? hi.z() : lo.z()));
  }
  // Corner index = x + 2y + 4z; each quad counter-clockwise seen from outside.
  AddQuad(box, 0, 2, 3, 1);  // -z
  AddQuad(box, 4, 5, 7, 6);  // +z
  AddQuad(box, 0, 1, 5, 4);  // -y
  AddQuad(box, 2, 6, 7, 3);  // +y
  AddQuad(box, 0, 4, 6, 2);  // -x
  AddQuad(box, 1, 3, 7, 5);  // +x
  return box;
}

Mesh MakeBox(const BoxParams& p) {
  const Eigen::Vector3d half(p.size.x() / 2, p.size.y() / 2, 0);
  return MakeBox(-half, half + Eigen::Vector3d(0, 0, p.size.z()));
}

Mesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments) {
  if (profile.size() < 3 || profile.front().x() != 0 || profile.back().x() != 0) {
    throw std::invalid_argument("MakeLathe: the profile must have >= 3 points and start and end on the axis");
  }
  Mesh mesh;
  // Vertex index per (profile point, angle); points on the axis are shared.
  std::vector<std::vector<int>> index(profile.size(), std::vector<int>(segments));
  for (size_t i = 0; i < profile.size(); ++i) {
    const double r = profile[i].x(), z = profile[i].y();
    for (int j = 0; j < segments; ++j) {
      if (r == 0 && j > 0) {
        index[i][j] = index[i][0];
        continue;
      }
      const double phi = 2 * kPi * j / segments;
      index[i][j] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.emplace_back(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                                 static_cast<float>(z));
    }
  }
  for (size_t i = 0; i + 1 < profile.size(); ++i) {
    for (int j = 0; j < segments; ++j) {
      const int jn = (j + 1) % segments;
      const int a = index[i][j], b = index[i + 1][j], c = index[i + 1][jn], d = index[i][jn];
      // (d - a) x (c - a) ~ e_phi x profile tangent: outward for a profile
      // that keeps the solid on its left.
      if (a != d) mesh.triangles.emplace_back(a, d, c);
      if (b != c) mesh.triangles.emplace_back(a, c, b);
    }
  }
  return mesh;
}

Mesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon, double height, int fan_center) {
  const int n = static_cast<int>(polygon.size());
  Mesh mesh;
  for (int level = 0; level < 2; ++level) {
    for (const auto& p : polygon) {
      mesh.vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                 static_cast<float>(level * height));
    }
  }
  for (int k = 1; k + 1 < n; ++k) {
    const int b = (fan_center + k) % n, c = (fan_center + k + 1) % n;
    mesh.triangles.emplace_back(fan_center + n, b + n, c + n);  // top, +z
    mesh.triangles.emplace_back(fan_center, c, b);              // bottom, -z
  }
  for (int i = 0; i < n; ++i) AddQuad(mesh, i, (i + 1) % n, (i + 1) % n + n, i + n);
  return mesh;
}

Mesh MakeMug(const MugParams& p) {
  if (p.wall_m * 2 >= p.radius_m || p.wall_m >= p.height_m) {
    throw std::invalid_argument("mug: wall_m must be < radius_m / 2 and < height_m");
  }
  const double r_in = p.radius_m - p.wall_m;
  Mesh mug = MakeLathe({{0, 0},
                        {p.radius_m, 0},
                        {p.radius_m, p.height_m},
                        {r_in, p.height_m},
                        {r_in, p.wall_m},
                        {0, p.wall_m}},
                       p.segments);
  // Handle: a half ring on +x in the xz-plane whose ends sink into the wall.
  const double centre_x = p.radius_m - p.wall_m / 2;
  const double centre_z = p.height_m / 2;
  const double reach = std::min(p.handle_radius_m, p.height_m / 2 - p.handle_thickness_m);
  std::vector<Eigen::Vector3d> path;
  constexpr int kHandleSteps = 16;
  for (int i = 0; i <= kHandleSteps; ++i) {
    const double a = -kPi / 2 + kPi * i / kHandleSteps;
    path.emplace_back(centre_x + p.handle_radius_m * std::cos(a), 0, centre_z + reach * std::sin(a));
  }
  Append(mug, MakeSquareTube(path, Eigen::Vector3d::UnitY(), p.handle_thickness_m));
  return mug;
}

Mesh MakeBowl(const BowlParams& p) {
  if (p.wall_m * 2 >= p.radius_m || p.wall_m >= p.height_m || p.base_radius_m >= p.radius_m - p.wall_m) {
    throw std::invalid_argument(
        "bowl: need wall_m < radius_m / 2, wall_m < height_m, base_radius_m < radius_m - wall_m");
  }
  std::vector<Eigen::Vector2d> profile{{0, 0}};
  const double r_in = p.radius_m - p.wall_m;
  for (int k = 0; k <= p.rings; ++k) {  // outer wall, foot to rim
    const double s = kPi / 2 * k / p.rings;
    profile.emplace_back(p.base_radius_m + (p.radius_m - p.base_radius_m) * std::sin(s),
                         p.height_m * (1 - std::cos(s)));
  }
  for (int k = p.rings; k > 0; --k) {  // inner wall, rim to the bottom
    const double s = kPi / 2 * k / p.rings;
    profile.emplace_back(r_in * std::sin(s), p.wall_m + (p.height_m - p.wall_m) * (1 - std::cos(s)));
  }
  profile.emplace_back(0, p.wall_m);
  return MakeLathe(profile, p.segments);
}

Mesh MakeLBlock(const LBlockParams& p) {
  if (p.thickness_m >= p.length_m || p.thickness_m >= p.height_m) {
    throw std::invalid_argument("l_block: thickness_m must be < length_m and < height_m");
  }
  // The L in the (x, z) plane, counter-clockwise seen from -y, extruded
  // along -y then centred; the fan starts at the inner (reflex) corner.
  const double t = p.thickness_m;
  const std::vector<Eigen::Vector2d> l{{0, 0}, {p.length_m, 0}, {p.length_m, t},
                                       {t, t}, {t, p.height_m}, {0, p.height_m}};
  const Mesh flat = MakeExtrusion(l, p.depth_m, 3);
  // Rotation x -> x, y -> z, z -> -y keeps the winding (det = +1).
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  X.translation() = Eigen::Vector3d(-p.length_m / 2, p.depth_m / 2, 0);
  return Transformed(flat, X);
}

Mesh MakeStackedBoxes(const StackedBoxesParams& p) {
  Mesh stack;
  Eigen::Vector3d size = p.base_size;
  double z = 0;
  for (int i = 0; i < p.count; ++i) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() =
        Eigen::AngleAxisd(p.yaw_step_deg * kPi / 180 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    X.translation().z() = z;
    Append(stack, Transformed(MakeBox(BoxParams{size}), X));
    z += size.z();
    size.x() *= p.shrink;
    size.y() *= p.shrink;
  }
  return stack;
}

Mesh MakeShelf(const ShelfParams& p) {
  const double t = p.board_m;
  if (2 * t >= p.width_m || (p.inner_boards + 2) * t >= p.height_m || t >= p.depth_m) {
    throw std::invalid_argument("shelf: board_m too thick for its size");
  }
  const double hx = p.depth_m / 2, hy = p.width_m / 2, h = p.height_m;
  const double back = p.back_panel ? t : 0;
  Mesh shelf;
  Append(shelf, MakeBox({-hx, -hy, 0}, {hx, -hy + t, h}));  // sides
  Append(shelf, MakeBox({-hx, hy - t, 0}, {hx, hy, h}));
  if (p.back_panel) Append(shelf, MakeBox({-hx, -hy + t, 0}, {-hx + t, hy - t, h}));
  const double pitch = (h - t) / (p.inner_boards + 1);
  for (int i = 0; i <= p.inner_boards + 1; ++i) {  // bottom, inner boards, top
    const double z = i * pitch;
    Append(shelf, MakeBox({-hx + back, -hy + t, z}, {hx, hy - t, z + t}));
  }
  return shelf;
}

Mesh MakeSphere(const SphereParams& p) {
  std::vector<Eigen::Vector2d> profile;
  for (int k = 0; k <= p.rings; ++k) {
    const double theta = kPi * k / p.rings;
    profile.emplace_back(k == 0 || k == p.rings ? 0.0 : p.radius_m * std::sin(theta),
                         p.radius_m * (1 - std::cos(theta)));
  }
  return MakeLathe(profile, p.segments);
}

Mesh MakeCylinder(const CylinderParams& p) {
  return MakeLathe({{0, 0}, {p.radius_m, 0}, {p.radius_m, p.height_m}, {0, p.height_m}}, p.segments);
}

}  // namespace frontel::sim
