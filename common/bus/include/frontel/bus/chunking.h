#pragma once
// Large payloads over LCM: an encoded message split into chunk_t pieces under
// the chunk limit, and reassembled on the other side. The splitter and the
// reassembler are plain code (no bus); ChunkedPublisher / ChunkedSubscriber
// put them on the bus.
//
// The reassembler trusts nothing: inconsistent chunks are rejected, duplicates
// ignored, incomplete payloads dropped after a timeout or when the memory
// they hold passes a cap, and a payload already delivered is not delivered
// again when a late duplicate arrives.

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/chunk_t.hpp"
#include "frontel/common/time.h"

namespace frontel {

/// Splits `payload` into pieces of at most chunk_size bytes (at least one
/// piece, also for an empty payload).
std::vector<chunk_t> SplitPayload(const std::vector<uint8_t>& payload, int64_t type_fingerprint,
                                  const std::string& sender, int64_t payload_id, int chunk_size,
                                  int64_t utime);

struct ReassemblerLimits {
  double timeout_s = 5.0;                          ///< incomplete payloads older than this are dropped
  int64_t max_payload_bytes = 256 << 20;           ///< a chunk announcing more is rejected
  int64_t max_pending_bytes = int64_t{512} << 20;  ///< memory for incomplete payloads, oldest dropped first
};

class Reassembler {
 public:
  struct Payload {
    std::string sender;
    int64_t payload_id = 0;
    int64_t type_fingerprint = 0;
    std::vector<uint8_t> bytes;
  };

  explicit Reassembler(ReassemblerLimits limits = {}) : limits_(limits) {}

  /// Adds one chunk at monotonic time now_s; returns the payload when this
  /// chunk completes it. Throws std::invalid_argument for a chunk that
  /// contradicts itself or earlier chunks of its payload (the caller counts
  /// it as bad).
  std::optional<Payload> Add(const chunk_t& chunk, double now_s);

  /// Drops payloads incomplete for longer than the timeout; returns how many.
  int64_t Expire(double now_s);

  size_t pending_payloads() const { return pending_.size(); }
  /// The claimed sizes of the incomplete payloads (what the memory cap
  /// counts); what is held is only the chunks' own bytes.
  int64_t pending_bytes() const { return pending_bytes_; }
  /// Incomplete payloads dropped so far (timeout or memory cap).
  int64_t dropped() const { return dropped_; }

 private:
  using Key = std::pair<std::string, int64_t>;
  /// An incomplete payload: the chunks as they came (by index), so a
  /// payload's claimed size is never allocated before its bytes arrive.
  struct Pending {
    int64_t type_fingerprint;
    int32_t num_chunks;
    int64_t payload_size;
    std::map<int32_t, chunk_t> chunks;
    double first_seen_s;
  };
  /// The payload of complete chunks, which must tile [0, payload_size).
  static std::vector<uint8_t> Assemble(const Pending& p);
  void Forget(std::map<Key, Pending>::iterator it);
  void RememberDelivered(const Key& key);

  ReassemblerLimits limits_;
  std::map<Key, Pending> pending_;
  int64_t pending_bytes_ = 0;
  int64_t dropped_ = 0;
  std::set<Key> delivered_;
  std::deque<Key> delivered_order_;
};

/// Publishes messages of any LCM type as chunk_t pieces on one channel.
class ChunkedPublisher {
 public:
  ChunkedPublisher(Bus& bus, std::string sender, int chunk_size)
      : bus_(bus), sender_(std::move(sender)), chunk_size_(chunk_size) {}

  /// Returns the number of chunks sent.
  template <class Msg>
  int Publish(const std::string& channel, const Msg& msg) {
    std::vector<uint8_t> payload(static_cast<size_t>(msg.getEncodedSize()));
    msg.encode(payload.data(), 0, static_cast<int>(payload.size()));
    const auto chunks =
        SplitPayload(payload, Msg::getHash(), sender_, next_payload_id_++, chunk_size_, NowUtime());
    for (const auto& chunk : chunks) bus_.Publish(channel, chunk);
    return static_cast<int>(chunks.size());
  }

 private:
  Bus& bus_;
  std::string sender_;
  int chunk_size_;
  int64_t next_payload_id_ = 1;
};

/// Reassembles chunk_t pieces on a channel and hands whole messages of type
/// Msg to the handler. Bad chunks count as bad messages on the bus; dropped
/// incomplete payloads as dropped.
template <class Msg>
class ChunkedSubscriber {
 public:
  using Handler = std::function<void(const Msg&, const std::string& sender)>;

  ChunkedSubscriber(Bus& bus, const std::string& channel, ReassemblerLimits limits, Handler handler)
      : bus_(bus), channel_(channel), reassembler_(limits), handler_(std::move(handler)) {
    subscription_ = bus_.Subscribe<chunk_t>(
        channel, [this](const chunk_t& chunk, const MessageInfo&) { OnChunk(chunk); });
    timer_ = bus_.AddTimer(std::max(0.1, limits.timeout_s / 4), [this] { Expire(); });
  }
  ~ChunkedSubscriber() {
    bus_.Unsubscribe(subscription_);
    bus_.CancelTimer(timer_);
  }
  ChunkedSubscriber(const ChunkedSubscriber&) = delete;
  ChunkedSubscriber& operator=(const ChunkedSubscriber&) = delete;

  const Reassembler& reassembler() const { return reassembler_; }

 private:
  void OnChunk(const chunk_t& chunk) {
    std::optional<Reassembler::Payload> payload;
    const int64_t dropped_before = reassembler_.dropped();
    try {
      payload = reassembler_.Add(chunk, MonotonicSeconds());
    } catch (const std::invalid_argument& e) {
      bus_.CountBad(channel_ + ": " + e.what());
      return;
    }
    if (reassembler_.dropped() > dropped_before) {
      bus_.CountDropped(reassembler_.dropped() - dropped_before,
                        channel_ + ": incomplete payloads over the memory cap");
    }
    if (!payload) return;
    if (payload->type_fingerprint != Msg::getHash()) {
      bus_.CountBad(channel_ + ": chunked payload from " + payload->sender + " is not a " +
                    Msg::getTypeName());
      return;
    }
    Msg msg{};
    if (!bus_.Decode(payload->bytes.data(), payload->bytes.size(), channel_, msg)) return;
    handler_(msg, payload->sender);
  }

  void Expire() {
    const int64_t n = reassembler_.Expire(MonotonicSeconds());
    if (n > 0) bus_.CountDropped(n, channel_ + ": chunked payloads incomplete after the timeout");
  }

  Bus& bus_;
  std::string channel_;
  Reassembler reassembler_;
  Handler handler_;
  Bus::SubscriptionId subscription_;
  Bus::TimerId timer_;
};

}  // namespace frontel
