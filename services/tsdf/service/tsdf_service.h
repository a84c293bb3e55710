#pragma once
// frontel-tsdf on the bus (DESIGN.md §1-2): DEPTH_FRAME, POI_INIT, OBSERVE and
// SCORE_REQUEST (RCP/RCV) in; MAP_DELTA, COLLISION_MAP, TSDF_ACK,
// SCORE_RESULT and TSDF_STATUS out. Adapts TsdfFusion (no LCM in the library).
//
// TSDF_STATUS announces the volume's grid (common's VolumeGrid) and where the
// volume stands: at construction, after every move, and every
// status_period_s. An OBSERVE re-centring on a point that is not a centre of
// that grid is refused, naming the centre the grid would give.
//
// Single-threaded like the bus: handlers only queue depth frames (a bounded
// queue, the oldest dropped and counted) and Pump() fuses one frame at a time,
// so a slow fusion never builds an unbounded backlog. POI_INIT, OBSERVE and
// SCORE_REQUEST are idempotent per request id (ReplyCache). MAP_DELTAs are
// re-sent until MAP_STATUS lists their id (bounded).
//
// With params.checkpoint.dir set, the state (fusion, POIs, acks, delta ids,
// unconfirmed deltas) is restored from the newest good checkpoint at
// construction, and checkpointed after each POI_INIT / OBSERVE before its ack
// goes out (an ack is never sent for a state not on disk), at most every
// checkpoint.period_s while fusing between requests, and at a clean stop
// (tsdf_checkpoint.cc).

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/request.h"
#include "frontel/collision_map_t.hpp"
#include "frontel/common/system_config.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/map_delta_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/map_model/change_tracker.h"
#include "frontel/tsdf/checkpoint.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/tsdf_params.h"
#include "frontel/tsdf_status_t.hpp"

namespace frontel::tsdf {

class TsdfService {
 public:
  /// Throws std::invalid_argument for bad params.
  TsdfService(Bus& bus, const ChannelNames& channels, const TsdfParams& params, Heartbeat& heartbeat);
  ~TsdfService();
  TsdfService(const TsdfService&) = delete;
  TsdfService& operator=(const TsdfService&) = delete;

  /// Fuses the oldest waiting frame and finishes an OBSERVE that has its
  /// frames (or timed out). Returns true if it did any work.
  bool Pump();
  /// Drains the bus, pumps, until stop() returns true.
  void Run(const std::function<bool()>& stop);
  /// The clock an OBSERVE's timeout runs on (default MonotonicSeconds): the
  /// offline fusion of a log (log_fusion.h) passes the log's time, so a
  /// replayed OBSERVE times out where the live one did, however fast it runs.
  void set_clock(std::function<double()> now_s) { now_s_ = std::move(now_s); }

  const TsdfFusion& fusion() const { return fusion_; }
  int64_t frames_fused() const { return fused_; }
  int64_t frames_dropped() const { return dropped_stale_; }
  int64_t frames_idle_skipped() const { return idle_skipped_; }

  /// Frames of one cycle (from one OBSERVE's end to the next's), by whether
  /// the arm moved or rested when the frame was taken: does the tsdf keep up
  /// with the camera? Logged with every OBSERVE.
  struct FrameTally {
    int64_t received = 0;  ///< valid frames that arrived
    int64_t fused = 0;
    int64_t dropped = 0;  ///< stale: fusion was behind
    int64_t skipped = 0;  ///< at rest with no OBSERVE waiting (fuse_idle_frames off)
    double fuse_wall_s = 0;  ///< the fused frames' decode + integration (+ shift), wall
    double fuse_cpu_s = 0;   ///< the same, the process's CPU time (every thread)
    int64_t shifts = 0;      ///< volume shifts the fused frames set off (KinFu LS)
    double shift_wall_s = 0;  ///< their time (extraction included), part of fuse_wall_s
  };
  struct FrameCycle {
    FrameTally moving, at_rest;
  };
  /// The cycle that ended with the last OBSERVE (empty before the first).
  const FrameCycle& last_frame_cycle() const { return last_cycle_; }
  int64_t frames_bad() const { return bad_frames_; }
  size_t pending_frames() const { return frames_.size(); }
  bool observing() const { return !observes_.empty(); }
  /// Files applied from the checkpoint folder at start-up (0: started empty).
  int checkpoint_files_restored() const { return checkpoint_files_restored_; }
  int64_t checkpoints_written() const { return checkpoints_written_; }

 private:
  struct ActiveObserve {
    observe_t request;
    int32_t frames = 0;
    double started_s = 0;
  };
  struct Unconfirmed {
    int64_t delta_id;
    std::vector<map_delta_t> chunks;
    int resends = 0;
    double next_s = 0;
    std::vector<map::BlockKey> edited;  // blocks its edits touch: sent whole again if it is given up
    double published_s = 0;
    std::vector<double> chunk_sent_s;   // when each chunk last went (a NACKed chunk goes again after a while)
  };

