#include "frontel/map_model/change_tracker.h"

#include <algorithm>
#include <set>
#include <stdexcept>

namespace frontel::map {
namespace {

bool HasRepeatedPosition(const std::vector<Element>& sorted) {
  for (size_t i = 1; i < sorted.size(); ++i) {
    if (sorted[i].position_W == sorted[i - 1].position_W) return true;
  }
  return false;
}

}  // namespace

ChangeTracker::ChangeTracker(double block_size_m, int8_t layout) : block_size_m_(block_size_m), layout_(layout) {
  if (!(block_size_m >= 1e-3) || !std::isfinite(block_size_m)) {
    throw std::invalid_argument("ChangeTracker: block size must be >= 1 mm");
  }
  if (layout != kLayoutFloat32 && layout != kLayoutCompact16) {
    throw std::invalid_argument("ChangeTracker: layout must be float32 or compact16");
  }
}

uint32_t ChangeTracker::Code(const Element& e) const {
  if (layout_ != kLayoutCompact16) return 0;
  int16_t u = 0, v = 0;
  EncodeOctahedral(e.normal_W, &u, &v);
  return static_cast<uint32_t>(static_cast<uint16_t>(u)) | (static_cast<uint32_t>(static_cast<uint16_t>(v)) << 16);
}

Element ChangeTracker::Quantised(const Element& e, uint32_t code) const {
  if (layout_ != kLayoutCompact16) return e;
  Element q = e;
  q.normal_W = DecodeOctahedral(static_cast<int16_t>(code & 0xffffu), static_cast<int16_t>(code >> 16));
  return q;
}

std::vector<Element> ChangeTracker::MapElements(const Part& part) const {
  std::vector<Element> out;
  out.reserve(part.elements.size());
  for (size_t i = 0; i < part.elements.size(); ++i) out.push_back(Quantised(part.elements[i], part.codes[i]));
  return out;
}

uint64_t ChangeTracker::MapChecksum(const Tracked& t) const {
  if (layout_ != kLayoutCompact16) return ElementsChecksum(t.surfels.elements, t.frontels.elements);
  return ElementsChecksum(MapElements(t.surfels), MapElements(t.frontels));
}

void ChangeTracker::PrepareForWire(BlockEdit& edit) const {
  // A compact16 block needs one radius; otherwise it travels in float32,
  // which must then carry what compact16 would have given.
  if (layout_ != kLayoutCompact16 || SharesOneRadius(edit.surfels, edit.frontels)) return;
  for (auto* part : {&edit.surfels, &edit.frontels}) {
    for (Element& e : *part) e = Quantised(e, Code(e));
  }
}

BlockEdit ChangeTracker::Full(const BlockKey& key, const Tracked& t, uint64_t base) const {
  BlockEdit edit;
  edit.key = key;
  edit.kind = BlockEdit::Kind::kFull;
  edit.base_checksum = base;
  edit.checksum = t.checksum;
  edit.surfels = t.surfels.elements;
  edit.frontels = t.frontels.elements;
  PrepareForWire(edit);
  return edit;
}

std::vector<BlockEdit> ChangeTracker::Track(const MapDelta& delta) {
  if (!delta.edits.empty()) throw std::invalid_argument("ChangeTracker::Track: the delta already holds edits");
  std::map<BlockKey, std::pair<std::vector<Element>, std::vector<Element>>> added;
  for (const Element& e : delta.surfels) added[BlockKeyOf(e.position_W, block_size_m_)].first.push_back(e);
  for (const Element& e : delta.frontels) added[BlockKeyOf(e.position_W, block_size_m_)].second.push_back(e);
  std::set<BlockKey> candidates;
  for (const auto& [key, parts] : added) candidates.insert(key);
  for (const ClearRegion& region : delta.clear_regions) {
    const Eigen::Vector3d lo = region.BoundsMin(), hi = region.BoundsMax();
    for (const auto& [key, t] : blocks_) {
      const Eigen::Vector3d block_lo = Eigen::Vector3d(key[0], key[1], key[2]) * block_size_m_;
      const Eigen::Vector3d block_hi = block_lo.array() + block_size_m_;
      if ((lo.array() <= block_hi.array()).all() && (block_lo.array() <= hi.array()).all()) candidates.insert(key);
    }
  }

  std::vector<BlockEdit> edits;
  for (const BlockKey& key : candidates) {
    ++stats_.blocks_looked_at;
    auto found = blocks_.find(key);
    const Tracked empty;
    const Tracked& old = found == blocks_.end() ? empty : found->second;
    const auto add_it = added.find(key);
    Tracked next;
    bool repeated = false;
    size_t removed_count = 0, upsert_count = 0;
    std::vector<Eigen::Vector3f> removed[2];
    std::vector<Element> upserts[2];
    for (int kind = 0; kind < 2; ++kind) {
      const Part& was = kind == 0 ? old.surfels : old.frontels;
      Part& now = kind == 0 ? next.surfels : next.frontels;
      // What stays of the block (outside every region), then what is added.
      Part kept;
      for (size_t i = 0; i < was.elements.size(); ++i) {
        const Element& e = was.elements[i];
        const bool cleared = std::any_of(delta.clear_regions.begin(), delta.clear_regions.end(),
                                         [&](const ClearRegion& r) { return r.Contains(e.position_W); });
        if (cleared) continue;
        kept.elements.push_back(e);
        kept.codes.push_back(was.codes[i]);
      }
      std::vector<Element> fresh;
      if (add_it != added.end()) fresh = kind == 0 ? add_it->second.first : add_it->second.second;
      std::stable_sort(fresh.begin(), fresh.end(), ElementLess);
      // Merge (both in position order).
      now.elements.reserve(kept.elements.size() + fresh.size());
      now.codes.reserve(kept.elements.size() + fresh.size());
      size_t i = 0, j = 0;
      while (i < kept.elements.size() || j < fresh.size()) {
        if (j == fresh.size() || (i < kept.elements.size() && !ElementLess(fresh[j], kept.elements[i]))) {
          now.elements.push_back(kept.elements[i]);
          now.codes.push_back(kept.codes[i++]);
        } else {
          now.codes.push_back(Code(fresh[j]));
          now.elements.push_back(fresh[j++]);
        }
      }
      repeated = repeated || HasRepeatedPosition(now.elements) || HasRepeatedPosition(was.elements);
      if (repeated) continue;
      // The diff of was -> now by position.
      i = 0;
      j = 0;
      while (i < was.elements.size() || j < now.elements.size()) {
        if (j == now.elements.size() ||
            (i < was.elements.size() && PositionLess(was.elements[i].position_W, now.elements[j].position_W))) {
          removed[kind].push_back(was.elements[i++].position_W);
        } else if (i == was.elements.size() ||
                   PositionLess(now.elements[j].position_W, was.elements[i].position_W)) {
          upserts[kind].push_back(now.elements[j++]);
        } else {
          const Element& a = was.elements[i];
          const Element& b = now.elements[j];
          const bool same = a.radius_m == b.radius_m &&
                            (layout_ == kLayoutCompact16 ? was.codes[i] == now.codes[j] : a.normal_W == b.normal_W);
          if (same) {
            // Keep what the map holds (the same code, so the same quantised normal).
            now.elements[j] = a;
          } else {
            upserts[kind].push_back(b);
          }
          ++i;
          ++j;
        }
      }
      removed_count += removed[kind].size();
      upsert_count += upserts[kind].size();
    }
    const uint64_t base = found == blocks_.end() ? EmptyChecksum() : (old.surfels.elements.empty() &&
                                                                       old.frontels.elements.empty()
                                                                           ? EmptyChecksum()
                                                                           : old.checksum);
    if (!repeated && removed_count == 0 && upsert_count == 0) {
      ++stats_.blocks_unchanged;
      continue;
    }
    next.checksum = next.surfels.elements.empty() && next.frontels.elements.empty() ? EmptyChecksum()
                                                                                     : MapChecksum(next);
    const size_t element_bytes = layout_ == kLayoutCompact16 ? kCompact16ElementBytes : kFloat32ElementBytes;
    const size_t full_bytes = (next.surfels.elements.size() + next.frontels.elements.size()) * element_bytes;
    const size_t diff_bytes = removed_count * 12 + upsert_count * element_bytes;
    if (repeated || static_cast<double>(diff_bytes) >= diff_ratio * static_cast<double>(full_bytes)) {
      edits.push_back(Full(key, next, base));
      ++stats_.blocks_full;
      stats_.elements_sent += static_cast<int64_t>(next.surfels.elements.size() + next.frontels.elements.size());
    } else {
      BlockEdit edit;
      edit.key = key;
      edit.kind = BlockEdit::Kind::kDiff;
      edit.base_checksum = base;
      edit.checksum = next.checksum;
      edit.removed_surfels = std::move(removed[0]);
      edit.removed_frontels = std::move(removed[1]);
      edit.surfels = std::move(upserts[0]);
      edit.frontels = std::move(upserts[1]);
      PrepareForWire(edit);
      edits.push_back(std::move(edit));
      ++stats_.blocks_diff;
      stats_.elements_sent += static_cast<int64_t>(removed_count + upsert_count);
    }
    if (next.surfels.elements.empty() && next.frontels.elements.empty()) {
      if (found != blocks_.end()) blocks_.erase(found);
    } else {
      blocks_[key] = std::move(next);
    }
  }
  return edits;
}

std::vector<BlockEdit> ChangeTracker::FullEdits(const std::vector<BlockKey>& keys) const {
  std::vector<BlockEdit> edits;
  std::set<BlockKey> unique(keys.begin(), keys.end());
  const Tracked empty{{}, {}, EmptyChecksum()};
  for (const BlockKey& key : unique) {
    const auto it = blocks_.find(key);
    edits.push_back(Full(key, it == blocks_.end() ? empty : it->second, 0));
  }
  return edits;
}

void ChangeTracker::Reset(const std::vector<Element>& surfels, const std::vector<Element>& frontels) {
  blocks_.clear();
  MapDelta all;
  all.surfels = surfels;
  all.frontels = frontels;
  const ChangeStats before = stats_;
  Track(all);
  stats_ = before;
}

std::map<BlockKey, Block> ChangeTracker::MapView() const {
  std::map<BlockKey, Block> out;
  for (const auto& [key, t] : blocks_) {
    Block& b = out[key];
    b.surfels = MapElements(t.surfels);
    b.frontels = MapElements(t.frontels);
    b.checksum = t.checksum;
  }
  return out;
}

}  // namespace frontel::map
