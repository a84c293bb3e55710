#pragma once
// The server side of MAP_SYNC, without the bus: a request becomes reply
// chunks (each under max_message_bytes) and digest chunks, all read from the
// store at one map version, ready to be sent in order.

#include <cstdint>
#include <vector>

#include "frontel/bus/map_codec.h"
#include "frontel/map_digest_t.hpp"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/map_sync_request_t.hpp"

namespace frontel::map {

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

/// Answers one request; throws std::invalid_argument for a malformed one
/// (unknown mode or layout, key count disagreeing with keys).
SyncResponse ServeSync(const MapStore& store, const map_sync_request_t& request, const SyncServeOptions& options,
                       int64_t utime);

/// The digest of the whole store, in chunks under max_message_bytes.
std::vector<map_digest_t> MakeDigest(const MapStore& store, int64_t request_id, const std::string& client_id,
                                     size_t max_message_bytes, int64_t utime);

}  // namespace frontel::map
