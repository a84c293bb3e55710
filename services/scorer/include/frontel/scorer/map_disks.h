#pragma once
// The map's blocks (frontel/map_model) as the scorer's disks: the one
// converter the scorer's replica, its report pictures and `frontel-scorer
// image` read the map through.

#include <map>
#include <vector>

#include "frontel/map_model/map_store.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// A map block as disks (surfels, then frontels, in the block's order);
/// bounds not computed (SplitIntoCells does).
DiskBlock DiskBlockOf(const map::BlockKey& key, const map::Block& block);

/// Every non-empty block's disks split into culling cells of cull_cell_m
/// (SplitIntoCells), in block key order.
std::vector<DiskBlock> DiskBlocksOf(const std::map<map::BlockKey, map::Block>& blocks, double cull_cell_m);

}  // namespace frontel::scorer
