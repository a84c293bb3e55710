#pragma once
// Ground truth for the evaluation (DESIGN.md §3, paper Sec. IV-B): points
// sampled on the true mesh surfaces, kept where they lie inside a POI.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "frontel/sim_world/scene.h"

namespace frontel::sim {

/// Points in W spread uniformly by area over every triangle of the scene
/// (supports included), about one per spacing_m² (seeded; each triangle gets
/// round(area / spacing²) points plus one with the remainder's
/// probability). Includes faces no camera can see, such as an object's
/// bottom resting on a table. Throws std::invalid_argument for spacing <= 0.
std::vector<Eigen::Vector3d> SampleSceneSurface(const Scene& scene, double spacing_m, uint64_t seed);

/// The points inside the POI's sphere.
std::vector<Eigen::Vector3d> InsidePoi(const std::vector<Eigen::Vector3d>& points_W, const Poi& poi);

}  // namespace frontel::sim
