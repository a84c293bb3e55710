#pragma once
// Σ and Φ as their producer holds them (frontel-tsdf): blocks of elements, each
// kind in position order (ElementLess), changed by region deltas (clear the
// regions, then add the elements) exactly as the map applies them. This is
// the producer's only copy: the ChangeTracker (change_tracker.h) reads it and
// its journal instead of keeping elements of its own.
//
// With the journal on, the first change of a block since the last
// TakeJournal() keeps what the block held before (moved out, not copied), so
// the tracker can tell what changed since the last delta it sent.

#include <cstdint>
#include <map>
#include <vector>

#include "frontel/map_model/map_store.h"

namespace frontel::map {

/// One block's surfels and frontels, each in position order.
struct BlockElements {
  std::vector<Element> surfels;
  std::vector<Element> frontels;
  bool empty() const { return surfels.empty() && frontels.empty(); }
  size_t size() const { return surfels.size() + frontels.size(); }
};

/// What the blocks held before their first change since the last
/// TakeJournal(), and how many blocks the deltas looked at.
struct ElementJournal {
  std::map<BlockKey, BlockElements> before;  ///< absent blocks as empty
  int64_t blocks_looked_at = 0;  ///< blocks with added elements or non-empty under a region
};

class ElementMap {
 public:
  /// Throws std::invalid_argument unless block_size_m >= 1 mm and finite.
  explicit ElementMap(double block_size_m);

  /// Clears delta.clear_regions, then adds delta.surfels and delta.frontels
  /// (a block keeps what stays, then takes what is added, each kind in
  /// position order, an added element after a kept one at the same position).
  /// Throws std::invalid_argument for a delta with block edits.
  void Apply(const MapDelta& delta);
  /// Apply() of a delta whose elements come already grouped by block: clears
  /// the regions, then adds to each block of `added` its elements, each kind
  /// in position order (ElementLess; ties keep their order) and all inside
  /// that block, no block twice. The same result as Apply() of a MapDelta
  /// with these regions and elements, without bucketing and sorting them
  /// again (the fusion groups its extractions over its threads). Throws
  /// std::invalid_argument for a block named twice or a kind out of order.
  void ApplyGrouped(const std::vector<ClearRegion>& clear_regions,
                    std::vector<std::pair<BlockKey, BlockElements>> added);
  /// Sets a whole block (a checkpoint's restore); elements in position order
  /// inside the block, else std::invalid_argument. Empty: the block goes.
  void SetBlock(const BlockKey& key, BlockElements elements);
  void Clear();

  double block_size_m() const { return block_size_m_; }
  /// The non-empty blocks.
  const std::map<BlockKey, BlockElements>& blocks() const { return blocks_; }
  size_t surfel_count() const { return surfels_; }
  size_t frontel_count() const { return frontels_; }
  /// Every surfel (frontel), block by block in key order.
  std::vector<Element> Surfels() const;
  std::vector<Element> Frontels() const;
  /// Bytes the elements and blocks take (vector capacities, map nodes).
  size_t MemoryBytes() const;

  void set_journal(bool on);
  bool journal_on() const { return journal_on_; }
  /// The journal since the last call, emptied.
  ElementJournal TakeJournal();

 private:
  /// Sets a block (empty: erases it), counting and journalling what it held.
  void Replace(const BlockKey& key, BlockElements next);

  double block_size_m_;
  std::map<BlockKey, BlockElements> blocks_;
  size_t surfels_ = 0, frontels_ = 0;
  bool journal_on_ = false;
  ElementJournal journal_;
};

}  // namespace frontel::map
