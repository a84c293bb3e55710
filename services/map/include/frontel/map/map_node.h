#pragma once
// MAP_* on the bus: MapServerNode adapts MapService (frontel-map's main uses
// it), SyncClientNode adapts SyncClient (the scorer and tools use it).

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <variant>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/system_config.h"
#include "frontel/map/map_service.h"
#include "frontel/map/sync_client.h"

namespace frontel::map {

class MapServerNode {
 public:
  /// Subscribes MAP_DELTA and MAP_SYNC_REQUEST; publishes MAP_STATUS every
  /// status period, after each applied batch of deltas (after its snapshot),
  /// and when a delta held in part goes quiet (the NACK of its missing
  /// chunks, checked by a timer: after the messages waiting were read), and a heartbeat.
  MapServerNode(Bus& bus, const SystemConfig& system, MapService& service, const std::string& process_name);
  ~MapServerNode();
  MapServerNode(const MapServerNode&) = delete;
  MapServerNode& operator=(const MapServerNode&) = delete;

  /// Snapshot and status after applied deltas; encodes and sends the queued
  /// answers' next chunks as fast as the pacing allows (each chunk encoded
  /// from the store when its turn comes, the digest after an answer's last
  /// chunk). Call after every SpinOnce.
  void Pump();
  /// Spins and pumps until stop() returns true.
  void Run(const std::function<bool()>& stop);
  bool sending() const { return !queue_.empty(); }
  const std::string& server_id() const { return heartbeat_.instance(); }
  Heartbeat& heartbeat() { return heartbeat_; }

 private:
  // One answer being sent: its plan, the next reply chunk to encode, then its digest.
  struct Answer {
    SyncPlan plan;
    size_t next_chunk = 0;
    bool digest_made = false;
    std::deque<map_digest_t> digest;  // made when the last reply chunk went out
    int64_t unsent_planned = 0;       // what of plan.planned_bytes queued_bytes_ still counts
  };
  void OnSyncRequest(const map_sync_request_t& request);
  void PublishStatus();
  /// The heartbeat's counters (read at every beat; the digest is hashed once per version).
  void PutCounters(const Heartbeat::CounterSink& put);
  /// DEGRADED while snapshots fail, READY otherwise.
  void UpdateState();

  Bus& bus_;
  ChannelNames channels_;
  MapService& service_;
  Heartbeat heartbeat_;
  std::deque<Answer> queue_;
  int64_t queued_bytes_ = 0;  // planned bytes of the queued answers not sent yet
  int64_t blocks_left_out_ = 0;  // blocks that grew past their chunk's room between plan and encoding
  double tokens_ = 0;
  double last_refill_s_ = 0;
  bool applied_since_status_ = false;
  std::vector<Bus::SubscriptionId> subscriptions_;
  Bus::TimerId status_timer_;
  Bus::TimerId expire_timer_;
  Bus::TimerId nack_timer_;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the fields above
};

class SyncClientNode {
 public:
  /// Subscribes MAP_SYNC_REPLY, MAP_DIGEST, MAP_DELTA and MAP_STATUS; a
  /// MAP_STATUS applies the deltas heard (SyncClient::OnStatus) and starts a
  /// sync round only when they do not reach its version and digest.
  SyncClientNode(Bus& bus, const ChannelNames& channels, SyncClientParams params, std::string client_id);
  ~SyncClientNode();
  SyncClientNode(const SyncClientNode&) = delete;
  SyncClientNode& operator=(const SyncClientNode&) = delete;

  /// Starts a round now (if none is running).
  void RequestUpdate();
  /// Spins the bus until the replica holds a version >= min_version exactly;
  /// false on timeout.
  bool SyncUntil(int64_t min_version, double timeout_s);
  SyncClient& client() { return client_; }
  /// The latest MAP_STATUS version seen (-1 if none).
  int64_t server_version() const { return server_version_; }

 private:
  void Send(const std::optional<map_sync_request_t>& request);

  Bus& bus_;
  ChannelNames channels_;
  SyncClient client_;
  int64_t server_version_ = -1;
  std::vector<Bus::SubscriptionId> subscriptions_;
  Bus::TimerId poll_timer_;
};

}  // namespace frontel::map
