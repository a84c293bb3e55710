#include "frontel/map_model/map_store.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "frontel/common/hash.h"

namespace frontel::map {
namespace {

constexpr double kMaxRegionCoordinateM = 1.0e6;

bool BoxesOverlap(const Eigen::Vector3d& a_min, const Eigen::Vector3d& a_max, const Eigen::Vector3d& b_min,
                  const Eigen::Vector3d& b_max) {
  return (a_min.array() <= b_max.array()).all() && (b_min.array() <= a_max.array()).all();
}

}  // namespace

ClearRegion ClearRegion::Box(const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W) {
  ClearRegion r;
  r.shape = Shape::kBox;
  r.min_W = min_W;
  r.max_W = max_W;
  return r;
}

ClearRegion ClearRegion::Sphere(const Eigen::Vector3d& center_W, double radius_m) {
  ClearRegion r;
  r.shape = Shape::kSphere;
  r.center_W = center_W;
  r.radius_m = radius_m;
  return r;
}

bool ClearRegion::Contains(const Eigen::Vector3f& p_W) const {
  const Eigen::Vector3d p = p_W.cast<double>();
  if (shape == Shape::kBox) return (p.array() >= min_W.array()).all() && (p.array() < max_W.array()).all();
  return (p - center_W).squaredNorm() <= radius_m * radius_m;
}

std::string ValidateRegion(const ClearRegion& region) {
  if (region.shape == ClearRegion::Shape::kBox) {
    if (!region.min_W.allFinite() || !region.max_W.allFinite()) return "box region: non-finite corner";
    if ((region.min_W.array() > region.max_W.array()).any()) return "box region: min_W above max_W";
    if (region.min_W.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM ||
        region.max_W.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM) {
      return "box region: corner beyond 1e6 m";
    }
    return "";
  }
  if (!region.center_W.allFinite() || !std::isfinite(region.radius_m)) {
    return "sphere region: non-finite centre or radius";
  }
  if (region.radius_m < 0 || region.radius_m > kMaxRegionCoordinateM ||
      region.center_W.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM) {
    return "sphere region: radius negative or sizes beyond 1e6 m";
  }
  return "";
}

Eigen::Vector3d ClearRegion::BoundsMin() const {
  return shape == Shape::kBox ? min_W : (center_W.array() - radius_m).matrix();
}
Eigen::Vector3d ClearRegion::BoundsMax() const {
  return shape == Shape::kBox ? max_W : (center_W.array() + radius_m).matrix();
}

MapStore::MapStore(double block_size_m, size_t applied_history)
    : block_size_m_(block_size_m), applied_history_(std::max<size_t>(applied_history, 1)) {
  // Keys of elements within 1e4 m must fit in int32.
  if (!(block_size_m >= 1e-3) || !std::isfinite(block_size_m)) throw std::invalid_argument("block size must be >= 1 mm");
}

BlockKey MapStore::KeyOf(const Eigen::Vector3f& p_W) const { return BlockKeyOf(p_W, block_size_m_); }

const Block* MapStore::Find(const BlockKey& key) const {
  const auto it = blocks_.find(key);
  return it == blocks_.end() ? nullptr : &it->second;
}

std::optional<int64_t> MapStore::AppliedVersion(const std::string& source, int64_t delta_id) const {
  const auto it = applied_index_.find({source, delta_id});
  if (it == applied_index_.end()) return std::nullopt;
  return it->second;
}

bool PositionLess(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

uint64_t EmptyChecksum() {
  static const uint64_t empty = ElementsChecksum({}, {});
  return empty;
}

BlockKey BlockKeyOf(const Eigen::Vector3f& p_W, double block_size_m) {
  BlockKey key;
  for (int i = 0; i < 3; ++i) key[i] = static_cast<int32_t>(std::floor(static_cast<double>(p_W[i]) / block_size_m));
  return key;
}

void ValidateDelta(const MapDelta& delta, double block_size_m) {
  const std::string what = "delta " + std::to_string(delta.delta_id) + ": ";
  for (const auto* part : {&delta.surfels, &delta.frontels}) {
    for (size_t i = 0; i < part->size(); ++i) {
      const std::string why = ValidateElement((*part)[i]);
      if (!why.empty()) {
        throw std::invalid_argument(what + (part == &delta.surfels ? "surfel " : "frontel ") + std::to_string(i) +
                                    ": " + why);
      }
    }
  }
  for (size_t i = 0; i < delta.clear_regions.size(); ++i) {
    const std::string why = ValidateRegion(delta.clear_regions[i]);
    if (!why.empty()) throw std::invalid_argument(what + why);
  }
  std::set<BlockKey> keys;
  for (const BlockEdit& edit : delta.edits) {
    const std::string where = what + "edit of block (" + std::to_string(edit.key[0]) + ", " +
                              std::to_string(edit.key[1]) + ", " + std::to_string(edit.key[2]) + "): ";
    if (!keys.insert(edit.key).second) throw std::invalid_argument(where + "a second edit of the block");
    if (edit.kind == BlockEdit::Kind::kFull && !(edit.removed_surfels.empty() && edit.removed_frontels.empty())) {
      throw std::invalid_argument(where + "a whole block with removed positions");
    }
    for (const auto* part : {&edit.surfels, &edit.frontels}) {
      for (size_t i = 0; i < part->size(); ++i) {
        const Element& e = (*part)[i];
        const std::string why = ValidateElement(e);
        if (!why.empty()) throw std::invalid_argument(where + "element " + std::to_string(i) + ": " + why);
        if (BlockKeyOf(e.position_W, block_size_m) != edit.key) {
          throw std::invalid_argument(where + "element " + std::to_string(i) + " lies outside the block (blocks of " +
                                      std::to_string(block_size_m) + " m)");
        }
        if (i > 0 && ElementLess(e, (*part)[i - 1])) {
          throw std::invalid_argument(where + "elements not in position order");
        }
      }
    }
    for (const auto* part : {&edit.removed_surfels, &edit.removed_frontels}) {
      for (size_t i = 0; i < part->size(); ++i) {
        if (!(*part)[i].allFinite()) throw std::invalid_argument(where + "a non-finite removed position");
        if (i > 0 && PositionLess((*part)[i], (*part)[i - 1])) {
          throw std::invalid_argument(where + "removed positions not in position order");
        }
      }
    }
  }
}

namespace {

// old (in position order) minus the removed positions, with the upserts
// merged in (an upsert at an existing position replaces it).
std::vector<Element> MergeDiff(const std::vector<Element>& old, const std::vector<Eigen::Vector3f>& removed,
                               const std::vector<Element>& upserts) {
  std::vector<Element> out;
  out.reserve(old.size() + upserts.size());
  size_t r = 0, u = 0;
  for (const Element& e : old) {
    const Eigen::Vector3f& p = e.position_W;
    while (r < removed.size() && PositionLess(removed[r], p)) ++r;
    while (u < upserts.size() && PositionLess(upserts[u].position_W, p)) out.push_back(upserts[u++]);
    if (u < upserts.size() && upserts[u].position_W == p) {
      out.push_back(upserts[u++]);
      continue;
    }
    if (r < removed.size() && removed[r] == p) continue;
    out.push_back(e);
  }
  while (u < upserts.size()) out.push_back(upserts[u++]);
  return out;
}

}  // namespace

DeltaEffect ApplyDelta(std::map<BlockKey, Block>& blocks, double block_size_m, const MapDelta& delta,
                       int64_t new_version, bool verify) {
  std::set<BlockKey> changed;
  for (const ClearRegion& region : delta.clear_regions) {
    const Eigen::Vector3d lo = region.BoundsMin(), hi = region.BoundsMax();
    for (auto& [key, block] : blocks) {
      if (block.empty()) continue;
      const Eigen::Vector3d block_lo = Eigen::Vector3d(key[0], key[1], key[2]) * block_size_m;
      const Eigen::Vector3d block_hi = block_lo.array() + block_size_m;
      if (!BoxesOverlap(lo, hi, block_lo, block_hi)) continue;
      const size_t before = block.size();
      auto inside = [&region](const Element& e) { return region.Contains(e.position_W); };
      std::erase_if(block.surfels, inside);
      std::erase_if(block.frontels, inside);
      if (block.size() != before) changed.insert(key);
    }
  }
  for (const Element& e : delta.surfels) {
    const BlockKey key = BlockKeyOf(e.position_W, block_size_m);
    blocks[key].surfels.push_back(e);
    changed.insert(key);
  }
  for (const Element& e : delta.frontels) {
    const BlockKey key = BlockKeyOf(e.position_W, block_size_m);
    blocks[key].frontels.push_back(e);
    changed.insert(key);
  }
  for (const BlockKey& key : changed) {
    Block& block = blocks[key];
    block.version = new_version;
    block.checksum = ElementsChecksum(block.surfels, block.frontels);
  }

  DeltaEffect effect;
  for (const BlockEdit& edit : delta.edits) {
    auto it = blocks.find(edit.key);
    const Block absent;
    const Block& old = it == blocks.end() ? absent : it->second;
    const bool late = old.edit_delta_id != 0 && old.edit_delta_id >= delta.delta_id;
    if (late || (edit.kind == BlockEdit::Kind::kDiff && EffectiveChecksum(old) != edit.base_checksum)) {
      effect.stale.push_back(edit.key);
      continue;
    }
    Block next;
    if (edit.kind == BlockEdit::Kind::kFull) {
      next.surfels = edit.surfels;
      next.frontels = edit.frontels;
    } else {
      next.surfels = MergeDiff(old.surfels, edit.removed_surfels, edit.surfels);
      next.frontels = MergeDiff(old.frontels, edit.removed_frontels, edit.frontels);
    }
    next.checksum = verify ? ElementsChecksum(next.surfels, next.frontels) : edit.checksum;
    if (verify && next.checksum != edit.checksum) {
      effect.stale.push_back(edit.key);  // not what the producer holds: it sends the block whole
      continue;
    }
    next.edit_delta_id = delta.delta_id;
    if (it == blocks.end()) it = blocks.emplace(edit.key, Block{}).first;
    const bool same = EffectiveChecksum(it->second) == EffectiveChecksum(next) && !changed.count(edit.key);
    next.version = same ? it->second.version : new_version;
    it->second = std::move(next);
    if (!same) changed.insert(edit.key);
  }
  effect.changed.assign(changed.begin(), changed.end());
  return effect;
}

MapStore::ApplyResult MapStore::Apply(const MapDelta& delta) {
  // Everything is checked before anything changes: a bad delta leaves the map as it was.
  ValidateDelta(delta, block_size_m_);
  ApplyResult result;
  if (const auto version = AppliedVersion(delta.source, delta.delta_id)) {
    result.version = *version;
    return result;
  }
  const int64_t new_version = version_ + 1;
  DeltaEffect effect = ApplyDelta(blocks_, block_size_m_, delta, new_version, /*verify=*/true);
  version_ = new_version;
  applied_.push_back({delta.source, delta.delta_id, new_version});
  applied_index_[{delta.source, delta.delta_id}] = new_version;
  while (applied_.size() > applied_history_) {
    applied_index_.erase({applied_.front().source, applied_.front().delta_id});
    applied_.pop_front();
  }
  result.applied = true;
  result.version = new_version;
  result.changed_blocks = std::move(effect.changed);
  result.stale_blocks = std::move(effect.stale);
  return result;
}

std::vector<BlockKey> MapStore::ChangedSince(int64_t version) const {
  std::vector<BlockKey> keys;
  for (const auto& [key, block] : blocks_) {
    if (block.version > version) keys.push_back(key);
  }
  return keys;
}

uint64_t DigestHash(const std::map<BlockKey, Block>& blocks) {
  uint64_t hash = kFnv1a64Offset;
  for (const auto& [key, block] : blocks) {
    if (block.empty()) continue;
    hash = Fnv1a64(key.data(), sizeof(int32_t) * key.size(), hash);
    hash = Fnv1a64(&block.version, sizeof(block.version), hash);
    hash = Fnv1a64(&block.checksum, sizeof(block.checksum), hash);
  }
  return hash;
}

MapCounts MapStore::Counts() const {
  MapCounts c;
  for (const auto& [key, block] : blocks_) {
    if (block.empty()) continue;
    ++c.blocks;
    c.surfels += static_cast<int64_t>(block.surfels.size());
    c.frontels += static_cast<int64_t>(block.frontels.size());
  }
  c.bytes = (c.surfels + c.frontels) * static_cast<int64_t>(sizeof(Element));
  return c;
}

void MapStore::Restore(int64_t version, std::map<BlockKey, Block> blocks, std::deque<AppliedDelta> applied) {
  for (const auto& [key, block] : blocks) {
    if (block.version < 0 || block.version > version) throw std::invalid_argument("block version beyond the map version");
    if (block.checksum != ElementsChecksum(block.surfels, block.frontels)) {
      throw std::invalid_argument("block checksum does not match its elements");
    }
    for (const auto* part : {&block.surfels, &block.frontels}) {
      for (const Element& e : *part) {
        if (KeyOf(e.position_W) != key) throw std::invalid_argument("element outside its block");
      }
    }
  }
  version_ = version;
  blocks_ = std::move(blocks);
  applied_ = std::move(applied);
  applied_index_.clear();
  for (const AppliedDelta& a : applied_) applied_index_[{a.source, a.delta_id}] = a.version;
}

}  // namespace frontel::map
