#pragma once
// Candidate views of the paper (Sec. IV-A): on a sphere of radius 0.8 m around
// each POI, 10 latitudes x 12 longitudes x 8 rolls = 960 views, each looking
// at the POI.

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/common/geometry.h"

namespace frontel {

struct ViewSphereParams {
  double radius_m = 0.8;
  int num_latitudes = 10;
  int num_longitudes = 12;
  int num_rolls = 8;
  /// Latitude band sampled, rad: latitude i is at the centre of the i-th of
  /// num_latitudes equal intervals, so the poles (undefined roll) never occur.
  double min_latitude_rad = -M_PI / 2;
  double max_latitude_rad = M_PI / 2;

  template <class V>
  void Visit(V& v) {
    v("radius_m", radius_m, "view sphere radius around each POI, m", config::Positive<double>());
    v("num_latitudes", num_latitudes, "latitude intervals", config::InRange<int>(1, 1000));
    v("num_longitudes", num_longitudes, "longitude intervals", config::InRange<int>(1, 1000));
    v("num_rolls", num_rolls, "rotations about the optical axis", config::InRange<int>(1, 1000));
    v("min_latitude_rad", min_latitude_rad, "lower edge of the latitude band, rad",
      config::InRange<double>(-M_PI / 2, M_PI / 2));
    v("max_latitude_rad", max_latitude_rad, "upper edge of the latitude band, rad",
      config::InRange<double>(-M_PI / 2, M_PI / 2));
  }

  int views_per_poi() const { return num_latitudes * num_longitudes * num_rolls; }
};

struct CandidateView {
  Isometry3 X_WC;
  int poi_index = 0;
  int latitude_index = 0;
  int longitude_index = 0;
  int roll_index = 0;
};

/// The views of one POI, ordered latitude-major with the rolls of one
/// viewpoint contiguous: index = (lat * num_longitudes + lon) * num_rolls + roll.
/// Throws std::invalid_argument for bad params (e.g. min >= max latitude).
std::vector<CandidateView> SampleViewSphere(const Eigen::Vector3d& poi_W, int poi_index,
                                            const ViewSphereParams& params);

}  // namespace frontel
