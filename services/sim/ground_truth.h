#pragma once
// Ground truth for evaluation (paper Sec. IV-B): dense points sampled
// uniformly on the true scene's surfaces inside each POI sphere, for
// completeness and Q_t.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "services/sim/scene.h"

namespace frontel::sim {

/// Points on the surfaces of every object, about one per spacing_m² of area
/// (area-weighted, seeded), kept where they lie inside some POI sphere.
std::vector<Eigen::Vector3d> SampleGroundTruth(const Scene& scene, double spacing_m, unsigned seed = 1);

/// ASCII PLY with x y z; throws std::runtime_error if it cannot write.
void WritePointsPly(const std::string& file, const std::vector<Eigen::Vector3d>& points);

}  // namespace frontel::sim
