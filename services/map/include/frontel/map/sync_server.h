#pragma once
// The server side of MAP_SYNC, without the bus. A request is planned when it
// arrives (which blocks, in which reply chunk: from the blocks' sizes, no
// encoding) and its reply chunks are encoded one by one when their turn to
// be sent comes (EncodeReplyChunk), so the first reply goes out at once and
// encoding overlaps the paced sending; the digest is made after the last
// reply chunk was encoded.
//
// The rule for num_chunks: it is fixed by the plan, and every chunk index
// 0 .. num_chunks-1 is sent exactly once per answer, so a client holding every
// index holds everything the answer carries. Each chunk holds its blocks as
// they are when it is encoded (a block changed after the plan travels in its
// new version; one that grew past the chunk's room is left out); the digest
// that closes the answer is read after the last chunk, so it is at least as
// new as every block sent, and the client's digest round repairs whatever
// changed meanwhile.

#include <cstdint>
#include <string>
#include <vector>

#include "frontel/bus/map_codec.h"
#include "frontel/map_digest_t.hpp"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/map_sync_request_t.hpp"

namespace frontel::map {

/// Every message of one answer, encoded at once (tests, tools and bench_map use it).
struct SyncResponse {
  std::vector<map_sync_reply_t> replies;
  std::vector<map_digest_t> digests;
  int64_t bytes = 0;  ///< encoded bytes of all of them
};

struct SyncServeOptions {
  size_t max_message_bytes = 262144;           ///< per reply or digest chunk (keep under 1 MB)
  int8_t layout = map_block_t::LAYOUT_COMPACT16;  ///< when the request leaves it to the server
  int32_t max_keys = 100000;                  ///< a MODE_KEYS request naming more is refused
};

/// One answer, planned: the blocks of each reply chunk (none for MODE_DIGEST).
struct SyncPlan {
  int64_t request_id = 0;
  std::string client_id;
  int8_t layout = map_block_t::LAYOUT_INVALID;  ///< the layout the blocks travel in
  size_t max_message_bytes = 0;
  std::vector<std::vector<BlockKey>> chunks;     ///< reply chunk i holds chunks[i]
  int64_t planned_bytes = 0;                     ///< encoded size of the replies as planned, plus the digest's
  size_t num_chunks() const { return chunks.size(); }
};

/// Plans the answer to one request; throws std::invalid_argument for a
/// malformed one (unknown mode or layout, key count disagreeing with keys).
SyncPlan PlanSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options);

/// Reply chunk `index` of a plan, its blocks read from the store as it is now
/// (map_version: the store's version now). A block that would push the chunk
/// past max_message_bytes (it grew since the plan) is left out: *left_out
/// counts those (the digest round repairs them).
map_sync_reply_t EncodeReplyChunk(const MapStore& store, const SyncPlan& plan, size_t index, int64_t utime,
                                  int64_t* left_out = nullptr);

/// Every reply chunk of a plan and the digest, encoded now.
SyncResponse ServePlan(const MapStore& store, const SyncPlan& plan, int64_t utime);

/// Answers one request at once: the plan, every reply chunk, the digest.
SyncResponse ServeSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options,
                       int64_t utime);

/// The digest of the whole store, in chunks under max_message_bytes.
std::vector<map_digest_t> MakeDigest(const MapStore& store, int64_t request_id, const std::string& client_id,
                                     size_t max_message_bytes, int64_t utime);

}  // namespace frontel::map
