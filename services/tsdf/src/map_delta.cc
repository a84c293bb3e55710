#include "frontel/tsdf/map_delta.h"

#include "frontel/tsdf/fusion.h"

namespace frontel::tsdf {

map::Element ToMapElement(const Element& e, double voxel_m) {
  map::Element out;
  out.position_W = ((e.k.cast<double>() + Eigen::Vector3d::Constant(0.5)) * voxel_m).cast<float>();
  out.normal_W = e.n_W;
  out.radius_m = static_cast<float>(ElementRadius(voxel_m));
  return out;
}

map::ClearRegion ToRegion(const ElementDelta& d, double voxel_m) {
  if (d.kind == ElementDelta::Kind::kSphere) return map::ClearRegion::Sphere(d.center_W, d.radius_m);
  // Voxel centres of [lo, hi] lie in [lo e, (hi + 1) e).
  return map::ClearRegion::Box(d.box.lo.cast<double>() * voxel_m,
                               (d.box.hi.cast<double>() + Eigen::Vector3d::Ones()) * voxel_m);
}

map::MapDelta ToMapDelta(std::span<const ElementDelta> deltas, double voxel_m, std::string source,
                         int64_t delta_id) {
  map::MapDelta out;
  out.source = std::move(source);
  out.delta_id = delta_id;
  for (const ElementDelta& d : deltas) out.clear_regions.push_back(ToRegion(d, voxel_m));
  for (size_t i = 0; i < deltas.size(); ++i) {
    for (const auto* part : {&deltas[i].surfels, &deltas[i].frontels}) {
      auto& dest = part == &deltas[i].surfels ? out.surfels : out.frontels;
      dest.reserve(dest.size() + part->size());
      for (const Element& element : *part) {
        const map::Element m = ToMapElement(element, voxel_m);
        bool cleared_later = false;
        for (size_t j = i + 1; j < deltas.size() && !cleared_later; ++j) {
          cleared_later = out.clear_regions[j].Contains(m.position_W);
        }
        if (!cleared_later) dest.push_back(m);
      }
    }
  }
  return out;
}

}  // namespace frontel::tsdf
