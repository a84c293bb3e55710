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

void CheckLayout(int8_t layout) {
  if (layout != kLayoutFloat32 && layout != kLayoutCompact16) {
    throw std::invalid_argument("ChangeTracker: layout must be float32 or compact16");
  }
}

}  // namespace

ChangeTracker::ChangeTracker(double block_size_m, int8_t layout) : layout_(layout) {
  if (!(block_size_m >= 1e-3) || !std::isfinite(block_size_m)) {
    throw std::invalid_argument("ChangeTracker: block size must be >= 1 mm");
  }
  CheckLayout(layout);
  owned_ = std::make_unique<ElementMap>(block_size_m);
  map_ = owned_.get();
  map_->set_journal(true);
}

ChangeTracker::ChangeTracker(ElementMap& map, int8_t layout) : map_(&map), layout_(layout) {
  CheckLayout(layout);
  map_->set_journal(true);
  Reset();
}

ChangeTracker::~ChangeTracker() { map_->set_journal(false); }

uint32_t ChangeTracker::Code(const Element& e) const {
  if (layout_ != kLayoutCompact16) return 0;
  int16_t u = 0, v = 0;
  EncodeOctahedral(e.normal_W, &u, &v);
  return static_cast<uint32_t>(static_cast<uint16_t>(u)) | (static_cast<uint32_t>(static_cast<uint16_t>(v)) << 16);
}

Element ChangeTracker::Quantised(const Element& e) const {
  if (layout_ != kLayoutCompact16) return e;
  const uint32_t code = Code(e);
  Element q = e;
  q.normal_W = DecodeOctahedral(static_cast<int16_t>(code & 0xffffu), static_cast<int16_t>(code >> 16));
  return q;
}

std::vector<Element> ChangeTracker::MapElements(const std::vector<Element>& elements) const {
  if (layout_ != kLayoutCompact16) return elements;
  std::vector<Element> out;
  out.reserve(elements.size());
  for (const Element& e : elements) out.push_back(Quantised(e));
  return out;
}

uint64_t ChangeTracker::MapChecksum(const BlockElements& block) const {
  if (block.empty()) return EmptyChecksum();
  if (layout_ != kLayoutCompact16) return ElementsChecksum(block.surfels, block.frontels);
  return ElementsChecksum(MapElements(block.surfels), MapElements(block.frontels));
}

void ChangeTracker::PrepareForWire(BlockEdit& edit) const {
  // A compact16 block needs one radius; otherwise it travels in float32,
  // which must then carry what compact16 would have given.
  if (layout_ != kLayoutCompact16 || SharesOneRadius(edit.surfels, edit.frontels)) return;
  for (auto* part : {&edit.surfels, &edit.frontels}) {
    for (Element& e : *part) e = Quantised(e);
  }
}

BlockEdit ChangeTracker::Full(const BlockKey& key, const BlockElements& block, uint64_t checksum,
                              uint64_t base) const {
  BlockEdit edit;
  edit.key = key;
  edit.kind = BlockEdit::Kind::kFull;
  edit.base_checksum = base;
  edit.checksum = checksum;
  edit.surfels = block.surfels;
  edit.frontels = block.frontels;
  PrepareForWire(edit);
  return edit;
}

std::vector<BlockEdit> ChangeTracker::Track(const MapDelta& delta) {
  if (!delta.edits.empty()) throw std::invalid_argument("ChangeTracker::Track: the delta already holds edits");
  map_->Apply(delta);
  return TakeChanges();
}

