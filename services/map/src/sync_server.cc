#include "frontel/bus/map_codec.h"
#include "frontel/map/sync_server.h"

#include <algorithm>
#include <stdexcept>

namespace frontel::map {
namespace {

// Encoded size of a digest chunk's fixed part, plus slack for the strings.
constexpr size_t kDigestHeaderBytes = 64;
constexpr size_t kDigestEntryBytes = 3 * 4 + 8 + 8;

const Block& Absent() {
  static const Block absent;  // a key the store never had: an empty block, version 0
  return absent;
}

map_sync_reply_t ReplyHeader(const MapStore& store, const SyncPlan& plan, int64_t utime) {
  map_sync_reply_t header{};
  header.utime = utime;
  header.request_id = plan.request_id;
  header.client_id = plan.client_id;
  header.map_version = store.version();
  header.block_size_m = static_cast<float>(store.block_size_m());
  header.num_chunks = static_cast<int32_t>(plan.chunks.size());
  return header;
}

}  // namespace

std::vector<map_digest_t> MakeDigest(const MapStore& store, int64_t request_id, const std::string& client_id,
                                     size_t max_message_bytes, int64_t utime) {
  map_digest_t header{};
  header.utime = utime;
  header.request_id = request_id;
  header.client_id = client_id;
  header.map_version = store.version();
  const size_t per_chunk =
      std::max<size_t>(1, (max_message_bytes - std::min(max_message_bytes, kDigestHeaderBytes + client_id.size())) /
                              kDigestEntryBytes);
  int32_t total = 0;
  for (const auto& [key, block] : store.blocks()) total += block.empty() ? 0 : 1;
  header.total_blocks = total;

  std::vector<map_digest_t> chunks{header};
  for (const auto& [key, block] : store.blocks()) {
    if (block.empty()) continue;
    if (chunks.back().versions.size() >= per_chunk) chunks.push_back(header);
    map_digest_t& d = chunks.back();
    d.keys.push_back({key[0], key[1], key[2]});
    d.versions.push_back(block.version);
    d.checksums.push_back(static_cast<int64_t>(block.checksum));
  }
  for (size_t i = 0; i < chunks.size(); ++i) {
    chunks[i].chunk_index = static_cast<int32_t>(i);
    chunks[i].num_chunks = static_cast<int32_t>(chunks.size());
    chunks[i].num_blocks = static_cast<int32_t>(chunks[i].versions.size());
  }
  return chunks;
}

SyncPlan PlanSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options) {
  int8_t layout = request.layout;
  if (layout == map_block_t::LAYOUT_INVALID) layout = options.layout;
  if (layout != map_block_t::LAYOUT_FLOAT32 && layout != map_block_t::LAYOUT_COMPACT16) {
    throw std::invalid_argument("sync request " + std::to_string(request.request_id) + ": unknown layout " +
                                std::to_string(request.layout));
  }
  std::vector<BlockKey> keys;
  switch (request.mode) {
    case map_sync_request_t::MODE_SINCE:
      if (request.since_version < 0) throw std::invalid_argument("sync request: since_version < 0");
      keys = store.ChangedSince(request.since_version);
      break;
    case map_sync_request_t::MODE_KEYS:
      if (request.num_keys < 0 || request.num_keys > options.max_keys ||
          static_cast<size_t>(request.num_keys) != request.keys.size()) {
        throw std::invalid_argument("sync request " + std::to_string(request.request_id) + ": num_keys " +
                                    std::to_string(request.num_keys) + " is negative, over " +
                                    std::to_string(options.max_keys) + " or disagrees with keys");
      }
      for (const auto& k : request.keys) {
        if (k.size() != 3) throw std::invalid_argument("sync request: a key without 3 indices");
        keys.push_back({k[0], k[1], k[2]});
      }
      std::sort(keys.begin(), keys.end());
      keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
      break;
    case map_sync_request_t::MODE_DIGEST: break;
    default:
      throw std::invalid_argument("sync request " + std::to_string(request.request_id) + ": unknown mode " +
                                  std::to_string(request.mode));
  }

  SyncPlan plan;
  plan.request_id = request.request_id;
  plan.client_id = request.client_id;
  plan.layout = layout;
  plan.max_message_bytes = options.max_message_bytes;
  if (request.mode != map_sync_request_t::MODE_DIGEST) {
    // The same packing as encoding everything now would give, from the sizes alone.
    const size_t header_bytes = static_cast<size_t>(ReplyHeader(store, plan, 0).getEncodedSize());
    ChunkPacker packer(options.max_message_bytes, header_bytes);
    plan.chunks.emplace_back();
    plan.planned_bytes = static_cast<int64_t>(header_bytes);
    for (const BlockKey& key : keys) {
      const Block* block = store.Find(key);
      const size_t bytes = EncodedBlockSize(key, block ? *block : Absent(), layout);
      if (packer.StartsNewMessage(bytes)) {
        plan.chunks.emplace_back();
        plan.planned_bytes += static_cast<int64_t>(header_bytes);
      }
      plan.chunks.back().push_back(key);
      plan.planned_bytes += static_cast<int64_t>(bytes);
    }
  }
  int64_t blocks = 0;
  for (const auto& [key, block] : store.blocks()) blocks += block.empty() ? 0 : 1;
  plan.planned_bytes += blocks * static_cast<int64_t>(kDigestEntryBytes) + static_cast<int64_t>(kDigestHeaderBytes);
  return plan;
}

map_sync_reply_t EncodeReplyChunk(const MapStore& store, const SyncPlan& plan, size_t index, int64_t utime,
                                  int64_t* left_out) {
  if (index >= plan.chunks.size()) {
    throw std::out_of_range("sync reply chunk " + std::to_string(index) + " of " +
                            std::to_string(plan.chunks.size()));
  }
  map_sync_reply_t reply = ReplyHeader(store, plan, utime);
  reply.chunk_index = static_cast<int32_t>(index);
  size_t bytes = static_cast<size_t>(reply.getEncodedSize());
  for (const BlockKey& key : plan.chunks[index]) {
    const Block* block = store.Find(key);
    map_block_t m = EncodeBlock(key, block ? *block : Absent(), plan.layout);
    if (!block) m.checksum = static_cast<int64_t>(EmptyChecksum());
    const size_t part = static_cast<size_t>(m.getEncodedSize());
    // A block that grew since the plan may no longer fit (a lone block always goes).
    if (!reply.blocks.empty() && bytes + part > plan.max_message_bytes) {
      if (left_out) ++*left_out;
      continue;
    }
    bytes += part;
    reply.blocks.push_back(std::move(m));
  }
  reply.num_blocks = static_cast<int32_t>(reply.blocks.size());
  return reply;
}

SyncResponse ServePlan(const MapStore& store, const SyncPlan& plan, int64_t utime) {
  SyncResponse response;
  for (size_t i = 0; i < plan.num_chunks(); ++i) {
    response.replies.push_back(EncodeReplyChunk(store, plan, i, utime));
    response.bytes += response.replies.back().getEncodedSize();
  }
  response.digests = MakeDigest(store, plan.request_id, plan.client_id, plan.max_message_bytes, utime);
  for (const auto& d : response.digests) response.bytes += d.getEncodedSize();
  return response;
}

SyncResponse ServeSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options,
                       int64_t utime) {
  return ServePlan(store, PlanSync(store, request, options), utime);
}

}  // namespace frontel::map
