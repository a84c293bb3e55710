#include "frontel/map/delta_assembler.h"

#include <algorithm>
#include <stdexcept>

namespace frontel::map {

std::optional<std::vector<map_delta_t>> DeltaAssembler::Add(map_delta_t chunk, double now_s) {
  if (chunk.num_chunks < 1 || chunk.num_chunks > limits_.max_chunks || chunk.chunk_index < 0 ||
      chunk.chunk_index >= chunk.num_chunks) {
    throw std::invalid_argument("delta " + std::to_string(chunk.delta_id) + " from '" + chunk.source + "': chunk " +
                                std::to_string(chunk.chunk_index) + " of " + std::to_string(chunk.num_chunks) +
                                " is out of range (at most " + std::to_string(limits_.max_chunks) + " chunks)");
  }
  if (chunk.num_chunks == 1) return std::vector<map_delta_t>{std::move(chunk)};

  const Key key{chunk.source, chunk.delta_id};
  auto it = pending_.find(key);
  if (it == pending_.end()) {
    Pending p;
    p.num_chunks = chunk.num_chunks;
    p.chunks.resize(static_cast<size_t>(chunk.num_chunks));
    it = pending_.emplace(key, std::move(p)).first;
  } else if (it->second.num_chunks != chunk.num_chunks) {
    throw std::invalid_argument("delta " + std::to_string(chunk.delta_id) + ": chunks disagree on num_chunks");
  }
  Pending& p = it->second;
  p.last_heard_s = now_s;  // a re-send keeps what earlier sends brought
  p.nacked = false;
  auto& slot = p.chunks[static_cast<size_t>(chunk.chunk_index)];
  if (slot) return std::nullopt;  // a duplicate
  const int64_t bytes = chunk.getEncodedSize();
  slot = std::move(chunk);
  ++p.have;
  p.bytes += bytes;
  pending_bytes_ += bytes;

  if (p.have == p.num_chunks) {
    std::vector<map_delta_t> whole;
    whole.reserve(p.chunks.size());
    for (auto& c : p.chunks) whole.push_back(std::move(*c));
    pending_bytes_ -= p.bytes;
    pending_.erase(it);
    return whole;
  }
  while (pending_bytes_ > limits_.max_pending_bytes && !pending_.empty()) {
    auto oldest = pending_.begin();
    for (auto j = pending_.begin(); j != pending_.end(); ++j) {
      if (j->second.last_heard_s < oldest->second.last_heard_s) oldest = j;
    }
    pending_bytes_ -= oldest->second.bytes;
    pending_.erase(oldest);
    ++dropped_;
  }
  return std::nullopt;
}

std::vector<DeltaAssembler::Partial> DeltaAssembler::Missing(size_t max_chunks) const {
  std::vector<const std::pair<const Key, Pending>*> order;
  for (const auto& entry : pending_) order.push_back(&entry);
  std::stable_sort(order.begin(), order.end(),
                   [](const auto* a, const auto* b) { return a->second.last_heard_s > b->second.last_heard_s; });
  std::vector<Partial> out;
  size_t listed = 0;
  for (const auto* entry : order) {
    if (listed >= max_chunks) break;
    Partial partial{entry->first.first, entry->first.second, {}};
    const auto& chunks = entry->second.chunks;
    for (size_t i = 0; i < chunks.size() && listed < max_chunks; ++i) {
      if (!chunks[i]) {
        partial.missing.push_back(static_cast<int32_t>(i));
        ++listed;
      }
    }
    out.push_back(std::move(partial));
  }
  return out;
}

bool DeltaAssembler::TakeNackDue(double now_s, double quiet_s) {
  bool due = false;
  for (auto& [key, p] : pending_) {
    if (!p.nacked && now_s - p.last_heard_s >= quiet_s) {
      p.nacked = true;
      due = true;
    }
  }
  return due;
}

int64_t DeltaAssembler::Expire(double now_s) {
  int64_t n = 0;
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (now_s - it->second.last_heard_s > limits_.timeout_s) {
      pending_bytes_ -= it->second.bytes;
      it = pending_.erase(it);
      ++n;
    } else {
      ++it;
    }
  }
  dropped_ += n;
  return n;
}

}  // namespace frontel::map
