#include "frontel/sim_world/ground_truth.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace frontel::sim {

std::vector<Eigen::Vector3d> SampleSceneSurface(const Scene& scene, double spacing_m, uint64_t seed) {
  if (!(spacing_m > 0)) throw std::invalid_argument("SampleSceneSurface: spacing_m must be > 0");
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double per_m2 = 1.0 / (spacing_m * spacing_m);
  std::vector<Eigen::Vector3d> points;
  for (const auto& object : scene.objects) {
    for (const auto& t : object.mesh.triangles) {
      const Eigen::Vector3d a = object.X_WO * object.mesh.vertices[t[0]].cast<double>();
      const Eigen::Vector3d b = object.X_WO * object.mesh.vertices[t[1]].cast<double>();
      const Eigen::Vector3d c = object.X_WO * object.mesh.vertices[t[2]].cast<double>();
      const double expected = 0.5 * (b - a).cross(c - a).norm() * per_m2;
      int count = static_cast<int>(std::floor(expected));
      if (unit(random) < expected - count) ++count;
      for (int i = 0; i < count; ++i) {
        // Uniform on the triangle: fold the unit square onto it.
        double s = unit(random), r = unit(random);
        if (s + r > 1) {
          s = 1 - s;
          r = 1 - r;
        }
        points.push_back(a + s * (b - a) + r * (c - a));
      }
    }
  }
  return points;
}

std::vector<Eigen::Vector3d> InsidePoi(const std::vector<Eigen::Vector3d>& points_W, const Poi& poi) {
  std::vector<Eigen::Vector3d> inside;
  for (const auto& p : points_W) {
    if ((p - poi.center_W).squaredNorm() <= poi.radius_m * poi.radius_m) inside.push_back(p);
  }
  return inside;
}

}  // namespace frontel::sim
