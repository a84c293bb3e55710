#pragma once
// frontel's state as Foxglove messages (JSON, the schemas of schemas.h),
// from plain values: no LCM here. The bus adapter (service/bridge.h)
// converts the LCM messages and calls these.

#include <Eigen/Geometry>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace frontel::foxglove {

inline constexpr char kWorldFrame[] = "world";

struct Rgba {
  double r = 1, g = 1, b = 1, a = 1;
};

/// A surfel or frontel: a disk.
struct Disk {
  Eigen::Vector3f position_W = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal_W = Eigen::Vector3f::UnitZ();
  float radius_m = 0;
};

/// Colours of the presentation (one place).
struct Palette {
  Rgba surfel{0.72, 0.74, 0.78, 1.0};
  Rgba frontel{1.0, 0.45, 0.05, 1.0};
  Rgba poi{0.2, 0.6, 1.0, 0.18};
  Rgba volume{0.2, 0.9, 0.3, 1.0};
  Rgba chosen{0.1, 1.0, 0.2, 1.0};
  Rgba path{1.0, 0.9, 0.1, 1.0};
  Rgba link{0.55, 0.58, 0.65, 1.0};
};

nlohmann::json TimeJson(uint64_t time_ns);
nlohmann::json PoseJson(const Eigen::Isometry3d& X);
nlohmann::json ColorJson(const Rgba& c);
/// An entity with every primitive list empty (frame_locked false, no lifetime).
nlohmann::json EmptyEntity(uint64_t time_ns, const std::string& frame_id, const std::string& id);
nlohmann::json SceneUpdateJson(nlohmann::json entities, nlohmann::json deletions = nlohmann::json::array());
nlohmann::json DeletionJson(uint64_t time_ns, const std::string& id);

/// The entity id of map block (i, j, k): "block/i_j_k".
std::string BlockId(int32_t i, int32_t j, int32_t k);
/// A map block: its surfels and frontels as two triangle lists (one
/// equilateral triangle per disk, in the disk's plane, of the disk's area),
/// metadata with the counts and the block's map version.
nlohmann::json BlockEntity(uint64_t time_ns, const std::string& id, const std::vector<Disk>& surfels,
                           const std::vector<Disk>& frontels, int64_t version, const Palette& palette);

/// The corners a triangle of BlockEntity gets for a disk (what the tests check).
std::array<Eigen::Vector3f, 3> DiskTriangle(const Disk& disk);

struct PoiView {
  std::string name;
  Eigen::Vector3d center_W;
  double radius_m;
};
nlohmann::json PoiEntity(uint64_t time_ns, const std::vector<PoiView>& pois, const Palette& palette);

/// The TSDF volume: the 12 edges of the cube of edge `edge_m` centred at center_W.
nlohmann::json VolumeEntity(uint64_t time_ns, const Eigen::Vector3d& center_W, double edge_m,
                            const Palette& palette);

struct Frustum {
  Eigen::Isometry3d X_WC;
  double gain = 0;
};
/// Candidate views as small frusta (depth_m deep, the intrinsics' aspect
/// and field of view) coloured by gain from blue (lowest) to red (highest).
nlohmann::json ViewsEntity(uint64_t time_ns, const std::string& id, const std::vector<Frustum>& views,
                           double fx, double fy, int width, int height, double depth_m, double thickness_px,
                           const Rgba* fixed_color = nullptr);
/// Gain g in [lo, hi] as a blue -> green -> red colour.
Rgba GainColor(double g, double lo, double hi);

/// A polyline through points_W.
/// A triangle mesh in W as one entity (a scene object of the simulated world):
/// its triangles' corners in order, three points each, one colour.
nlohmann::json MeshEntity(uint64_t time_ns, const std::string& id, const std::vector<Eigen::Vector3f>& vertices_W,
                          const std::vector<Eigen::Vector3i>& triangles, const Rgba& color);

nlohmann::json PathEntity(uint64_t time_ns, const std::vector<Eigen::Vector3d>& points_W,
                          const Palette& palette);

struct Transform {
  std::string parent, child;
  Eigen::Isometry3d X_PC;
};
nlohmann::json FrameTransformsJson(uint64_t time_ns, const std::vector<Transform>& transforms);

/// 16UC1 RawImage (little-endian uint16 rows, step = 2 width).
nlohmann::json RawImage16Json(uint64_t time_ns, const std::string& frame_id, int width, int height,
                              const uint16_t* pixels);

/// foxglove.LogLevel values.
enum class LogLevel { kUnknown = 0, kDebug = 1, kInfo = 2, kWarning = 3, kError = 4, kFatal = 5 };
nlohmann::json LogJson(uint64_t time_ns, LogLevel level, const std::string& message, const std::string& name);

}  // namespace frontel::foxglove
