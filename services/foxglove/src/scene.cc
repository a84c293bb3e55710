#include "frontel/foxglove/scene.h"

#include <algorithm>
#include <cmath>

#include "frontel/foxglove/websocket.h"

namespace frontel::foxglove {

using nlohmann::json;

namespace {

// Coordinates rounded to 0.1 mm keep the JSON short (a map is large).
double Round(double v) { return std::round(v * 1e4) / 1e4; }
json Point(const Eigen::Vector3d& p) {
  return {{"x", Round(p.x())}, {"y", Round(p.y())}, {"z", Round(p.z())}};
}
json Point(const Eigen::Vector3f& p) { return Point(Eigen::Vector3d(p.cast<double>())); }
json IdentityPose() { return PoseJson(Eigen::Isometry3d::Identity()); }

}  // namespace

json TimeJson(uint64_t time_ns) {
  return {{"sec", time_ns / 1000000000ull}, {"nsec", time_ns % 1000000000ull}};
}

json PoseJson(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.rotation());
  return {{"position", {{"x", X.translation().x()}, {"y", X.translation().y()}, {"z", X.translation().z()}}},
          {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}};
}

json ColorJson(const Rgba& c) { return {{"r", c.r}, {"g", c.g}, {"b", c.b}, {"a", c.a}}; }

json EmptyEntity(uint64_t time_ns, const std::string& frame_id, const std::string& id) {
  const json empty = json::array();
  return {{"timestamp", TimeJson(time_ns)},
          {"frame_id", frame_id},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", false},
          {"metadata", empty},
          {"arrows", empty},
          {"cubes", empty},
          {"spheres", empty},
          {"cylinders", empty},
          {"lines", empty},
          {"triangles", empty},
          {"texts", empty},
          {"models", empty}};
}

json SceneUpdateJson(json entities, json deletions) {
  return {{"deletions", std::move(deletions)}, {"entities", std::move(entities)}};
}

json DeletionJson(uint64_t time_ns, const std::string& id) {
  return {{"timestamp", TimeJson(time_ns)}, {"type", 0}, {"id", id}};
}

std::string BlockId(int32_t i, int32_t j, int32_t k) {
  return "block/" + std::to_string(i) + "_" + std::to_string(j) + "_" + std::to_string(k);
}

std::array<Eigen::Vector3f, 3> DiskTriangle(const Disk& disk) {
  Eigen::Vector3f n = disk.normal_W;
  if (!(n.norm() > 1e-6f)) n = Eigen::Vector3f::UnitZ();
  n.normalize();
  const Eigen::Vector3f helper = std::abs(n.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  const Eigen::Vector3f u = n.cross(helper).normalized();
  const Eigen::Vector3f v = n.cross(u);
  // An equilateral triangle of circumradius R has area (3 sqrt 3 / 4) R^2:
  // equal to the disk's pi r^2 for R = r sqrt(4 pi / (3 sqrt 3)).
  const float R = disk.radius_m * std::sqrt(4.0f * static_cast<float>(M_PI) / (3.0f * std::sqrt(3.0f)));
  std::array<Eigen::Vector3f, 3> corners;
  for (int k = 0; k < 3; ++k) {
    const float a = static_cast<float>(2.0 * M_PI * k / 3.0);
    corners[k] = disk.position_W + R * (std::cos(a) * u + std::sin(a) * v);
  }
  return corners;
}

json MeshEntity(uint64_t time_ns, const std::string& id, const std::vector<Eigen::Vector3f>& vertices_W,
                const std::vector<Eigen::Vector3i>& triangles, const Rgba& color) {
  json e = EmptyEntity(time_ns, kWorldFrame, id);
  json points = json::array();
  for (const Eigen::Vector3i& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || static_cast<size_t>(t[k]) >= vertices_W.size()) {
        throw std::invalid_argument("mesh " + id + ": triangle names vertex " + std::to_string(t[k]) + " of " +
                                    std::to_string(vertices_W.size()));
      }
      points.push_back(Point(vertices_W[static_cast<size_t>(t[k])]));
    }
  }
  e["triangles"].push_back(json{{"pose", IdentityPose()},
                                {"points", std::move(points)},
                                {"color", ColorJson(color)},
                                {"colors", json::array()},
                                {"indices", json::array()}});
  return e;
}

