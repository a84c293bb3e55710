#pragma once
// Σ/Φ extracted by frontel-tsdf as the scorer's disk blocks (as the service's
// replica holds them: surfels then frontels per map block, blocks in key order).

#include <vector>

#include "frontel/map_model/map_store.h"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/map_disks.h"
#include "frontel/scorer/splat_types.h"
#include "frontel/tsdf/extraction.h"

namespace frontel::scorer::test {

inline std::vector<DiskBlock> BlocksFromElements(const std::vector<tsdf::Element>& surfels,
                                                 const std::vector<tsdf::Element>& frontels, double voxel_m,
                                                 double block_m) {
  DiskBlock all;
  const float radius = static_cast<float>(tsdf::ElementRadius(voxel_m));
  for (int kind = 0; kind < 2; ++kind) {
    for (const tsdf::Element& e : kind == 0 ? surfels : frontels) {
      Disk d;
      d.p_W = ((e.k.cast<double>().array() + 0.5) * voxel_m).matrix().cast<float>();
      d.n_W = e.n_W;
      d.radius_m = radius;
      d.frontel = kind == 1;
      all.disks.push_back(d);
    }
  }
  return SplitIntoCells(std::move(all), block_m);
}

/// The same for what the fusion holds (TsdfFusion::store(): map elements),
/// through the scorer's own converter.
inline std::vector<DiskBlock> BlocksFromElements(const std::vector<map::Element>& surfels,
                                                 const std::vector<map::Element>& frontels, double block_m) {
  map::Block all;
  all.surfels = surfels;
  all.frontels = frontels;
  return SplitIntoCells(DiskBlockOf({0, 0, 0}, all), block_m);
}

}  // namespace frontel::scorer::test
