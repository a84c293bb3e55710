#pragma once
// Procedural scene objects, so no mesh download is needed: shapes with
// concavities and self-occlusion (mug, bowl, L-block, stacked boxes, shelf)
// plus primitives. Every mesh is a union of closed 2-manifold components
// with counter-clockwise winding seen from outside (outward normals). The
// object frame O has its origin at the centre of the footprint, z up, so
// an object resting on a surface at height h has its pose at z = h.

#include <Eigen/Core>

#include "frontel/common/config.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

struct BoxParams {
  Eigen::Vector3d size{0.1, 0.1, 0.1};  ///< extents along x, y, z, m
  template <class V>
  void Visit(V& v) {
    v("size", size, "extents along x, y, z, m", PositiveVector());
  }
  static config::Check<Eigen::Vector3d> PositiveVector() {
    return [](const Eigen::Vector3d& s) {
      return (s.array() > 0).all() ? "" : std::string("every entry must be > 0");
    };
  }
};

/// A thick-walled cup (open at the top) with a handle on +x.
struct MugParams {
  double radius_m = 0.045;  ///< outer radius of the body
  double height_m = 0.10;
  double wall_m = 0.006;              ///< wall and bottom thickness
  double handle_radius_m = 0.03;      ///< radius of the handle's centre line
  double handle_thickness_m = 0.012;  ///< side of the handle's square section
  int segments = 48;                  ///< facets around the axis
  template <class V>
  void Visit(V& v) {
    v("radius_m", radius_m, "outer radius of the body, m", config::Positive<double>());
    v("height_m", height_m, "height, m", config::Positive<double>());
    v("wall_m", wall_m, "wall and bottom thickness, m", config::Positive<double>());
    v("handle_radius_m", handle_radius_m, "radius of the handle's centre line, m",
      config::Positive<double>());
    v("handle_thickness_m", handle_thickness_m, "side of the handle's square section, m",
      config::Positive<double>());
    v("segments", segments, "facets around the axis", config::InRange<int>(8, 1024));
  }
};

/// A thick-walled bowl on a flat foot.
struct BowlParams {
  double radius_m = 0.08;  ///< outer radius at the rim
  double height_m = 0.06;
  double wall_m = 0.006;
  double base_radius_m = 0.035;  ///< radius of the flat foot
  int segments = 48;             ///< facets around the axis
  int rings = 12;                ///< facets along each curved wall
  template <class V>
  void Visit(V& v) {
    v("radius_m", radius_m, "outer radius at the rim, m", config::Positive<double>());
    v("height_m", height_m, "height, m", config::Positive<double>());
    v("wall_m", wall_m, "wall thickness, m", config::Positive<double>());
    v("base_radius_m", base_radius_m, "radius of the flat foot, m", config::Positive<double>());
    v("segments", segments, "facets around the axis", config::InRange<int>(8, 1024));
    v("rings", rings, "facets along each curved wall", config::InRange<int>(2, 256));
  }
};

/// An L-shaped bracket standing in the xz-plane: a foot along +x and an
/// upright leg at -x (an overhang-free concave corner), extruded along y.
struct LBlockParams {
  double length_m = 0.15;     ///< foot length along x
  double height_m = 0.12;     ///< leg height along z
  double depth_m = 0.06;      ///< extrusion along y
  double thickness_m = 0.03;  ///< thickness of foot and leg
  template <class V>
  void Visit(V& v) {
    v("length_m", length_m, "foot length along x, m", config::Positive<double>());
    v("height_m", height_m, "leg height along z, m", config::Positive<double>());
    v("depth_m", depth_m, "extrusion along y, m", config::Positive<double>());
    v("thickness_m", thickness_m, "thickness of foot and leg, m", config::Positive<double>());
  }
};

/// Boxes stacked on each other, each smaller and turned about z.
struct StackedBoxesParams {
  Eigen::Vector3d base_size{0.14, 0.10, 0.05};  ///< bottom box extents, m
  int count = 3;
  double shrink = 0.75;        ///< size factor (x, y) from one box to the next
  double yaw_step_deg = 20.0;  ///< turn of each box relative to the one below
  template <class V>
  void Visit(V& v) {
    v("base_size", base_size, "bottom box extents x, y, z, m", BoxParams::PositiveVector());
    v("count", count, "number of boxes", config::InRange<int>(1, 20));
    v("shrink", shrink, "x/y size factor from one box to the next", config::InRange<double>(0.1, 1.0));
    v("yaw_step_deg", yaw_step_deg, "turn of each box relative to the one below, degrees");
  }
};

/// An open shelf: two sides, bottom, top, inner boards and a back panel;
/// open towards +x.
struct ShelfParams {
  double width_m = 0.40;  ///< along y
  double depth_m = 0.20;  ///< along x
  double height_m = 0.35;
  double board_m = 0.015;  ///< board thickness
  int inner_boards = 1;
  bool back_panel = true;
  template <class V>
  void Visit(V& v) {
    v("width_m", width_m, "along y, m", config::Positive<double>());
    v("depth_m", depth_m, "along x, m", config::Positive<double>());
    v("height_m", height_m, "height, m", config::Positive<double>());
    v("board_m", board_m, "board thickness, m", config::Positive<double>());
    v("inner_boards", inner_boards, "boards between bottom and top", config::InRange<int>(0, 20));
    v("back_panel", back_panel, "close the -x side");
  }
};

struct SphereParams {
  double radius_m = 0.05;
  int segments = 64;  ///< facets around z
  int rings = 32;     ///< facets from pole to pole
  template <class V>
  void Visit(V& v) {
    v("radius_m", radius_m, "radius, m", config::Positive<double>());
    v("segments", segments, "facets around z", config::InRange<int>(3, 4096));
    v("rings", rings, "facets from pole to pole", config::InRange<int>(2, 4096));
  }
};

struct CylinderParams {
  double radius_m = 0.04;
  double height_m = 0.12;
  int segments = 48;
  template <class V>
  void Visit(V& v) {
    v("radius_m", radius_m, "radius, m", config::Positive<double>());
    v("height_m", height_m, "height, m", config::Positive<double>());
    v("segments", segments, "facets around the axis", config::InRange<int>(3, 4096));
  }
};

/// Box from min_corner to max_corner (not footprint-centred: a building block).
Mesh MakeBox(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& max_corner);
/// Box with its footprint centred on the origin, bottom at z = 0.
Mesh MakeBox(const BoxParams& params);
Mesh MakeMug(const MugParams& params);
Mesh MakeBowl(const BowlParams& params);
Mesh MakeLBlock(const LBlockParams& params);
Mesh MakeStackedBoxes(const StackedBoxesParams& params);
Mesh MakeShelf(const ShelfParams& params);
/// Sphere resting on the origin (centre at z = radius).
Mesh MakeSphere(const SphereParams& params);
Mesh MakeCylinder(const CylinderParams& params);

/// Surface of revolution about z of a profile (r, z) that starts and ends on
/// the axis (r = 0) and runs bottom, outward, up, back to the axis, so the
/// solid lies to its left: closed, outward normals.
Mesh MakeLathe(const std::vector<Eigen::Vector2d>& profile_rz, int segments);

/// Prism of a counter-clockwise polygon (xy) from z = 0 to z = height; the
/// polygon must be star-shaped from vertex fan_center (caps are fans).
Mesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon_xy, double height, int fan_center = 0);

}  // namespace frontel::sim
