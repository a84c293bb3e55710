#pragma once
// The client side of MAP_SYNC, without the bus: a replica of Σ/Φ kept equal
// to the map server's. The scorer (or any tool) links this; SyncClientNode
// (map_node.h) puts it on the bus.
//
// Protocol, loss being the normal case:
//  1. ask MODE_SINCE the version the replica holds (0 = everything);
//  2. the server sends the changed blocks in chunks, then the digest;
//  3. compare the replica with the digest: drop blocks the digest lacks, and
//     if some blocks differ, ask for exactly those (MODE_KEYS), back to 2;
//  4. when all agree the replica holds the digest's map version.
// With nothing heard for request_timeout_s the request is sent again; if
// some replies came but the digest did not, only the digest is asked for
// (MODE_DIGEST) and step 3 finds what else was lost.
//
// Told rather than pulling (apply_deltas): once synced, the replica applies
// the MAP_DELTAs it hears itself, in the order MAP_STATUS says the server
// applied them (delta id -> version), as the server does (ApplyDelta), and
// compares its DigestHash with the status's map_digest. Only a delta it did
// not hear (a gap in the versions) or a digest that differs starts a sync:
// MODE_SINCE its version, or MODE_DIGEST (which repairs the blocks that differ).

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "frontel/bus/map_codec.h"
#include "frontel/common/config_checks.h"
#include "frontel/map/delta_assembler.h"
#include "frontel/map_status_t.hpp"
#include "frontel/map_digest_t.hpp"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/map_sync_request_t.hpp"

namespace frontel::map {

struct SyncClientParams {
  double request_timeout_s = 1.0;  ///< resend when nothing arrived for this long, s
  int max_keys_per_request = 20000;  ///< blocks asked for by one MODE_KEYS request
  /// Layout asked for: "server" (its choice), "float32" (exact) or "compact16".
  std::string layout = "server";
  /// Apply the MAP_DELTAs heard (see above); false: sync after every MAP_STATUS that shows a new version.
  bool apply_deltas = true;
  int max_pending_deltas = 64;  ///< decoded deltas waiting for a MAP_STATUS to place them

  template <class V>
  void Visit(V& v) {
    v("request_timeout_s", request_timeout_s, "resend a sync request after this long without an answer, s",
      config::Positive<double>());
    v("max_keys_per_request", max_keys_per_request, "blocks asked for by one repair request",
      config::InRange<int>(1, 80000));
    v("layout", layout, "element layout asked for: server, float32 (exact) or compact16",
      config::OneOf({"server", "float32", "compact16"}));
    v("apply_deltas", apply_deltas, "apply the MAP_DELTAs heard instead of syncing after each one");
    v("max_pending_deltas", max_pending_deltas, "deltas heard and waiting for MAP_STATUS to place them",
      config::InRange<int>(1, 100000));
  }
};

/// map_block_t::LAYOUT_* for "server", "float32", "compact16".
int8_t LayoutFromName(const std::string& name);

struct SyncClientStats {
  int64_t requests_sent = 0;
  int64_t resends = 0;           ///< requests sent again after a timeout
  int64_t replies_received = 0;  ///< reply chunks for this client
  int64_t digests_received = 0;  ///< digest chunks for this client
  int64_t blocks_received = 0;
  int64_t bytes_received = 0;    ///< element data bytes in received blocks
  int64_t repairs = 0;           ///< MODE_KEYS rounds
  int64_t rejected = 0;          ///< blocks or chunks that failed to decode or verify
  int64_t deltas_applied = 0;    ///< MAP_DELTAs applied by the replica itself
  int64_t delta_gaps = 0;        ///< a MAP_STATUS version the heard deltas could not reach: synced instead
  int64_t digest_mismatches = 0; ///< after applying deltas the digest differed: repaired by sync
  std::string last_error;
};

class SyncClient {
 public:
  SyncClient(std::string client_id, SyncClientParams params);

  /// The replica's view of one block (checksum as the server computed it).
  using ReplicaBlocks = std::map<BlockKey, Block>;

  /// Starts a sync round unless one is running; returns the request to send.
  std::optional<map_sync_request_t> RequestUpdate(double now_s);
  /// A reply chunk (others' replies are ignored).
  void OnReply(const map_sync_reply_t& reply, double now_s);
  /// A digest chunk; returns the next request when the round goes on.
  std::optional<map_sync_request_t> OnDigest(const map_digest_t& digest, double now_s);
  /// Timeouts; returns a request to send again, if due.
  std::optional<map_sync_request_t> Poll(double now_s);
  /// A MAP_DELTA chunk (apply_deltas): kept until a MAP_STATUS places it.
  void OnDeltaChunk(const map_delta_t& chunk, double now_s);
  /// A MAP_STATUS: applies the deltas it places (apply_deltas) and returns a
  /// sync request when the replica cannot reach the server's version or
  /// digest by them (always, without apply_deltas, when the version differs).
  std::optional<map_sync_request_t> OnStatus(const map_status_t& status, double now_s);

  bool syncing() const { return current_.has_value(); }
  /// The map version the replica is known to hold exactly (-1 before the first sync).
  int64_t synced_version() const { return synced_version_; }
  /// DigestHash of the replica as it was when it last matched a digest
  /// (synced_version()); 0 before.
  uint64_t synced_digest_hash() const { return synced_digest_hash_; }
  double block_size_m() const { return block_size_m_; }
  const ReplicaBlocks& blocks() const { return blocks_; }
  MapCounts Counts() const;
  const SyncClientStats& stats() const { return stats_; }
  const std::string& client_id() const { return client_id_; }

  /// Called for each block that changed or disappeared in the replica
  /// (the scorer refreshes its buffers).
  std::function<void(const BlockKey&)> on_block_changed;

 private:
  map_sync_request_t NewRequest(int8_t mode, double now_s);
  void StoreBlock(const map_block_t& m, bool unconditional);
  void ApplyHeard(const MapDelta& delta, int64_t version);

  std::string client_id_;
  SyncClientParams params_;
  int8_t layout_;
  ReplicaBlocks blocks_;
  int64_t synced_version_ = -1;
  uint64_t synced_digest_hash_ = 0;
  double block_size_m_ = 0;
  SyncClientStats stats_;

  std::optional<map_sync_request_t> current_;
  double last_heard_s_ = 0;   // last send or answer for the current request
  bool heard_reply_ = false;  // some reply chunk arrived for it
  // Digest chunks of the current request, by map version then chunk index.
  std::map<int64_t, std::map<int32_t, map_digest_t>> digest_parts_;
  DeltaAssembler assembler_;
  std::map<int64_t, MapDelta> heard_;  // whole deltas heard, by delta id
  std::set<int64_t> done_ids_;         // applied or placed below the replica's version
};

}  // namespace frontel::map
