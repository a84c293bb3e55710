#include "frontel/map/map_node.h"

#include <algorithm>

#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"

namespace frontel::map {

MapServerNode::MapServerNode(Bus& bus, const SystemConfig& system, MapService& service, const std::string& process_name)
    : bus_(bus),
      channels_(system.channels),
      service_(service),
      heartbeat_(bus, system.channels.heartbeat, process_name, system.bus.heartbeat_period_s) {
  subscriptions_.push_back(bus_.Subscribe<map_delta_t>(channels_.map_delta, [this](const map_delta_t& m, const MessageInfo&) {
    std::string error;
    const auto result = service_.OnDeltaChunk(m, MonotonicSeconds(), &error);
    // A re-sent delta is answered too: the producer re-sends because it missed the status.
    if (result == MapService::DeltaResult::kApplied ||
        (result == MapService::DeltaResult::kDuplicate && m.chunk_index == 0)) {
      applied_since_status_ = true;
    }
    if (result == MapService::DeltaResult::kRejected) bus_.CountBad(channels_.map_delta + ": " + error);
  }));
  bus_.SetQueueCapacity(subscriptions_.back(), Bus::kChunkQueueCapacity);
  subscriptions_.push_back(bus_.Subscribe<map_sync_request_t>(
      channels_.map_sync_request, [this](const map_sync_request_t& m, const MessageInfo&) { OnSyncRequest(m); }));
  // A delta applied in this spin is announced by Pump, after its snapshot, with the same lists.
  status_timer_ = bus_.AddTimer(service_.params().status_period_s, [this] {
    if (!applied_since_status_) PublishStatus();
  });
  expire_timer_ = bus_.AddTimer(std::max(0.1, service_.params().delta_timeout_s / 4),
                                [this] { service_.Expire(MonotonicSeconds()); });
  // Timers run after the messages already waiting: a chunk still in the socket buffer is not NACKed.
  nack_timer_ = bus_.AddTimer(std::min(0.05, service_.params().nack_quiet_s / 2), [this] {
    if (service_.TakeNackDue(MonotonicSeconds()) && !applied_since_status_) PublishStatus();
  });
  last_refill_s_ = MonotonicSeconds();
  tokens_ = service_.params().send_burst_bytes;
  counters_registration_ = heartbeat_.AddCounters([this](const Heartbeat::CounterSink& put) { PutCounters(put); });
  heartbeat_.SetState(heartbeat_t::STATE_READY);
}

MapServerNode::~MapServerNode() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  bus_.CancelTimer(status_timer_);
  bus_.CancelTimer(expire_timer_);
  bus_.CancelTimer(nack_timer_);
}

void MapServerNode::OnSyncRequest(const map_sync_request_t& request) {
  // A client that re-sends while its answer is still queued gets it once.
  for (const Answer& a : queue_) {
    if (a.plan.request_id == request.request_id) return;
  }
  if (queued_bytes_ > service_.params().max_queued_bytes) {
    bus_.CountDropped(1, channels_.map_sync_request + ": reply queue full, request " +
                             std::to_string(request.request_id) + " left for its retry");
    return;
  }
  Answer answer;
  try {
    answer.plan = service_.PlanSyncRequest(request);
  } catch (const std::invalid_argument& e) {
    bus_.CountBad(channels_.map_sync_request + ": " + e.what());
    return;
  }
  answer.unsent_planned = answer.plan.planned_bytes;
  queued_bytes_ += answer.unsent_planned;
  queue_.push_back(std::move(answer));
}

void MapServerNode::Pump() {
  if (applied_since_status_) {
    // The status announces delta ids only once they are on disk (the delta log or a snapshot).
    service_.Persist();
    PublishStatus();
    applied_since_status_ = false;
  }
  const MapParams& p = service_.params();
  // Encoding time counts against the pace at the next refill; at most a burst per call, so deltas
  // and requests keep being read while a large answer goes out.
  const double now = MonotonicSeconds();
  tokens_ = std::min<double>(p.send_burst_bytes, tokens_ + (now - last_refill_s_) * p.send_rate_mb_s * 1e6);
  last_refill_s_ = now;
  while (!queue_.empty() && tokens_ > 0) {
    Answer& a = queue_.front();
    int64_t size = 0;
    // Encoded only now, from the store as it is: the pace, not the whole answer, sets when it goes.
    if (a.next_chunk < a.plan.num_chunks()) {
      const map_sync_reply_t reply =
          EncodeReplyChunk(service_.store(), a.plan, a.next_chunk++, NowUtime(), &blocks_left_out_);
      bus_.Publish(channels_.map_sync_reply, reply);
      size = reply.getEncodedSize();
    } else {
      if (!a.digest_made) {
        // After the last reply chunk: at least as new as every block the answer sent.
        for (auto& d : MakeDigest(service_.store(), a.plan.request_id, a.plan.client_id, a.plan.max_message_bytes,
                                  NowUtime())) {
          a.digest.push_back(std::move(d));
        }
        a.digest_made = true;
      }
      map_digest_t& digest = a.digest.front();
      digest.utime = NowUtime();
      bus_.Publish(channels_.map_digest, digest);
      size = digest.getEncodedSize();
      a.digest.pop_front();
    }
    tokens_ -= static_cast<double>(size);
    const int64_t counted = std::min(size, a.unsent_planned);
    a.unsent_planned -= counted;
    queued_bytes_ -= counted;
    if (a.digest_made && a.digest.empty()) {
      queued_bytes_ -= a.unsent_planned;
      queue_.pop_front();
    }
  }
}

