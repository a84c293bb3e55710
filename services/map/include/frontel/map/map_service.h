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
#include "frontel/map/delta_log.h"
#include "frontel/map/sync_server.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/map_status_t.hpp"

namespace frontel::map {

/// services.frontel-map in config/system.yaml.
struct MapParams {
  double block_size_m = 0.25;
  std::string snapshot_dir = "/tmp/frontel-map";
  int keep_snapshots = 3;
  double snapshot_log_ratio = 1.0;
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
    v("snapshot_log_ratio", snapshot_log_ratio,
      "deltas go to a log beside the snapshots; a full snapshot once the log holds this fraction of the "
      "last one's bytes (and on a clean stop; 0: a full snapshot after every batch of deltas)",
      config::InRange<double>(0.0, 1000.0));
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
  int64_t snapshot_errors = 0;     ///< snapshots or log records that could not be written
  int64_t snapshots_rejected = 0;  ///< corrupt or truncated ones skipped on load
  int64_t log_syncs = 0;           ///< batches of deltas made durable in the delta log (no full snapshot)
  int64_t deltas_replayed = 0;     ///< from the delta logs at start-up
  int64_t log_problems = 0;        ///< delta logs that stopped early at start-up (a torn or corrupt record)
  std::string last_error;
};

class MapService {
 public:
  /// Loads the newest good snapshot from params.snapshot_dir (if any) and
  /// replays the delta logs from its version on (LoadMapDirectory).
  explicit MapService(MapParams params);

  enum class DeltaResult { kIncomplete, kApplied, kDuplicate, kRejected };
  /// One MAP_DELTA chunk; a whole delta is applied. On kRejected, *error says why.
  DeltaResult OnDeltaChunk(const map_delta_t& chunk, double now_s, std::string* error = nullptr);
  void Expire(double now_s);
  /// True when a delta held in part went quiet (nack_quiet_s) since its last
  /// chunk: MAP_STATUS, which lists its missing chunks, should go now.
  bool TakeNackDue(double now_s);

  /// Makes every delta applied so far durable before MAP_STATUS lists it:
  /// syncs the delta log (delta_log.h), or writes a full snapshot when the
  /// log has outgrown snapshot_log_ratio of the last one or cannot be
  /// written. False on error (counted, in last_error).
  bool Persist();
  /// Writes a full snapshot if deltas were applied since the last one (a
  /// clean stop: one file then holds the whole map) and starts a new log;
  /// false on error (counted, in last_error).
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
  // A new log for the deltas after the current version; on failure the
  // next Persist writes a full snapshot instead.
  void StartLog();
  void NoteWriteError(const std::string& what);

  MapParams params_;
  std::unique_ptr<MapStore> store_;
  std::unique_ptr<SnapshotDirectory> snapshots_;
  DeltaAssembler assembler_;
  SyncServeOptions serve_options_;
  MapServiceCounters counters_;
  bool dirty_ = false;     // deltas applied since the last full snapshot (in the log)
  bool unsynced_ = false;  // deltas applied since the last Persist
  std::unique_ptr<DeltaLogWriter> log_;  // null: no persistence, or the log failed (a full snapshot next)
  uint64_t snapshot_bytes_ = 0;          // of the last full snapshot written or loaded
  std::deque<std::pair<int64_t, BlockKey>> stale_;  // (delta id, block), newest last
  mutable uint64_t digest_hash_ = 0;                // DigestHash at digest_version_
  mutable int64_t digest_version_ = -1;
  std::string loaded_snapshot_;
  std::vector<std::string> rejected_snapshots_;
};

}  // namespace frontel::map
