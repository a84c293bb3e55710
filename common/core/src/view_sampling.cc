#include "frontel/common/view_sampling.h"

#include <stdexcept>

namespace frontel {

std::vector<CandidateView> SampleViewSphere(const Eigen::Vector3d& poi_W, int poi_index,
                                            const ViewSphereParams& p) {
  if (!poi_W.allFinite()) throw std::invalid_argument("view sphere: POI centre is not finite");
  if (!(p.radius_m > 0) || p.num_latitudes < 1 || p.num_longitudes < 1 || p.num_rolls < 1) {
    throw std::invalid_argument("view sphere: radius and counts must be positive");
  }
  if (!(p.min_latitude_rad < p.max_latitude_rad) || p.min_latitude_rad < -M_PI / 2 ||
      p.max_latitude_rad > M_PI / 2) {
    throw std::invalid_argument("view sphere: need -pi/2 <= min_latitude_rad < max_latitude_rad <= pi/2");
  }
  std::vector<CandidateView> views;
  views.reserve(static_cast<size_t>(p.views_per_poi()));
  const double latitude_step = (p.max_latitude_rad - p.min_latitude_rad) / p.num_latitudes;
  for (int i = 0; i < p.num_latitudes; ++i) {
    const double latitude = p.min_latitude_rad + (i + 0.5) * latitude_step;
    for (int j = 0; j < p.num_longitudes; ++j) {
      const double longitude = 2 * M_PI * j / p.num_longitudes;
      const Eigen::Vector3d eye_W =
          poi_W + p.radius_m * Eigen::Vector3d(std::cos(latitude) * std::cos(longitude),
                                               std::cos(latitude) * std::sin(longitude), std::sin(latitude));
      for (int k = 0; k < p.num_rolls; ++k) {
        views.push_back({LookAt(eye_W, poi_W, 2 * M_PI * k / p.num_rolls), poi_index, i, j, k});
      }
    }
  }
  return views;
}

}  // namespace frontel
