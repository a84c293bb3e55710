#include "services/tsdf/service/map_delta.h"

namespace frontel::tsdf {
namespace {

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

}  // namespace

map::MapDelta ToMapDelta(const std::vector<ElementDelta>& deltas, double voxel_m, std::string source,
                         int64_t delta_id) {
  map::MapDelta out;
  out.source = std::move(source);
  out.delta_id = delta_id;
  for (const ElementDelta& d : deltas) out.clear_regions.push_back(ToRegion(d, voxel_m));
  for (size_t i = 0; i < deltas.size(); ++i) {
    for (const auto* part : {&deltas[i].surfels, &deltas[i].frontels}) {
      auto& dest = part == &deltas[i].surfels ? out.surfels : out.frontels;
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

void ToMapElements(const ElementStore& store, double voxel_m, std::vector<map::Element>* surfels,
                   std::vector<map::Element>* frontels) {
  surfels->clear();
  frontels->clear();
  for (const Element& e : store.Surfels()) surfels->push_back(ToMapElement(e, voxel_m));
  for (const Element& e : store.Frontels()) frontels->push_back(ToMapElement(e, voxel_m));
}

}  // namespace frontel::tsdf
