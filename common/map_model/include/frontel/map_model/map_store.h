#pragma once
// Σ (surfels) and Φ (frontels) in voxel-aligned blocks, each with the map
// version of its last change and a checksum. No bus here (the wire forms are
// frontel/bus/map_codec.h): frontel-map, frontel-tsdf, the replicas and the
// tests drive it directly.
//
// A delta clears its regions, then adds its elements, then applies its block
// edits (BlockEdit: a block set whole, or a diff against the checksum the
// producer believes the block has). Apply() validates the whole delta before
// it changes anything (atomic) and applies a (source, delta_id) at most once
// (idempotent). The map version rises by one per applied delta and every
// block whose contents it changes takes that version. A block emptied by a
// delta stays as an empty block (a tombstone) so that a replica syncing
// "since v" learns of the deletion.
//
// An edit that cannot apply is stale and changes nothing: a diff whose base
// checksum is not the block's (a delta before it was lost), or any edit of a
// delta older than the one that last edited the block (a late re-send). The
// result lists stale blocks; their producer sends them whole again.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "frontel/map_model/element_codec.h"

namespace frontel::map {

/// Block index (i, j, k): the block covers [i, i+1) x [j, j+1) x [k, k+1) times the block size.
using BlockKey = std::array<int32_t, 3>;

struct Block {
  int64_t version = 0;    ///< map version of the last change
  uint64_t checksum = 0;  ///< ElementsChecksum(surfels, frontels)
  std::vector<Element> surfels;
  std::vector<Element> frontels;
  /// delta_id of the delta whose edit last set this block (0: none known;
  /// not persisted, not on the wire): an older delta's edit is stale.
  int64_t edit_delta_id = 0;

  bool empty() const { return surfels.empty() && frontels.empty(); }
  size_t size() const { return surfels.size() + frontels.size(); }
};

/// A region a delta clears: an axis-aligned box (min_W <= p < max_W) or a
/// sphere (|p - center_W| <= radius_m).
struct ClearRegion {
  enum class Shape { kBox, kSphere };
  Shape shape = Shape::kBox;
  Eigen::Vector3d min_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double radius_m = 0.0;