std::vector<BlockEdit> ChangeTracker::TakeChanges() {
  ElementJournal journal = map_->TakeJournal();
  stats_.blocks_looked_at += journal.blocks_looked_at;
  // Blocks looked at whose elements came out the same never reach the journal.
  stats_.blocks_unchanged += journal.blocks_looked_at - static_cast<int64_t>(journal.before.size());
  const BlockElements absent;
  std::vector<BlockEdit> edits;
  for (const auto& [key, was_block] : journal.before) {
    const auto found = map_->blocks().find(key);
    const BlockElements& now_block = found == map_->blocks().end() ? absent : found->second;
    const auto sent = checksums_.find(key);
    const uint64_t base = sent == checksums_.end() ? EmptyChecksum() : sent->second;
    bool repeated = false;
    size_t removed_count = 0, upsert_count = 0;
    std::vector<Eigen::Vector3f> removed[2];
    std::vector<Element> upserts[2];
    for (int kind = 0; kind < 2; ++kind) {
      const std::vector<Element>& was = kind == 0 ? was_block.surfels : was_block.frontels;
      const std::vector<Element>& now = kind == 0 ? now_block.surfels : now_block.frontels;
      repeated = repeated || HasRepeatedPosition(now) || HasRepeatedPosition(was);
      if (repeated) continue;
      // The diff of was -> now by position (both in position order).
      size_t i = 0, j = 0;
      while (i < was.size() || j < now.size()) {
        if (j == now.size() || (i < was.size() && PositionLess(was[i].position_W, now[j].position_W))) {
          removed[kind].push_back(was[i++].position_W);
        } else if (i == was.size() || PositionLess(now[j].position_W, was[i].position_W)) {
          upserts[kind].push_back(now[j++]);
        } else {
          const Element& a = was[i];
          const Element& b = now[j];
          // The same code gives the same quantised normal: what the map holds.
          const bool same = a.radius_m == b.radius_m &&
                            (a.normal_W == b.normal_W || (layout_ == kLayoutCompact16 && Code(a) == Code(b)));
          if (!same) upserts[kind].push_back(b);
          ++i;
          ++j;
        }
      }
      removed_count += removed[kind].size();
      upsert_count += upserts[kind].size();
    }
    if (!repeated && removed_count == 0 && upsert_count == 0) {
      ++stats_.blocks_unchanged;
      continue;
    }
    const uint64_t checksum = MapChecksum(now_block);
    const size_t element_bytes = layout_ == kLayoutCompact16 ? kCompact16ElementBytes : kFloat32ElementBytes;
    const size_t full_bytes = now_block.size() * element_bytes;
    const size_t diff_bytes = removed_count * 12 + upsert_count * element_bytes;
    if (repeated || static_cast<double>(diff_bytes) >= diff_ratio * static_cast<double>(full_bytes)) {
      edits.push_back(Full(key, now_block, checksum, base));
      ++stats_.blocks_full;
      stats_.elements_sent += static_cast<int64_t>(now_block.size());
    } else {
      BlockEdit edit;
      edit.key = key;
      edit.kind = BlockEdit::Kind::kDiff;
      edit.base_checksum = base;
      edit.checksum = checksum;
      edit.removed_surfels = std::move(removed[0]);
      edit.removed_frontels = std::move(removed[1]);
      edit.surfels = std::move(upserts[0]);
      edit.frontels = std::move(upserts[1]);
      PrepareForWire(edit);
      edits.push_back(std::move(edit));
      ++stats_.blocks_diff;
      stats_.elements_sent += static_cast<int64_t>(removed_count + upsert_count);
    }
    if (now_block.empty()) {
      if (sent != checksums_.end()) checksums_.erase(sent);
    } else {
      checksums_[key] = checksum;
    }
  }
  return edits;
}

std::vector<BlockEdit> ChangeTracker::FullEdits(const std::vector<BlockKey>& keys) const {
  std::vector<BlockEdit> edits;
  std::set<BlockKey> unique(keys.begin(), keys.end());
  const BlockElements empty;
  for (const BlockKey& key : unique) {
    const auto it = map_->blocks().find(key);
    if (it == map_->blocks().end()) {
      edits.push_back(Full(key, empty, EmptyChecksum(), 0));
    } else {
      edits.push_back(Full(key, it->second, MapChecksum(it->second), 0));
    }
  }
  return edits;
}

void ChangeTracker::Reset() {
  map_->TakeJournal();
  checksums_.clear();
  for (const auto& [key, block] : map_->blocks()) checksums_[key] = MapChecksum(block);
}

std::map<BlockKey, Block> ChangeTracker::MapView() const {
  std::map<BlockKey, Block> out;
  for (const auto& [key, block] : map_->blocks()) {
    Block& b = out[key];
    b.surfels = MapElements(block.surfels);
    b.frontels = MapElements(block.frontels);
    const auto sum = checksums_.find(key);
    b.checksum = sum == checksums_.end() ? MapChecksum(block) : sum->second;
  }
  return out;
}

}  // namespace frontel::map
