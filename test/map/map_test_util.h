#pragma once
// Builders shared by the map tests: deterministic elements and deltas.

#include <random>
#include <string>
#include <vector>

#include "frontel/map_model/map_store.h"

namespace frontel::map::test {

/// The paper's radius for 2.9 mm voxels: sqrt(3) e.
inline constexpr float kRadius = 0.0050229f;

inline Element MakeElement(float x, float y, float z, float radius = kRadius) {
  Element e;
  e.position_W = {x, y, z};
  e.normal_W = Eigen::Vector3f(x + 0.3f, y - 0.2f, 1.0f).normalized();
  e.radius_m = radius;
  return e;
}

/// n elements uniform in [lo, hi)^3; every `frontel_every`-th one a frontel.
inline MapDelta RandomDelta(std::mt19937& random, const std::string& source, int64_t delta_id, int n, float lo,
                            float hi, int frontel_every = 4) {
  std::uniform_real_distribution<float> u(lo, hi);
  MapDelta d;
  d.source = source;
  d.delta_id = delta_id;
  for (int i = 0; i < n; ++i) {
    const Element e = MakeElement(u(random), u(random), u(random));
    (i % frontel_every == 0 ? d.frontels : d.surfels).push_back(e);
  }
  return d;
}

}  // namespace frontel::map::test
