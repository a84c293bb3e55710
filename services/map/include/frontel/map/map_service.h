#pragma once
// frontel-map without the bus: the store, delta reassembly, sync answers,
// snapshots and status. MapServerNode (map_node.h) connects it to LCM.

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "frontel/bus/map_codec.h"
#include "frontel/common/config_checks.h"
#include "frontel/map/delta_assembler.h"
#include "frontel/map/sync_server.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/map_status_t.hpp"

namespace frontel::map {

/// services.frontel-map in config/system.yaml.
struct MapParams {
  double block_size_m = 0.25;
  std::string snapshot_dir = "/tmp/frontel-map";
  int keep_snapshots = 3;
  double status_period_s = 1.0;
  std::string wire_layout = "compact16";
  int max_message_bytes = 262144;
  double send_rate_mb_s = 100.0;
  int send_burst_bytes = 1048576;
  int max_queued_bytes = 256 << 20;
  double delta_timeout_s = 5.0;
  int max_pending_delta_bytes = 256 << 20;
  int max_delta_chunks = 4096;
  int applied_history = 4096;
  int status_recent_deltas = 32;
  int status_stale_blocks = 256;
  int status_missing_chunks = 1024;
  double nack_quiet_s = 0.1;

  template <class V>
  void Visit(V& v) {
    v("block_size_m", block_size_m, "edge of the voxel-aligned map blocks, m", config::InRange<double>(0.01, 100.0));
    v("snapshot_dir", snapshot_dir, "folder of the snapshots (\"\" = no persistence)");
    v("keep_snapshots", keep_snapshots, "snapshots kept, newest first (older good ones are the fallback)",
      config::InRange<int>(1, 100));
    v("status_period_s", status_period_s, "MAP_STATUS period, s", config::Positive<double>());
    v("wire_layout", wire_layout, "element layout of sync replies when the client leaves it open",
      config::OneOf({"float32", "compact16"}));
    v("max_message_bytes", max_message_bytes, "largest sync reply or digest chunk, bytes (under 1 MB)",
      config::InRange<int>(4096, 1000000));
    v("send_rate_mb_s", send_rate_mb_s, "pace of sync replies, MB/s (receivers must drain their socket buffer)",
      config::Positive<double>());
    v("send_burst_bytes", send_burst_bytes, "bytes sent back to back before pacing applies",
      config::InRange<int>(4096, 64 << 20));
    v("max_queued_bytes", max_queued_bytes, "sync replies waiting to be sent before new requests are refused, bytes",
      config::Positive<int>());
    v("delta_timeout_s", delta_timeout_s, "an incomplete multi-chunk delta is dropped after this, s",
      config::Positive<double>());
    v("max_pending_delta_bytes", max_pending_delta_bytes, "memory held by incomplete deltas, bytes",
      config::Positive<int>());
    v("max_delta_chunks", max_delta_chunks, "most chunks one delta may have", config::InRange<int>(1, 1000000));
    v("applied_history", applied_history, "applied delta ids remembered (re-sends of these change nothing)",
      config::InRange<int>(1, 10000000));
    v("status_recent_deltas", status_recent_deltas, "applied delta ids listed in MAP_STATUS",
      config::InRange<int>(0, 10000));
    v("status_stale_blocks", status_stale_blocks,
      "block edits that could not apply, listed in MAP_STATUS (the producer sends those blocks whole)",
      config::InRange<int>(0, 10000));
    v("status_missing_chunks", status_missing_chunks,
      "chunks of deltas held in part listed in MAP_STATUS (the NACK: their producer re-sends only those)",
      config::InRange<int>(0, 100000));
    v("nack_quiet_s", nack_quiet_s,
      "a delta held in part whose chunks stopped this long ago is NACKed by an early MAP_STATUS, s",
      config::InRange<double>(0.001, 60.0));
  }
};

struct MapServiceCounters {
  int64_t deltas_applied = 0;
  int64_t deltas_duplicate = 0;  ///< already applied: changed nothing
  int64_t deltas_rejected = 0;   ///< bad content or chunks
  int64_t deltas_expired = 0;    ///< incomplete, dropped
  int64_t edits_stale = 0;       ///< block edits that could not apply (listed in MAP_STATUS)
  int64_t nacks = 0;             ///< early MAP_STATUS sent because a delta held in part went quiet
  int64_t sync_requests = 0;
  int64_t sync_rejected = 0;
  int64_t snapshots_written = 0;
  int64_t snapshot_errors = 0;
  int64_t snapshots_rejected = 0;  ///< corrupt or truncated ones skipped on load
  std::string last_error;
};

class MapService {
 public:
  /// Loads the newest good snapshot from params.snapshot_dir (if any).
  explicit MapService(MapParams params);

  enum class DeltaResult { kIncomplete, kApplied, kDuplicate, kRejected };
  /// One MAP_DELTA chunk; a whole delta is applied. On kRejected, *error says why.
  DeltaResult OnDeltaChunk(const map_delta_t& chunk, double now_s, std::string* error = nullptr);
  void Expire(double now_s);
  /// True when a delta held in part went quiet (nack_quiet_s) since its last
  /// chunk: MAP_STATUS, which lists its missing chunks, should go now.
  bool TakeNackDue(double now_s);

  /// Writes a snapshot if deltas were applied since the last one; false on
  /// error (counted, in last_error).
  bool SaveSnapshotIfDirty();

  /// Plans the answer to a sync request (MapServerNode encodes its chunks
  /// as the pace allows: EncodeReplyChunk); throws std::invalid_argument for a bad one.
  SyncPlan PlanSyncRequest(const map_sync_request_t& request);
  /// Answers a sync request at once (every chunk encoded now); throws
  /// std::invalid_argument for a bad one.
  SyncResponse OnSyncRequest(const map_sync_request_t& request, int64_t utime);

  map_status_t MakeStatus(const std::string& server_id, int64_t utime) const;
  /// DigestHash of the store (hashed once per version).
  uint64_t digest_hash() const;

  const MapStore& store() const { return *store_; }
  const MapParams& params() const { return params_; }
  const MapServiceCounters& counters() const { return counters_; }
  /// The snapshot loaded at start ("" if none) and those rejected.
  const std::string& loaded_snapshot() const { return loaded_snapshot_; }
  const std::vector<std::string>& rejected_snapshots() const { return rejected_snapshots_; }

 private:
  MapParams params_;
  std::unique_ptr<MapStore> store_;
  std::unique_ptr<SnapshotDirectory> snapshots_;
  DeltaAssembler assembler_;
  SyncServeOptions serve_options_;
  MapServiceCounters counters_;
  bool dirty_ = false;
  std::deque<std::pair<int64_t, BlockKey>> stale_;  // (delta id, block), newest last
  mutable uint64_t digest_hash_ = 0;                // DigestHash at digest_version_
  mutable int64_t digest_version_ = -1;
  std::string loaded_snapshot_;
  std::vector<std::string> rejected_snapshots_;
};

}  // namespace frontel::map