json BlockEntity(uint64_t time_ns, const std::string& id, const std::vector<Disk>& surfels,
                 const std::vector<Disk>& frontels, int64_t version, const Palette& palette) {
  json e = EmptyEntity(time_ns, kWorldFrame, id);
  auto list = [&](const std::vector<Disk>& disks, const Rgba& color) {
    json points = json::array();
    for (const Disk& d : disks) {
      for (const auto& p : DiskTriangle(d)) points.push_back(Point(p));
    }
    return json{{"pose", IdentityPose()},
                {"points", std::move(points)},
                {"color", ColorJson(color)},
                {"colors", json::array()},
                {"indices", json::array()}};
  };
  if (!surfels.empty()) e["triangles"].push_back(list(surfels, palette.surfel));
  if (!frontels.empty()) e["triangles"].push_back(list(frontels, palette.frontel));
  e["metadata"] = json::array({{{"key", "surfels"}, {"value", std::to_string(surfels.size())}},
                               {{"key", "frontels"}, {"value", std::to_string(frontels.size())}},
                               {{"key", "map_version"}, {"value", std::to_string(version)}}});
  return e;
}

json PoiEntity(uint64_t time_ns, const std::vector<PoiView>& pois, const Palette& palette) {
  json e = EmptyEntity(time_ns, kWorldFrame, "pois");
  for (const PoiView& p : pois) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = p.center_W;
    const double d = 2 * p.radius_m;
    e["spheres"].push_back(
        {{"pose", PoseJson(X)}, {"size", {{"x", d}, {"y", d}, {"z", d}}}, {"color", ColorJson(palette.poi)}});
    X.translation().z() += p.radius_m + 0.03;
    e["texts"].push_back({{"pose", PoseJson(X)},
                          {"billboard", true},
                          {"font_size", 14.0},
                          {"scale_invariant", true},
                          {"color", ColorJson({1, 1, 1, 1})},
                          {"text", p.name}});
  }
  return e;
}

json VolumeEntity(uint64_t time_ns, const Eigen::Vector3d& center_W, double edge_m, const Palette& palette) {
  json e = EmptyEntity(time_ns, kWorldFrame, "tsdf_volume");
  json points = json::array();
  const double h = edge_m / 2;
  auto corner = [&](int i) {
    return Eigen::Vector3d(center_W.x() + ((i & 1) ? h : -h), center_W.y() + ((i & 2) ? h : -h),
                           center_W.z() + ((i & 4) ? h : -h));
  };
  for (int a = 0; a < 8; ++a) {
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (!(a & bit)) {
        points.push_back(Point(corner(a)));
        points.push_back(Point(corner(a | bit)));
      }
    }
  }
  e["lines"].push_back({{"type", 2},
                        {"pose", IdentityPose()},
                        {"thickness", 2.0},
                        {"scale_invariant", true},
                        {"points", std::move(points)},
                        {"color", ColorJson(palette.volume)},
                        {"colors", json::array()},
                        {"indices", json::array()}});
  return e;
}

Rgba GainColor(double g, double lo, double hi) {
  const double t = hi > lo ? std::clamp((g - lo) / (hi - lo), 0.0, 1.0) : 1.0;
  if (t < 0.5) return {0.0, 2 * t, 1.0 - 2 * t, 1.0};
  return {2 * t - 1.0, 2.0 - 2 * t, 0.0, 1.0};
}

