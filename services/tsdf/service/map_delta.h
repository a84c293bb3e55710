#pragma once
// frontel-tsdf's extractions as the map server's deltas (services/map): the
// regions each extraction replaces and the elements it adds.

#include <string>
#include <vector>

#include "frontel/map_model/map_store.h"
#include "frontel/tsdf/fusion.h"

namespace frontel::tsdf {

/// One MapDelta for a batch of extractions applied in order: every region
/// clears first, so an element that a later extraction of the batch clears
/// is left out (as applying them in turn would).
map::MapDelta ToMapDelta(const std::vector<ElementDelta>& deltas, double voxel_m, std::string source,
                         int64_t delta_id);
/// What the store holds as map elements (the change tracker's start).
void ToMapElements(const ElementStore& store, double voxel_m, std::vector<map::Element>* surfels,
                   std::vector<map::Element>* frontels);

}  // namespace frontel::tsdf
