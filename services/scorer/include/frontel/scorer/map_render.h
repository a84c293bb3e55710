#pragma once
// A picture of the surfel/frontel map for reports (paper Fig. 6, 8): Σ grey
// and shaded, the frontels around the points of interest orange, from a
// fixed camera above and in front of them, the same for every view of a
// task so the pictures compare. Drawn with the cpu splatter (no bus, no GL).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// A sphere the picture is about (a POI): its frontels are drawn, the
/// camera frames them all.
struct Sphere {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double radius_m = 0;
};

/// Frontels farther than this from every sphere are left out of the
/// picture: the edges of what was ever seen would hide the scene.
constexpr double kMapFrontelMarginM = 0.05;

/// Renders `blocks` as above and writes an 8-bit RGB PNG of width x height.
/// Throws std::invalid_argument for no spheres or a bad size,
/// std::runtime_error when the file cannot be written.
void WriteMapPng(const std::vector<DiskBlock>& blocks, const std::vector<Sphere>& spheres, int width,
                 int height, int threads, const std::string& file);

}  // namespace frontel::scorer
