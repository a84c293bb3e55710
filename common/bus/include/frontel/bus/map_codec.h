#pragma once
// The map's wire forms (DESIGN §1): map_block_t, map_delta_t chunks and
// map_region_t against the map model of frontel/map_model/ (no LCM there).
// Decoding validates everything a peer claims (regions, layouts, sizes,
// NaN) and throws std::invalid_argument naming what is wrong.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "frontel/map_block_t.hpp"
#include "frontel/map_delta_t.hpp"
#include "frontel/map_model/map_store.h"
#include "frontel/map_region_t.hpp"

namespace frontel::map {

/// Decodes the chunks of one delta (any order, all present) into a MapDelta;
/// throws std::invalid_argument naming the problem (bad region, layout,
/// sizes, NaN, chunks that disagree).
MapDelta DecodeDelta(const std::vector<map_delta_t>& chunks);
ClearRegion DecodeRegion(const map_region_t& region);
map_region_t EncodeRegion(const ClearRegion& region);

/// The wire form of a block. `layout` LAYOUT_COMPACT16 falls back to
/// LAYOUT_FLOAT32 when the block's elements do not share one radius.
map_block_t EncodeBlock(const BlockKey& key, const Block& block, int8_t layout);
/// Decodes a block's elements (version and checksum copied as they are);
/// throws std::invalid_argument for bad sizes, layouts or elements.
Block DecodeBlock(const map_block_t& message);

/// Splits a delta's elements into map_delta_t chunks of at most
/// max_message_bytes each (about), binned by block_size_m (the producer side;
/// tests and tools use it).
std::vector<map_delta_t> EncodeDelta(const MapDelta& delta, double block_size_m, int8_t layout,
                                     size_t max_message_bytes, int64_t utime);

}  // namespace frontel::map