  static ClearRegion Box(const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W);
  static ClearRegion Sphere(const Eigen::Vector3d& center_W, double radius_m);
  bool Contains(const Eigen::Vector3f& p_W) const;
  /// Lower and upper corner of a box holding the region.
  Eigen::Vector3d BoundsMin() const;
  Eigen::Vector3d BoundsMax() const;
};

/// "" if the region is usable (finite, min <= max, within 1e6 m, radius >= 0), else why not.
std::string ValidateRegion(const ClearRegion& region);

/// Elements in a block are kept in this order by block edits: position x,
/// then y, then z (positions in one block's surfels, or frontels, differ).
bool PositionLess(const Eigen::Vector3f& a, const Eigen::Vector3f& b);
inline bool ElementLess(const Element& a, const Element& b) { return PositionLess(a.position_W, b.position_W); }
/// The checksum of an empty block (what a block that is absent has).
uint64_t EmptyChecksum();
/// The checksum a block has for an edit's base: EmptyChecksum() when empty.
inline uint64_t EffectiveChecksum(const Block& block) { return block.empty() ? EmptyChecksum() : block.checksum; }

/// One block's change (map_block_edit_t): kFull sets the block to surfels and
/// frontels; kDiff applies to a block whose checksum is base_checksum, removes
/// the elements at the removed positions and adds surfels / frontels, an
/// element at the position of an existing one replacing it. Elements of both
/// kinds in position order (ElementLess); checksum: the block's after the edit.
struct BlockEdit {
  enum class Kind { kFull, kDiff };
  BlockKey key{};
  Kind kind = Kind::kFull;
  uint64_t base_checksum = 0;
  uint64_t checksum = 0;
  std::vector<Eigen::Vector3f> removed_surfels;
  std::vector<Eigen::Vector3f> removed_frontels;
  std::vector<Element> surfels;
  std::vector<Element> frontels;
};

/// A whole delta (all chunks), decoded.
struct MapDelta {
  std::string source;
  int64_t delta_id = 0;
  std::vector<ClearRegion> clear_regions;
  std::vector<Element> surfels;
  std::vector<Element> frontels;
  std::vector<BlockEdit> edits;  ///< applied after the regions and elements; one per key
};

struct AppliedDelta {
  std::string source;
  int64_t delta_id = 0;
  int64_t version = 0;  ///< the map version it produced
};

struct MapCounts {
  int64_t blocks = 0;  ///< non-empty blocks
  int64_t surfels = 0;
  int64_t frontels = 0;
  int64_t bytes = 0;  ///< element memory, bytes
};

/// One number for a whole map: FNV-1a 64 over the key, version and checksum
/// of every non-empty block in key order (what MAP_DIGEST lists). A replica
/// that holds the server's map version exactly has the server's value; the
/// map server and the replicas report its top 52 bits as the heartbeat
/// counter `map_digest` (DigestCounter: exact in a JSON reader's double), so
/// a bench can compare them.
uint64_t DigestHash(const std::map<BlockKey, Block>& blocks);
inline int64_t DigestCounter(uint64_t digest_hash) { return static_cast<int64_t>(digest_hash >> 12); }

/// The block of a position for blocks of block_size_m.
BlockKey BlockKeyOf(const Eigen::Vector3f& p_W, double block_size_m);

/// Throws std::invalid_argument naming the first problem of a delta: an
/// invalid element or region, an edit's element outside its block or out of
/// position order, a non-finite removed position, two edits of one block.
void ValidateDelta(const MapDelta& delta, double block_size_m);

struct DeltaEffect {
  std::vector<BlockKey> changed;  ///< blocks whose contents changed (sorted)
  std::vector<BlockKey> stale;    ///< blocks whose edit could not apply
};
/// Applies a validated delta to blocks as the map applies it, changed blocks
/// taking new_version. verify: an edit whose result does not have the edit's
/// checksum is stale (the map server); without it the edit's checksum is
/// taken (a replica whose elements came in compact16 from a sync).
DeltaEffect ApplyDelta(std::map<BlockKey, Block>& blocks, double block_size_m, const MapDelta& delta,
                       int64_t new_version, bool verify);

class MapStore {
 public:
  /// block_size_m > 0; applied_history: how many applied delta ids are
  /// remembered for idempotence.
  explicit MapStore(double block_size_m, size_t applied_history = 4096);

  struct ApplyResult {
    bool applied = false;  ///< false: this delta id was applied before
    int64_t version = 0;   ///< the version the delta produced
    std::vector<BlockKey> changed_blocks;
    std::vector<BlockKey> stale_blocks;  ///< edits that could not apply (see above)
  };
  /// Applies a delta atomically and at most once; throws std::invalid_argument
  /// (the map unchanged) for invalid content.
  ApplyResult Apply(const MapDelta& delta);

  /// The version a delta produced, if it is among the remembered ones.
  std::optional<int64_t> AppliedVersion(const std::string& source, int64_t delta_id) const;
  const std::deque<AppliedDelta>& applied() const { return applied_; }

  BlockKey KeyOf(const Eigen::Vector3f& p_W) const;
  double block_size_m() const { return block_size_m_; }
  int64_t version() const { return version_; }
  /// Every block, empty ones (deleted) included.
  const std::map<BlockKey, Block>& blocks() const { return blocks_; }
  const Block* Find(const BlockKey& key) const;
  /// Keys of the blocks (empty ones included) changed after `version`.
  std::vector<BlockKey> ChangedSince(int64_t version) const;
  MapCounts Counts() const;

  /// Replaces the whole state (snapshot reload); checks every block's
  /// checksum and key and throws std::invalid_argument on a mismatch.
  void Restore(int64_t version, std::map<BlockKey, Block> blocks, std::deque<AppliedDelta> applied);

 private:
  double block_size_m_;
  size_t applied_history_;
  int64_t version_ = 0;
  std::map<BlockKey, Block> blocks_;
  std::deque<AppliedDelta> applied_;
  std::map<std::pair<std::string, int64_t>, int64_t> applied_index_;
};

}  // namespace frontel::map