json ViewsEntity(uint64_t time_ns, const std::string& id, const std::vector<Frustum>& views, double fx,
                 double fy, int width, int height, double depth_m, double thickness_px,
                 const Rgba* fixed_color) {
  json e = EmptyEntity(time_ns, kWorldFrame, id);
  double lo = 0, hi = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    lo = i ? std::min(lo, views[i].gain) : views[i].gain;
    hi = i ? std::max(hi, views[i].gain) : views[i].gain;
  }
  const double x = depth_m * (width / 2.0) / fx, y = depth_m * (height / 2.0) / fy;
  const Eigen::Vector3d corners_C[4] = {
      {-x, -y, depth_m}, {x, -y, depth_m}, {x, y, depth_m}, {-x, y, depth_m}};
  json points = json::array(), colors = json::array();
  for (const Frustum& f : views) {
    const json color = ColorJson(fixed_color ? *fixed_color : GainColor(f.gain, lo, hi));
    const Eigen::Vector3d apex = f.X_WC.translation();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d a = f.X_WC * corners_C[k], b = f.X_WC * corners_C[(k + 1) % 4];
      for (const Eigen::Vector3d& p : {apex, a, a, b}) {
        points.push_back(Point(p));
        colors.push_back(color);
      }
    }
  }
  if (!views.empty()) {
    e["lines"].push_back({{"type", 2},
                          {"pose", IdentityPose()},
                          {"thickness", thickness_px},
                          {"scale_invariant", true},
                          {"points", std::move(points)},
                          {"color", ColorJson({1, 1, 1, 1})},
                          {"colors", std::move(colors)},
                          {"indices", json::array()}});
  }
  e["metadata"] = json::array({{{"key", "views"}, {"value", std::to_string(views.size())}},
                               {{"key", "gain_min"}, {"value", std::to_string(lo)}},
                               {{"key", "gain_max"}, {"value", std::to_string(hi)}}});
  return e;
}

json PathEntity(uint64_t time_ns, const std::vector<Eigen::Vector3d>& points_W, const Palette& palette) {
  json e = EmptyEntity(time_ns, kWorldFrame, "camera_path");
  json points = json::array();
  for (const auto& p : points_W) points.push_back(Point(p));
  if (points.size() >= 2) {
    e["lines"].push_back({{"type", 0},
                          {"pose", IdentityPose()},
                          {"thickness", 3.0},
                          {"scale_invariant", true},
                          {"points", std::move(points)},
                          {"color", ColorJson(palette.path)},
                          {"colors", json::array()},
                          {"indices", json::array()}});
  }
  return e;
}

json FrameTransformsJson(uint64_t time_ns, const std::vector<Transform>& transforms) {
  json list = json::array();
  for (const Transform& t : transforms) {
    const json pose = PoseJson(t.X_PC);
    list.push_back({{"timestamp", TimeJson(time_ns)},
                    {"parent_frame_id", t.parent},
                    {"child_frame_id", t.child},
                    {"translation", pose["position"]},
                    {"rotation", pose["orientation"]}});
  }
  return {{"transforms", std::move(list)}};
}

json RawImage16Json(uint64_t time_ns, const std::string& frame_id, int width, int height,
                    const uint16_t* pixels) {
  std::string bytes(static_cast<size_t>(width) * height * 2, '\0');
  for (size_t i = 0; i < static_cast<size_t>(width) * height; ++i) {
    bytes[2 * i] = static_cast<char>(pixels[i] & 0xFF);
    bytes[2 * i + 1] = static_cast<char>(pixels[i] >> 8);
  }
  return {{"timestamp", TimeJson(time_ns)},
          {"frame_id", frame_id},
          {"width", width},
          {"height", height},
          {"encoding", "16UC1"},
          {"step", 2 * width},
          {"data", Base64Encode(bytes)}};
}

json LogJson(uint64_t time_ns, LogLevel level, const std::string& message, const std::string& name) {
  return {{"timestamp", TimeJson(time_ns)},
          {"level", static_cast<int>(level)},
          {"message", message},
          {"name", name},
          {"file", ""},
          {"line", 0}};
}

}  // namespace frontel::foxglove
