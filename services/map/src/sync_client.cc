#include "frontel/bus/map_codec.h"
#include "frontel/map/sync_client.h"

#include <stdexcept>

#include "frontel/bus/request.h"
#include "frontel/common/time.h"

namespace frontel::map {

int8_t LayoutFromName(const std::string& name) {
  if (name == "server") return map_block_t::LAYOUT_INVALID;
  if (name == "float32") return map_block_t::LAYOUT_FLOAT32;
  if (name == "compact16") return map_block_t::LAYOUT_COMPACT16;
  throw std::invalid_argument("unknown element layout '" + name + "' (server, float32, compact16)");
}

SyncClient::SyncClient(std::string client_id, SyncClientParams params)
    : client_id_(std::move(client_id)), params_(std::move(params)), layout_(LayoutFromName(params_.layout)) {}

map_sync_request_t SyncClient::NewRequest(int8_t mode, double now_s) {
  map_sync_request_t r{};
  r.utime = NowUtime();
  r.request_id = NewRequestId();
  r.client_id = client_id_;
  r.mode = mode;
  r.layout = layout_;
  r.since_version = std::max<int64_t>(synced_version_, 0);
  current_ = r;
  last_heard_s_ = now_s;
  heard_reply_ = false;
  digest_parts_.clear();
  ++stats_.requests_sent;
  return r;
}

std::optional<map_sync_request_t> SyncClient::RequestUpdate(double now_s) {
  if (current_) return std::nullopt;
  return NewRequest(map_sync_request_t::MODE_SINCE, now_s);
}

void SyncClient::StoreBlock(const map_block_t& m, bool unconditional) {
  const BlockKey key{m.key[0], m.key[1], m.key[2]};
  const auto it = blocks_.find(key);
  // A late reply must not undo a newer block; a requested repair is taken as is.
  if (!unconditional && it != blocks_.end() && m.version < it->second.version) return;
  Block block = DecodeBlock(m);
  // float32 carries the exact elements, so the checksum can be verified.
  if (m.layout == map_block_t::LAYOUT_FLOAT32 && ElementsChecksum(block.surfels, block.frontels) != block.checksum) {
    throw std::invalid_argument("checksum does not match the elements");
  }
  if (block.empty()) {
    if (it == blocks_.end()) return;
    blocks_.erase(it);
  } else {
    blocks_[key] = std::move(block);
  }
  if (on_block_changed) on_block_changed(key);
}

void SyncClient::OnReply(const map_sync_reply_t& reply, double now_s) {
  if (reply.client_id != client_id_) return;
  ++stats_.replies_received;
  const bool for_current = current_ && reply.request_id == current_->request_id;
  if (for_current) {
    last_heard_s_ = now_s;
    heard_reply_ = true;
  }
  if (reply.block_size_m > 0) block_size_m_ = reply.block_size_m;
  const bool requested = for_current && current_->mode == map_sync_request_t::MODE_KEYS;
  for (const map_block_t& m : reply.blocks) {
    try {
      StoreBlock(m, requested);
      ++stats_.blocks_received;
      stats_.bytes_received += m.data_size;
    } catch (const std::invalid_argument& e) {
      ++stats_.rejected;  // the digest round will ask for it again
      stats_.last_error = "block (" + std::to_string(m.key[0]) + ", " + std::to_string(m.key[1]) + ", " +
                          std::to_string(m.key[2]) + "): " + e.what();
    }
  }
}

std::optional<map_sync_request_t> SyncClient::OnDigest(const map_digest_t& digest, double now_s) {
  if (digest.client_id != client_id_ || !current_ || digest.request_id != current_->request_id) return std::nullopt;
  ++stats_.digests_received;
  if (digest.num_chunks < 1 || digest.chunk_index < 0 || digest.chunk_index >= digest.num_chunks ||
      digest.num_blocks != static_cast<int32_t>(digest.versions.size()) ||
      digest.keys.size() != digest.versions.size() || digest.checksums.size() != digest.versions.size()) {
    ++stats_.rejected;
    stats_.last_error = "inconsistent digest chunk";
    return std::nullopt;
  }
  last_heard_s_ = now_s;
  auto& parts = digest_parts_[digest.map_version];
  parts[digest.chunk_index] = digest;
  if (static_cast<int32_t>(parts.size()) != digest.num_chunks) return std::nullopt;

  // The whole digest: compare, drop what the server no longer has, repair the rest.
  std::set<BlockKey> listed;
  std::vector<BlockKey> missing;
  for (const auto& [index, part] : parts) {
    for (size_t i = 0; i < part.versions.size(); ++i) {
      const BlockKey key{part.keys[i][0], part.keys[i][1], part.keys[i][2]};
      listed.insert(key);
      const auto it = blocks_.find(key);
      if (it == blocks_.end() || it->second.version != part.versions[i] ||
          it->second.checksum != static_cast<uint64_t>(part.checksums[i])) {
        missing.push_back(key);
      }
    }
  }
  for (auto it = blocks_.begin(); it != blocks_.end();) {
    if (listed.count(it->first)) {
      ++it;
      continue;
    }
    const BlockKey key = it->first;
    it = blocks_.erase(it);
    if (on_block_changed) on_block_changed(key);
  }
  if (missing.empty()) {
    synced_version_ = digest.map_version;
    synced_digest_hash_ = DigestHash(blocks_);
    current_.reset();
    digest_parts_.clear();
    return std::nullopt;
  }
  ++stats_.repairs;
  map_sync_request_t r = NewRequest(map_sync_request_t::MODE_KEYS, now_s);
  const size_t n = std::min(missing.size(), static_cast<size_t>(params_.max_keys_per_request));
  for (size_t i = 0; i < n; ++i) r.keys.push_back({missing[i][0], missing[i][1], missing[i][2]});
  r.num_keys = static_cast<int32_t>(n);
  current_ = r;
  return r;
}

std::optional<map_sync_request_t> SyncClient::Poll(double now_s) {
  if (!current_ || now_s - last_heard_s_ < params_.request_timeout_s) return std::nullopt;
  ++stats_.resends;
  if (heard_reply_ && current_->mode != map_sync_request_t::MODE_DIGEST) {
    // The blocks came, in part at least: the digest says what else is missing.
    return NewRequest(map_sync_request_t::MODE_DIGEST, now_s);
  }
  last_heard_s_ = now_s;
  ++stats_.requests_sent;
  current_->utime = NowUtime();
  return current_;  // the same request, same id
}

void SyncClient::OnDeltaChunk(const map_delta_t& chunk, double now_s) {
  if (!params_.apply_deltas) return;
  assembler_.Expire(now_s);
  // A re-send of a delta already heard or applied costs nothing more.
  if (done_ids_.count(chunk.delta_id) || heard_.count(chunk.delta_id)) return;
  try {
    auto whole = assembler_.Add(chunk, now_s);
    if (!whole) return;
    MapDelta delta = DecodeDelta(*whole);
    const int64_t id = delta.delta_id;
    heard_[id] = std::move(delta);
    while (static_cast<int>(heard_.size()) > params_.max_pending_deltas) heard_.erase(heard_.begin());
  } catch (const std::exception& e) {
    ++stats_.rejected;  // the server rejects it too, or a sync brings what it held
    stats_.last_error = "delta " + std::to_string(chunk.delta_id) + ": " + e.what();
  }
}

void SyncClient::ApplyHeard(const MapDelta& delta, int64_t version) {
  const DeltaEffect effect = ApplyDelta(blocks_, block_size_m_, delta, version, /*verify=*/false);
  for (const BlockKey& key : effect.changed) {
    const auto it = blocks_.find(key);
    if (it != blocks_.end() && it->second.empty()) blocks_.erase(it);
    if (on_block_changed) on_block_changed(key);
  }
}

std::optional<map_sync_request_t> SyncClient::OnStatus(const map_status_t& status, double now_s) {
  if (!params_.apply_deltas) {
    if (status.map_version != synced_version_) return RequestUpdate(now_s);
    return std::nullopt;
  }
  if (current_) return std::nullopt;  // a round runs; its digest says where it ends
  if (synced_version_ < 0) return RequestUpdate(now_s);
  std::map<int64_t, int64_t> id_of;  // version -> delta id
  const size_t n = std::min(status.applied_delta_ids.size(), status.applied_versions.size());
  for (size_t i = 0; i < n; ++i) id_of[status.applied_versions[i]] = status.applied_delta_ids[i];
  for (const auto& [version, id] : id_of) {
    if (version > synced_version_) break;
    heard_.erase(id);
    done_ids_.insert(id);
  }
  bool applied = false;
  while (synced_version_ < status.map_version && block_size_m_ > 0) {
    const auto placed = id_of.find(synced_version_ + 1);
    if (placed == id_of.end()) break;
    const auto heard = heard_.find(placed->second);
    if (heard == heard_.end()) break;
    try {
      ValidateDelta(heard->second, block_size_m_);
    } catch (const std::invalid_argument& e) {
      stats_.last_error = e.what();
      break;
    }
    ApplyHeard(heard->second, synced_version_ + 1);
    done_ids_.insert(placed->second);
    heard_.erase(heard);
    ++synced_version_;
    ++stats_.deltas_applied;
    applied = true;
  }
  while (done_ids_.size() > 4096) done_ids_.erase(done_ids_.begin());
  if (synced_version_ < status.map_version) {
    ++stats_.delta_gaps;  // a delta it did not hear: what changed since its version
    return RequestUpdate(now_s);
  }
  const uint64_t mine = applied ? DigestHash(blocks_) : synced_digest_hash_;
  if (synced_version_ > status.map_version || mine != static_cast<uint64_t>(status.map_digest)) {
    ++stats_.digest_mismatches;  // the digest round repairs the blocks that differ
    return NewRequest(map_sync_request_t::MODE_DIGEST, now_s);
  }
  synced_digest_hash_ = mine;
  return std::nullopt;
}

MapCounts SyncClient::Counts() const {
  MapCounts c;
  for (const auto& [key, block] : blocks_) {
    ++c.blocks;
    c.surfels += static_cast<int64_t>(block.surfels.size());
    c.frontels += static_cast<int64_t>(block.frontels.size());
  }
  c.bytes = (c.surfels + c.frontels) * static_cast<int64_t>(sizeof(Element));
  return c;
}

}  // namespace frontel::map
