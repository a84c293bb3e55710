#pragma once
// A point of interest: the sphere to reconstruct. One type for every room
// (the task file and the scene file load it, the tsdf clears and counts it,
// the evaluation measures it); POI_INIT carries it as poi_t.

#include <Eigen/Core>
#include <string>

#include "frontel/common/config_checks.h"

namespace frontel {

struct Poi {
  std::string name;  ///< label for reports; unique within a task or scene
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double radius_m = 0.2;

  template <class V>
  void Visit(V& v) {
    v("name", name, "unique name, the label in reports", config::NonEmpty());
    v("center", center_W, "sphere centre in W, m");
    v("radius_m", radius_m, "sphere radius, m", config::Positive<double>());
  }
};

}  // namespace frontel
