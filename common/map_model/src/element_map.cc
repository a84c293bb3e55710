#include "frontel/map_model/element_map.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace frontel::map {
namespace {

bool BoxesOverlap(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& block_lo,
                  const Eigen::Vector3d& block_hi) {
  return (lo.array() <= block_hi.array()).all() && (block_lo.array() <= hi.array()).all();
}

// ElementLess, inline (PositionLess is out of line): the order check of
// ApplyGrouped runs over every added element.
inline bool InOrder(const Element& a, const Element& b) {
  const Eigen::Vector3f& p = a.position_W;
  const Eigen::Vector3f& q = b.position_W;
  if (p.x() != q.x()) return p.x() < q.x();
  if (p.y() != q.y()) return p.y() < q.y();
  return p.z() < q.z();
}

template <class T>
size_t VectorBytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

}  // namespace

ElementMap::ElementMap(double block_size_m) : block_size_m_(block_size_m) {
  if (!(block_size_m >= 1e-3) || !std::isfinite(block_size_m)) {
    throw std::invalid_argument("ElementMap: block size must be >= 1 mm");
  }
}

void ElementMap::Apply(const MapDelta& delta) {
  if (!delta.edits.empty()) throw std::invalid_argument("ElementMap::Apply: a delta with block edits");
  std::map<BlockKey, BlockElements> by_block;
  for (const Element& e : delta.surfels) by_block[BlockKeyOf(e.position_W, block_size_m_)].surfels.push_back(e);
  for (const Element& e : delta.frontels) by_block[BlockKeyOf(e.position_W, block_size_m_)].frontels.push_back(e);
  std::vector<std::pair<BlockKey, BlockElements>> added;
  added.reserve(by_block.size());
  for (auto& [key, parts] : by_block) {
    std::stable_sort(parts.surfels.begin(), parts.surfels.end(), ElementLess);
    std::stable_sort(parts.frontels.begin(), parts.frontels.end(), ElementLess);
    added.emplace_back(key, std::move(parts));
  }
  ApplyGrouped(delta.clear_regions, std::move(added));
}

