#pragma once
// frontel-tsdf's extractions in common's surfel-map model (frontel/map_model):
// an element at its voxel centre (k + ½)e with radius √3·e, and a batch of
// extractions as one region delta (the regions each replaces, the elements
// it adds). The fusion applies these to its element map; the service sends them.

#include <span>
#include <string>
#include <vector>

#include "frontel/map_model/map_store.h"
#include "frontel/tsdf/extraction.h"

namespace frontel::tsdf {

struct ElementDelta;

/// The map element of an extracted one: p_W = (k + ½)e, radius √3·e.
map::Element ToMapElement(const Element& element, double voxel_m);
/// The map region of a delta: a box [lo e, (hi + 1) e) or the POI's sphere.
map::ClearRegion ToRegion(const ElementDelta& delta, double voxel_m);
/// One MapDelta for a batch of extractions applied in order: every region
/// clears first, so an element that a later extraction of the batch clears
/// is left out (as applying them in turn would).
map::MapDelta ToMapDelta(std::span<const ElementDelta> deltas, double voxel_m, std::string source = "",
                         int64_t delta_id = 0);

}  // namespace frontel::tsdf
