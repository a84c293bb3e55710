#include "services/sim/ground_truth.h"

#include <fstream>
#include <random>
#include <stdexcept>

namespace frontel::sim {

std::vector<Eigen::Vector3d> SampleGroundTruth(const Scene& scene, double spacing_m, unsigned seed) {
  if (!(spacing_m > 0)) throw std::invalid_argument("ground truth spacing must be > 0");
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double per_area = 1.0 / (spacing_m * spacing_m);
  std::vector<Eigen::Vector3d> points;
  for (const auto& object : scene.objects) {
    const auto& v = object.mesh.vertices;
    for (const auto& t : object.mesh.triangles) {
      const Eigen::Vector3d a = object.X_WO * v[t[0]].cast<double>();
      const Eigen::Vector3d b = object.X_WO * v[t[1]].cast<double>();
      const Eigen::Vector3d c = object.X_WO * v[t[2]].cast<double>();
      // Skip triangles that cannot reach any POI.
      bool near = false;
      for (const auto& poi : scene.pois) {
        const double reach = poi.radius_m + std::max({(a - b).norm(), (b - c).norm(), (c - a).norm()});
        near |= (a - poi.center_W).norm() <= reach;
      }
      if (!near) continue;
      const double expected = 0.5 * (b - a).cross(c - a).norm() * per_area;
      // Whole samples plus one more with the fractional probability: unbiased.
      int n = static_cast<int>(expected);
      if (unit(random) < expected - n) ++n;
      for (int i = 0; i < n; ++i) {
        double r1 = unit(random), r2 = unit(random);
        if (r1 + r2 > 1) {
          r1 = 1 - r1;
          r2 = 1 - r2;
        }
        const Eigen::Vector3d p = a + r1 * (b - a) + r2 * (c - a);
        for (const auto& poi : scene.pois) {
          if ((p - poi.center_W).norm() <= poi.radius_m) {
            points.push_back(p);
            break;
          }
        }
      }
    }
  }
  return points;
}

void WritePointsPly(const std::string& file, const std::vector<Eigen::Vector3d>& points) {
  std::ofstream out(file);
  if (!out) throw std::runtime_error("cannot write " + file);
  out << "ply\nformat ascii 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : points) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  if (!out) throw std::runtime_error("error writing " + file);
}

}  // namespace frontel::sim
