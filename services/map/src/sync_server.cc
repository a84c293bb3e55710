#include "frontel/bus/map_codec.h"
#include "frontel/map/sync_server.h"

#include <algorithm>
#include <stdexcept>

namespace frontel::map {
namespace {

// Encoded size of a digest chunk's fixed part, plus slack for the strings.
constexpr size_t kDigestHeaderBytes = 64;
constexpr size_t kDigestEntryBytes = 3 * 4 + 8 + 8;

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

SyncResponse ServeSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options,
                       int64_t utime) {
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

  SyncResponse response;
  if (request.mode != map_sync_request_t::MODE_DIGEST) {
    map_sync_reply_t header{};
    header.utime = utime;
    header.request_id = request.request_id;
    header.client_id = request.client_id;
    header.map_version = store.version();
    header.block_size_m = static_cast<float>(store.block_size_m());
    response.replies.push_back(header);
    ChunkPacker packer(options.max_message_bytes, static_cast<size_t>(header.getEncodedSize()));
    const Block absent;  // a key the store never had: an empty block, version 0
    for (const BlockKey& key : keys) {
      const Block* block = store.Find(key);
      map_block_t m = EncodeBlock(key, block ? *block : absent, layout);
      if (!block) m.checksum = static_cast<int64_t>(EmptyChecksum());
      if (packer.StartsNewMessage(static_cast<size_t>(m.getEncodedSize()))) response.replies.push_back(header);
      response.replies.back().blocks.push_back(std::move(m));
    }
    for (size_t i = 0; i < response.replies.size(); ++i) {
      auto& r = response.replies[i];
      r.chunk_index = static_cast<int32_t>(i);
      r.num_chunks = static_cast<int32_t>(response.replies.size());
      r.num_blocks = static_cast<int32_t>(r.blocks.size());
      response.bytes += r.getEncodedSize();
    }
  }
  response.digests = MakeDigest(store, request.request_id, request.client_id, options.max_message_bytes, utime);
  for (const auto& d : response.digests) response.bytes += d.getEncodedSize();
  return response;
}

}  // namespace frontel::map
