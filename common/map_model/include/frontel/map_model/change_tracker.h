#pragma once
// The producer's side of change-only deltas: what it last sent, block by
// block, so that a delta carries only the blocks whose contents changed, each
// as a diff or whole (BlockEdit, map_store.h), whichever is smaller.
//
// The tracker holds the elements as the producer made them and, per block,
// the checksum the map computes of what it decodes: in LAYOUT_COMPACT16 the
// normals arrive quantised, so the tracker compares and checksums the
// quantised form. It never re-encodes a quantised normal: edits carry the
// producer's own elements (a block that cannot travel in compact16 carries
// the quantised ones in float32), so every receiver decodes exactly what the
// tracker checksummed.

#include <cstdint>
#include <map>
#include <vector>

#include "frontel/map_model/map_store.h"

namespace frontel::map {

struct ChangeStats {
  int64_t blocks_looked_at = 0;
  int64_t blocks_unchanged = 0;
  int64_t blocks_diff = 0;
  int64_t blocks_full = 0;
  int64_t elements_sent = 0;  ///< elements in the edits, removed positions included
};

class ChangeTracker {
 public:
  /// layout: kLayoutFloat32 or kLayoutCompact16, what the edits travel in.
  ChangeTracker(double block_size_m, int8_t layout);

  /// Applies a region delta (clear regions, add elements; no edits) to what
  /// was sent and returns the same change as block edits of the blocks whose
  /// contents change. A block whose diff would be at least diff_ratio of the
  /// whole block is sent whole.
  std::vector<BlockEdit> Track(const MapDelta& delta);
  /// Whole-block edits of what is held now for keys (empty blocks included):
  /// the repair of blocks the map could not apply an edit to.
  std::vector<BlockEdit> FullEdits(const std::vector<BlockKey>& keys) const;
  /// Replaces what was sent (a restarted producer: the elements it restored).
  void Reset(const std::vector<Element>& surfels, const std::vector<Element>& frontels);

  /// The blocks as the map holds them after every edit so far (quantised
  /// normals in compact16, checksums as the map computes them).
  std::map<BlockKey, Block> MapView() const;
  double block_size_m() const { return block_size_m_; }
  const ChangeStats& stats() const { return stats_; }
  double diff_ratio = 0.7;

 private:
  // Elements as the producer made them, in position order, with the
  // compact16 code of each normal (u | v << 16; 0 in float32).
  struct Part {
    std::vector<Element> elements;
    std::vector<uint32_t> codes;
  };
  struct Tracked {
    Part surfels, frontels;
    uint64_t checksum = 0;  // of the quantised form (what the map holds)
  };
  uint32_t Code(const Element& e) const;
  Element Quantised(const Element& e, uint32_t code) const;
  std::vector<Element> MapElements(const Part& part) const;
  uint64_t MapChecksum(const Tracked& t) const;
  BlockEdit Full(const BlockKey& key, const Tracked& t, uint64_t base) const;
  /// compact16 with radii that differ travels in float32: then quantised.
  void PrepareForWire(BlockEdit& edit) const;

  double block_size_m_;
  int8_t layout_;
  std::map<BlockKey, Tracked> blocks_;
  ChangeStats stats_;
};

}  // namespace frontel::map
