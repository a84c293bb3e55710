#include "frontel/map_model/element_map.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace frontel::map {
namespace {

bool BoxesOverlap(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& block_lo,
                  const Eigen::Vector3d& block_hi) {
  return (lo.array() <= block_hi.array()).all() && (block_lo.array() <= hi.array()).all();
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
  std::map<BlockKey, BlockElements> added;
  for (const Element& e : delta.surfels) added[BlockKeyOf(e.position_W, block_size_m_)].surfels.push_back(e);
  for (const Element& e : delta.frontels) added[BlockKeyOf(e.position_W, block_size_m_)].frontels.push_back(e);
  std::set<BlockKey> candidates;
  for (const auto& [key, parts] : added) candidates.insert(key);
  for (const ClearRegion& region : delta.clear_regions) {
    const Eigen::Vector3d lo = region.BoundsMin(), hi = region.BoundsMax();
    for (const auto& [key, block] : blocks_) {
      const Eigen::Vector3d block_lo = Eigen::Vector3d(key[0], key[1], key[2]) * block_size_m_;
      const Eigen::Vector3d block_hi = block_lo.array() + block_size_m_;
      if (BoxesOverlap(lo, hi, block_lo, block_hi)) candidates.insert(key);
    }
  }
  const BlockElements absent;
  for (const BlockKey& key : candidates) {
    ++journal_.blocks_looked_at;
    const auto found = blocks_.find(key);
    const BlockElements& old = found == blocks_.end() ? absent : found->second;
    const auto add_it = added.find(key);
    BlockElements next;
    bool touched = false;
    for (int kind = 0; kind < 2; ++kind) {
      const std::vector<Element>& was = kind == 0 ? old.surfels : old.frontels;
      std::vector<Element>& now = kind == 0 ? next.surfels : next.frontels;
      std::vector<Element> fresh;
      if (add_it != added.end()) fresh = std::move(kind == 0 ? add_it->second.surfels : add_it->second.frontels);
      std::stable_sort(fresh.begin(), fresh.end(), ElementLess);
      // What stays (outside every region), then merged with what is added,
      // both in position order, a kept element first at a tie; reserved for
      // exactly that (the block keeps this capacity).
      std::vector<Element> kept;
      kept.reserve(was.size());
      for (const Element& e : was) {
        const bool cleared = std::any_of(delta.clear_regions.begin(), delta.clear_regions.end(),
                                         [&](const ClearRegion& r) { return r.Contains(e.position_W); });
        if (!cleared) kept.push_back(e);
      }
      touched = touched || kept.size() != was.size();
      now.reserve(kept.size() + fresh.size());
      size_t j = 0;
      for (const Element& e : kept) {
        while (j < fresh.size() && ElementLess(fresh[j], e)) now.push_back(fresh[j++]);
        now.push_back(e);
      }
      while (j < fresh.size()) now.push_back(fresh[j++]);
      touched = touched || !fresh.empty();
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