void MapServerNode::Run(const std::function<bool()>& stop) {
  while (!stop()) {
    bus_.SpinOnce(queue_.empty() && !applied_since_status_ ? 0.05 : 0.001);
    Pump();
  }
}

void MapServerNode::PutCounters(const Heartbeat::CounterSink& put) {
  const auto& c = service_.counters();
  put("map_version", service_.store().version());
  put("map_digest", DigestCounter(service_.digest_hash()));
  put("deltas_applied", c.deltas_applied);
  put("deltas_duplicate", c.deltas_duplicate);
  put("deltas_rejected", c.deltas_rejected);
  put("deltas_expired", c.deltas_expired);
  put("edits_stale", c.edits_stale);
  put("nacks", c.nacks);
  put("sync_requests", c.sync_requests);
  put("snapshots_written", c.snapshots_written);
  put("snapshot_errors", c.snapshot_errors);
  put("snapshots_rejected", c.snapshots_rejected);
  put("log_syncs", c.log_syncs);
  put("deltas_replayed", c.deltas_replayed);
  put("log_problems", c.log_problems);
  put("reply_queue_bytes", queued_bytes_);
  put("sync_blocks_left_out", blocks_left_out_);
}

void MapServerNode::UpdateState() {
  const auto& c = service_.counters();
  heartbeat_.SetState(c.snapshot_errors > 0 || c.snapshots_rejected > 0 || c.log_problems > 0
                          ? heartbeat_t::STATE_DEGRADED
                          : heartbeat_t::STATE_READY);
}

void MapServerNode::PublishStatus() {
  UpdateState();
  bus_.Publish(channels_.map_status, service_.MakeStatus(heartbeat_.instance(), NowUtime()));
}

SyncClientNode::SyncClientNode(Bus& bus, const ChannelNames& channels, SyncClientParams params, std::string client_id)
    : bus_(bus), channels_(channels), client_(std::move(client_id), params) {
  subscriptions_.push_back(bus_.Subscribe<map_sync_reply_t>(
      channels_.map_sync_reply,
      [this](const map_sync_reply_t& m, const MessageInfo&) { client_.OnReply(m, MonotonicSeconds()); }));
  bus_.SetQueueCapacity(subscriptions_.back(), Bus::kChunkQueueCapacity);
  subscriptions_.push_back(bus_.Subscribe<map_digest_t>(
      channels_.map_digest,
      [this](const map_digest_t& m, const MessageInfo&) { Send(client_.OnDigest(m, MonotonicSeconds())); }));
  subscriptions_.push_back(bus_.Subscribe<map_delta_t>(
      channels_.map_delta,
      [this](const map_delta_t& m, const MessageInfo&) { client_.OnDeltaChunk(m, MonotonicSeconds()); }));
  bus_.SetQueueCapacity(subscriptions_.back(), Bus::kChunkQueueCapacity);
  subscriptions_.push_back(bus_.Subscribe<map_status_t>(channels_.map_status, [this](const map_status_t& m, const MessageInfo&) {
    server_version_ = m.map_version;
    Send(client_.OnStatus(m, MonotonicSeconds()));
  }));
  poll_timer_ = bus_.AddTimer(0.05, [this] { Send(client_.Poll(MonotonicSeconds())); });
}

SyncClientNode::~SyncClientNode() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  bus_.CancelTimer(poll_timer_);
}

void SyncClientNode::Send(const std::optional<map_sync_request_t>& request) {
  if (request) bus_.Publish(channels_.map_sync_request, *request);
}

void SyncClientNode::RequestUpdate() { Send(client_.RequestUpdate(MonotonicSeconds())); }

bool SyncClientNode::SyncUntil(int64_t min_version, double timeout_s) {
  RequestUpdate();
  double last_round_s = MonotonicSeconds();
  return bus_.SpinUntil(
      [&] {
        if (client_.synced_version() >= min_version && !client_.syncing()) return true;
        // Synced, but to an older version: go again, at a modest rate (MAP_STATUS also triggers rounds).
        if (!client_.syncing() && MonotonicSeconds() - last_round_s > 0.1) {
          last_round_s = MonotonicSeconds();
          RequestUpdate();
        }
        return false;
      },
      timeout_s);
}

}  // namespace frontel::map
