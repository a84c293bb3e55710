#pragma once
// The map's wire forms (DESIGN §1): map_block_t, map_delta_t chunks and
// map_region_t against the map model of frontel/map_model/ (no LCM there).
// Decoding validates everything a peer claims (regions, layouts, sizes,
// NaN) and throws std::invalid_argument naming what is wrong.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "frontel/map_block_edit_t.hpp"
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
/// EncodeBlock(key, block, layout).getEncodedSize(), without encoding (the
/// sync server plans its reply chunks with it).
size_t EncodedBlockSize(const BlockKey& key, const Block& block, int8_t layout);
/// Decodes a block's elements (version and checksum copied as they are);
/// throws std::invalid_argument for bad sizes, layouts or elements.
Block DecodeBlock(const map_block_t& message);

/// The one packing rule of the map's multi-message forms (MAP_DELTA chunks,
/// MAP_SYNC_REPLY chunks): whole parts (blocks, edits) into messages of about
/// max_bytes at most, so each message decodes on its own; a part larger than
/// that travels alone. (common's chunking.h splits one opaque payload into
/// byte pieces instead: bustool's large pings, whose parts mean nothing alone.)
class ChunkPacker {
 public:
  ChunkPacker(size_t max_bytes, size_t header_bytes) : max_bytes_(max_bytes), header_bytes_(header_bytes) {}
  /// Counts a part of part_bytes in; true when it must start a new message
  /// (the current one holds parts and this one would pass the limit).
  bool StartsNewMessage(size_t part_bytes) {
    const bool fresh = parts_ > 0 && bytes_ + part_bytes > max_bytes_;
    if (fresh) {
      bytes_ = header_bytes_;
      parts_ = 0;
    }
    bytes_ += part_bytes;
    ++parts_;
    return fresh;
  }

 private:
  size_t max_bytes_;
  size_t header_bytes_;
  size_t bytes_ = header_bytes_;
  size_t parts_ = 0;
};

/// The wire form of a block edit (its elements in layout, falling back to
/// float32 as EncodeBlock does) and back; DecodeEdit throws
/// std::invalid_argument for bad kinds, counts, sizes or elements (that the
/// elements lie in the block and in order is ValidateDelta's check).
map_block_edit_t EncodeEdit(const BlockEdit& edit, int8_t layout);
BlockEdit DecodeEdit(const map_block_edit_t& message);

/// Splits a delta's elements and edits into map_delta_t chunks of at most
/// max_message_bytes each (about), binned by block_size_m (the producer side;
/// tests and tools use it).
std::vector<map_delta_t> EncodeDelta(const MapDelta& delta, double block_size_m, int8_t layout,
                                     size_t max_message_bytes, int64_t utime);

}  // namespace frontel::map