void ElementMap::ApplyGrouped(const std::vector<ClearRegion>& clear_regions,
                              std::vector<std::pair<BlockKey, BlockElements>> added) {
  std::sort(added.begin(), added.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (size_t i = 0; i < added.size(); ++i) {
    if (i > 0 && added[i - 1].first == added[i].first)
      throw std::invalid_argument("ElementMap::ApplyGrouped: a block named twice");
    for (const std::vector<Element>* part : {&added[i].second.surfels, &added[i].second.frontels})
      if (!std::is_sorted(part->begin(), part->end(), InOrder))
        throw std::invalid_argument("ElementMap::ApplyGrouped: a block's elements out of position order");
  }
  // The blocks looked at: those added to and those under a region, in key order.
  std::vector<BlockKey> candidates;
  candidates.reserve(added.size());
  for (const auto& [key, parts] : added) candidates.push_back(key);
  for (const ClearRegion& region : clear_regions) {
    const Eigen::Vector3d lo = region.BoundsMin(), hi = region.BoundsMax();
    for (const auto& [key, block] : blocks_) {
      const Eigen::Vector3d block_lo = Eigen::Vector3d(key[0], key[1], key[2]) * block_size_m_;
      const Eigen::Vector3d block_hi = block_lo.array() + block_size_m_;
      if (BoxesOverlap(lo, hi, block_lo, block_hi)) candidates.push_back(key);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  const BlockElements absent;
  size_t next_added = 0;  // added and candidates are both in key order
  for (const BlockKey& key : candidates) {
    ++journal_.blocks_looked_at;
    const auto found = blocks_.find(key);
    const BlockElements& old = found == blocks_.end() ? absent : found->second;
    BlockElements* fresh_parts = nullptr;
    if (next_added < added.size() && added[next_added].first == key) fresh_parts = &added[next_added++].second;
    BlockElements next;
    bool touched = false;
    for (int kind = 0; kind < 2; ++kind) {
      const std::vector<Element>& was = kind == 0 ? old.surfels : old.frontels;
      std::vector<Element>& now = kind == 0 ? next.surfels : next.frontels;
      std::vector<Element> fresh;
      if (fresh_parts) fresh = std::move(kind == 0 ? fresh_parts->surfels : fresh_parts->frontels);
      // What stays (outside every region), then merged with what is added,
      // both in position order, a kept element first at a tie; reserved for
      // exactly that (the block keeps this capacity).
      std::vector<Element> kept;
      kept.reserve(was.size());
      for (const Element& e : was) {
        const bool cleared = std::any_of(clear_regions.begin(), clear_regions.end(),
                                         [&](const ClearRegion& r) { return r.Contains(e.position_W); });
        if (!cleared) kept.push_back(e);
      }
      touched = touched || kept.size() != was.size();
      touched = touched || !fresh.empty();
      if (kept.empty()) {
        now = std::move(fresh);  // nothing to merge with: the added elements as they are
        now.shrink_to_fit();
        continue;
      }
      now.reserve(kept.size() + fresh.size());
      size_t j = 0;
      for (const Element& e : kept) {
        while (j < fresh.size() && ElementLess(fresh[j], e)) now.push_back(fresh[j++]);
        now.push_back(e);
      }
      while (j < fresh.size()) now.push_back(fresh[j++]);
    }
    // A block that comes out as it was (an unchanged re-extraction) stays out of the journal.
    if (!touched || (next.surfels == old.surfels && next.frontels == old.frontels)) continue;
    Replace(key, std::move(next));
  }
}

void ElementMap::Replace(const BlockKey& key, BlockElements next) {
  const auto it = blocks_.find(key);
  if (it != blocks_.end()) {
    surfels_ -= it->second.surfels.size();
    frontels_ -= it->second.frontels.size();
  }
  surfels_ += next.surfels.size();
  frontels_ += next.frontels.size();
  if (journal_on_ && !journal_.before.count(key)) {
    // Moved out, not copied: the block is replaced now.
    journal_.before[key] = it != blocks_.end() ? std::move(it->second) : BlockElements{};
  }
  if (next.empty()) {
    if (it != blocks_.end()) blocks_.erase(it);
  } else if (it != blocks_.end()) {
    it->second = std::move(next);
  } else {
    blocks_.emplace(key, std::move(next));
  }
}

void ElementMap::SetBlock(const BlockKey& key, BlockElements elements) {
  for (const auto* part : {&elements.surfels, &elements.frontels}) {
    for (size_t i = 0; i < part->size(); ++i) {
      if (BlockKeyOf((*part)[i].position_W, block_size_m_) != key) {
        throw std::invalid_argument("ElementMap::SetBlock: element " + std::to_string(i) + " outside its block");
      }
      if (i > 0 && ElementLess((*part)[i], (*part)[i - 1])) {
        throw std::invalid_argument("ElementMap::SetBlock: elements not in position order");
      }
    }
  }
  if (elements.empty() && !blocks_.count(key)) return;
  Replace(key, std::move(elements));
}

void ElementMap::Clear() {
  if (journal_on_) {
    for (auto& [key, block] : blocks_) {
      if (!journal_.before.count(key)) journal_.before[key] = std::move(block);
    }
  }
  blocks_.clear();
  surfels_ = frontels_ = 0;
}

std::vector<Element> ElementMap::Surfels() const {
  std::vector<Element> all;
  all.reserve(surfels_);
  for (const auto& [key, block] : blocks_) all.insert(all.end(), block.surfels.begin(), block.surfels.end());
  return all;
}

std::vector<Element> ElementMap::Frontels() const {
  std::vector<Element> all;
  all.reserve(frontels_);
  for (const auto& [key, block] : blocks_) all.insert(all.end(), block.frontels.begin(), block.frontels.end());
  return all;
}

size_t ElementMap::MemoryBytes() const {
  // A std::map node: the value and about four words (colour, parent, two children).
  constexpr size_t kNodeBytes = sizeof(std::pair<const BlockKey, BlockElements>) + 4 * sizeof(void*);
  size_t bytes = sizeof(*this) + blocks_.size() * kNodeBytes;
  for (const auto& [key, block] : blocks_) bytes += VectorBytes(block.surfels) + VectorBytes(block.frontels);
  return bytes;
}

void ElementMap::set_journal(bool on) {
  journal_on_ = on;
  journal_ = ElementJournal{};
}

ElementJournal ElementMap::TakeJournal() { return std::exchange(journal_, ElementJournal{}); }

}  // namespace frontel::map