  void OnDepthFrame(const depth_frame_t& frame);
  void OnPoiInit(const poi_init_t& request);
  void OnObserve(const observe_t& request);
  void OnScoreRequest(const score_request_t& request);
  void OnMapStatus(const map_status_t& status);
  void Fuse(const depth_frame_t& frame);
  void FinishObserve(bool timed_out);
  /// StoreAck, then SendAck.
  void Ack(const request_ack_t& ack, bool durable = false);
  /// Caches the ack (retries are answered from the cache); durable: then
  /// checkpoints, so the state it reports and the ack itself are on disk.
  void StoreAck(const request_ack_t& ack, bool durable);
  /// Publishes the ack.
  void SendAck(const request_ack_t& ack);
  // tsdf_checkpoint.cc
  void RestoreCheckpoint();
  void Checkpoint(const char* why, bool defer_full = false);
  std::vector<uint8_t> EncodeState() const;
  void DecodeState(const std::vector<uint8_t>& bytes);
  /// Encodes, publishes and keeps for re-sending; returns the delta id.
  int64_t PublishDelta(const std::vector<ElementDelta>& deltas);
  /// Encodes, publishes and keeps a delta for re-sending (edits of blocks
  /// waiting for repair made whole first).
  int64_t PublishMapDelta(map::MapDelta delta);
  /// The change tracker of the fusion's element map: what it holds counts
  /// as sent (start, restore).
  void ResetTracker();
  void Resend();
  /// The chunks MAP_STATUS says the map lacks of our deltas: only those again.
  void ResendMissingChunks(const map_status_t& status);
  /// The heartbeat's counters (read at every beat).
  void PutCounters(const Heartbeat::CounterSink& put) const;
  /// TSDF_STATUS now; with only_if_moved, only when the volume moved since the last one.
  void PublishStatus(bool only_if_moved);
  request_ack_t MakeAck(int64_t request_id, int8_t type) const;

  double Now() const;

  Bus& bus_;
  ChannelNames channels_;
  TsdfParams params_;
  int8_t layout_;
  Heartbeat& heartbeat_;
  TsdfFusion fusion_;
  std::vector<Poi> pois_;
  std::deque<depth_frame_t> frames_;
  std::deque<ActiveObserve> observes_;
  ReplyCache<request_ack_t> acks_;
  ReplyCache<score_result_t> scores_;
  std::deque<Unconfirmed> unconfirmed_;
  // The latest OBSERVE's COLLISION_MAP, sent again with the cached ack when
  // that OBSERVE is repeated (an executive that lost it, e.g. a respawned
  // one with no earlier map, asks again that way). Not checkpointed.
  std::optional<collision_map_t> last_collision_map_;
  std::unique_ptr<map::ChangeTracker> tracker_;  // delta_changes_only: reads fusion_'s element map
  std::set<map::BlockKey> needs_full_;           // sent whole with the next delta
  std::map<map::BlockKey, int64_t> repaired_in_; // the delta that last sent a block whole for a repair
  int64_t blocks_repaired_ = 0;
  double confirm_latency_s_ = 0;  // publication to MAP_STATUS of the last confirmed delta
  int64_t next_delta_id_;
  FrameTally& Tally(bool at_rest) { return at_rest ? cycle_.at_rest : cycle_.moving; }
  FrameCycle cycle_, last_cycle_;
  int64_t received_ = 0, fused_ = 0, dropped_stale_ = 0, idle_skipped_ = 0, bad_frames_ = 0, fuse_errors_ = 0;
  int64_t delta_chunks_nacked_ = 0;  // chunks re-sent because MAP_STATUS named them missing
  int64_t deltas_published_ = 0, deltas_resent_ = 0, deltas_confirmed_ = 0, deltas_abandoned_ = 0;
  int64_t acks_sent_ = 0, acks_repeated_ = 0, requests_rejected_ = 0, scores_answered_ = 0;
  int64_t collision_maps_repeated_ = 0;
  int64_t shifts_reported_ = 0;
  std::unique_ptr<TsdfCheckpointer> checkpointer_;
  bool changed_since_checkpoint_ = false;
  double last_checkpoint_s_ = 0;
  int checkpoint_files_restored_ = 0;
  int64_t checkpoints_written_ = 0, checkpoint_errors_ = 0, checkpoints_refused_ = 0;
  int64_t checkpoint_last_bytes_ = 0, checkpoint_last_ms_ = 0;
  std::vector<Bus::SubscriptionId> subscriptions_;
  Bus::TimerId resend_timer_;
  Bus::TimerId status_timer_;
  Eigen::Vector3i announced_origin_k_;
  std::function<double()> now_s_;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the fields above
};

}  // namespace frontel::tsdf
