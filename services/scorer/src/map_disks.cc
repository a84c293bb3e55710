#include "frontel/scorer/map_disks.h"

#include "frontel/scorer/block_cull.h"

namespace frontel::scorer {

DiskBlock DiskBlockOf(const map::BlockKey& key, const map::Block& block) {
  DiskBlock out;
  out.key = key;
  out.disks.reserve(block.size());
  for (int kind = 0; kind < 2; ++kind) {
    for (const auto& e : kind == 0 ? block.surfels : block.frontels) {
      Disk d;
      d.p_W = e.position_W;
      d.n_W = e.normal_W;
      d.radius_m = e.radius_m;
      d.frontel = kind == 1;
      out.disks.push_back(d);
    }
  }
  return out;
}

std::vector<DiskBlock> DiskBlocksOf(const std::map<map::BlockKey, map::Block>& blocks, double cull_cell_m) {
  std::vector<DiskBlock> out;
  for (const auto& [key, block] : blocks) {
    if (block.empty()) continue;
    for (auto& cell : SplitIntoCells(DiskBlockOf(key, block), cull_cell_m)) out.push_back(std::move(cell));
  }
  return out;
}

}  // namespace frontel::scorer
