#pragma once
// Σ/Φ extracted by frontel-tsdf as the scorer's disk blocks (as the service's
// replica holds them: surfels then frontels per map block, blocks in key order).

#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "frontel/tsdf/extraction.h"
#include "services/scorer/splat_types.h"

namespace frontel::scorer::test {

inline std::vector<DiskBlock> BlocksFromElements(const std::vector<tsdf::Element>& surfels,
                                                 const std::vector<tsdf::Element>& frontels, double voxel_m,
                                                 double block_m) {
  std::map<std::array<int32_t, 3>, DiskBlock> by_key;
  const float radius = static_cast<float>(tsdf::ElementRadius(voxel_m));
  for (int kind = 0; kind < 2; ++kind) {
    for (const tsdf::Element& e : kind == 0 ? surfels : frontels) {
      Disk d;
      d.p_W = ((e.k.cast<double>().array() + 0.5) * voxel_m).matrix().cast<float>();
      d.n_W = e.n_W;
      d.radius_m = radius;
      d.frontel = kind == 1;
      std::array<int32_t, 3> key;
      for (int a = 0; a < 3; ++a) key[a] = static_cast<int32_t>(std::floor(d.p_W[a] / block_m));
      by_key[key].key = key;
      by_key[key].disks.push_back(d);
    }
  }
  std::vector<DiskBlock> blocks;
  for (auto& [key, block] : by_key) {
    ComputeBounds(&block);
    blocks.push_back(std::move(block));
  }
  return blocks;
}

}  // namespace frontel::scorer::test
