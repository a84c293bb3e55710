#pragma once
// The producer's side of change-only deltas: what it last sent, block by
// block, so that a delta carries only the blocks whose contents changed, each
// as a diff or whole (BlockEdit, map_store.h), whichever is smaller.
//
// The tracker keeps no elements of its own: it reads the producer's
// ElementMap (element_map.h), whose journal holds what each block held before
// its changes since the last delta, and keeps per block only the checksum the
// map computes of what it decodes. In LAYOUT_COMPACT16 the normals arrive
// quantised, so the tracker compares and checksums the quantised form; an
// element whose normal changed but not its code is no change. It never
// re-encodes a quantised normal: edits carry the producer's own elements (a
// block that cannot travel in compact16 carries the quantised ones in
// float32), so every receiver decodes exactly what the tracker checksummed.

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "frontel/map_model/element_map.h"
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
  /// A tracker with an element map of its own (tests, tools).
  /// layout: kLayoutFloat32 or kLayoutCompact16, what the edits travel in.
  ChangeTracker(double block_size_m, int8_t layout);
  /// A tracker of the producer's map: what it holds now counts as sent
  /// (Reset()); its journal is on while the tracker lives. The map must
  /// outlive the tracker.
  ChangeTracker(ElementMap& map, int8_t layout);
  ~ChangeTracker();
  ChangeTracker(const ChangeTracker&) = delete;
  ChangeTracker& operator=(const ChangeTracker&) = delete;

  /// Applies a region delta (clear regions, add elements; no edits) to the
  /// map and returns TakeChanges().
  std::vector<BlockEdit> Track(const MapDelta& delta);
  /// The map's changes since the last call as block edits of the blocks
  /// whose contents changed. A block whose diff would be at least diff_ratio
  /// of the whole block is sent whole.
  std::vector<BlockEdit> TakeChanges();
  /// Whole-block edits of what is held now for keys (empty blocks included):
  /// the repair of blocks the map could not apply an edit to.
  std::vector<BlockEdit> FullEdits(const std::vector<BlockKey>& keys) const;
  /// What the map holds now counts as sent (a restarted producer: the
  /// elements it restored); the journal is emptied.
  void Reset();

  /// The blocks as the map holds them after every edit so far (quantised
  /// normals in compact16, checksums as the map computes them).
  std::map<BlockKey, Block> MapView() const;
  double block_size_m() const { return map_->block_size_m(); }
  const ElementMap& map() const { return *map_; }
  const ChangeStats& stats() const { return stats_; }
  double diff_ratio = 0.7;

 private:
  uint32_t Code(const Element& e) const;
  Element Quantised(const Element& e) const;
  std::vector<Element> MapElements(const std::vector<Element>& elements) const;
  uint64_t MapChecksum(const BlockElements& block) const;
  BlockEdit Full(const BlockKey& key, const BlockElements& block, uint64_t checksum, uint64_t base) const;
  /// compact16 with radii that differ travels in float32: then quantised.
  void PrepareForWire(BlockEdit& edit) const;

  std::unique_ptr<ElementMap> owned_;
  ElementMap* map_;
  int8_t layout_;
  std::map<BlockKey, uint64_t> checksums_;  // of the non-empty blocks, as the map holds them
  ChangeStats stats_;
};

}  // namespace frontel::map
