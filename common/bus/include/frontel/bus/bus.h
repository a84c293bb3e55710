#pragma once
// The LCM bus as every frontel process uses it: typed publish/subscribe, a
// guard around every handler, timers, and counters for the heartbeat.
//
// Single-threaded by design: handlers and timers run inside SpinOnce on the
// calling thread, so a process needs no locks around its state. Publish may
// be called from handlers and timers.
//
// The guard: a message that fails to decode (truncated, wrong fingerprint,
// hostile sizes: checked against the bytes before anything is allocated, see
// Decode) is counted in msgs_bad and dropped; an exception from a
// handler is counted in handler_errors, logged, and the bus goes on. Nothing
// a peer sends can end the process.

#include <lcm/lcm.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "frontel/wire/wire_check.h"

namespace frontel {

/// What the guard has seen; the heartbeat reports it.
struct BusCounters {
  int64_t received = 0;        ///< messages handed to subscriptions
  int64_t published = 0;       ///< messages published
  int64_t bad = 0;             ///< messages that failed to decode
  int64_t dropped = 0;         ///< messages or payloads deliberately dropped
  int64_t handler_errors = 0;  ///< exceptions caught around handlers and timers
  std::string last_error;      ///< most recent problem, "" if none
};

struct MessageInfo {
  std::string channel;
  int64_t recv_utime = 0;  ///< when LCM received it, µs
  size_t size = 0;         ///< encoded bytes
};

class Bus {
 public:
  using RawHandler = std::function<void(const uint8_t* data, size_t size, const MessageInfo& info)>;
  using SubscriptionId = int64_t;
  using TimerId = int64_t;
  using FdWatchId = int64_t;

  /// Connects to `url`; "" means LCM_DEFAULT_URL from the environment, else
  /// LCM's default. Throws std::runtime_error if LCM cannot start.
  explicit Bus(const std::string& url);
  ~Bus();
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  const std::string& url() const { return url_; }

  /// Encodes and publishes; throws std::runtime_error if LCM refuses.
  template <class Msg>
  void Publish(const std::string& channel, const Msg& msg) {
    const int size = msg.getEncodedSize();
    std::vector<uint8_t> buffer(static_cast<size_t>(size));
    if (msg.encode(buffer.data(), 0, size) != size) {
      throw std::runtime_error(std::string("cannot encode ") + Msg::getTypeName() + " for " + channel);
    }
    PublishRaw(channel, buffer.data(), buffer.size());
  }
  void PublishRaw(const std::string& channel, const void* data, size_t size);

  /// Subscribes to a channel (an LCM regex) with a decoded-message handler.
  template <class Msg>
  SubscriptionId Subscribe(const std::string& channel,
                           std::function<void(const Msg&, const MessageInfo&)> handler) {
    return SubscribeRaw(channel, [this, handler = std::move(handler)](const uint8_t* data, size_t size,
                                                                      const MessageInfo& info) {
      Msg msg{};
      if (!Decode(data, size, info.channel, msg)) return;
      handler(msg, info);
    });
  }
  SubscriptionId SubscribeRaw(const std::string& channel, RawHandler handler);
  void Unsubscribe(SubscriptionId id);

  /// LCM keeps at most this many received messages per subscription waiting
  /// for a spin (its default: 30) and drops later ones without a word. A
  /// subscription that takes bursts of chunks (a map delta, a sync answer)
  /// raises it, so a busy loop loses none; `messages` in [1, 100000].
  /// Throws std::invalid_argument for another count or an unknown id.
  void SetQueueCapacity(SubscriptionId id, int messages);
  static constexpr int kLcmDefaultQueueCapacity = 30;
  /// For subscriptions to chunked payloads (MAP_DELTA, MAP_SYNC_REPLY): a
  /// whole 128 MB answer of 256 KB chunks may wait while the loop is busy.
  static constexpr int kChunkQueueCapacity = 512;

  /// Decodes `msg` from a whole LCM message; on failure counts it in `bad`
  /// with the reason and returns false. The bytes first pass Msg's generated
  /// pre-decode check (frontel/wire/wire_check.h): every count and string
  /// length is bounded by the bytes that remain, so a hostile count is
  /// refused before LCM's decoder resizes anything to it.
  template <class Msg>
  bool Decode(const uint8_t* data, size_t size, const std::string& channel, Msg& msg) {
    std::string why;
    if (!wire::CheckEncoded<Msg>(data, size, &why)) {
      CountBad(channel + ": " + std::to_string(size) + " bytes do not decode as " + Msg::getTypeName() + ": " +
               why);
      return false;
    }
    int used = -1;
    try {
      used = msg.decode(data, 0, static_cast<int>(size));
    } catch (const std::bad_alloc&) {
      used = -2;  // an array size far beyond the message: hostile or corrupt
    } catch (const std::length_error&) {
      used = -2;
    }
    if (used == static_cast<int>(size)) return true;
    CountBad(channel + ": " + std::to_string(size) + " bytes do not decode as " + Msg::getTypeName() +
             (used == -2 ? " (impossible array size)" : " (truncated, wrong type or trailing bytes)"));
    return false;
  }

  /// Calls `fn` every period_s (first after first_delay_s) from SpinOnce.
  TimerId AddTimer(double period_s, std::function<void()> fn, double first_delay_s = 0.0);
  void CancelTimer(TimerId id);

  /// Calls on_ready from SpinOnce whenever `fd` is readable or hung up, so a
  /// process can serve pipes and ptys on the same thread as the bus. The
  /// callback must read (or unwatch) the fd, or SpinOnce will not wait.
  FdWatchId WatchFd(int fd, std::function<void()> on_ready);
  void UnwatchFd(FdWatchId id);

  /// Waits up to timeout_s for one message (or a watched fd) and handles it
  /// and the messages already waiting behind it (up to 256), then runs the
  /// timers that are due: a timer sees every answer that has arrived.
  /// Returns true if a message was handled.
  bool SpinOnce(double timeout_s);
  /// Spins for duration_s.
  void SpinFor(double duration_s);
  /// Spins until done() or timeout_s; returns done().
  bool SpinUntil(const std::function<bool()>& done, double timeout_s);

  void CountBad(const std::string& why);
  void CountDropped(int64_t n, const std::string& why);
  void CountHandlerError(const std::string& why);
  const BusCounters& counters() const { return counters_; }

 private:
  struct Subscription;
  struct Timer {
    double period_s;
    double next_s;
    std::function<void()> fn;
  };
  static void Dispatch(const lcm_recv_buf_t* rbuf, const char* channel, void* user);
  void RunDueTimers();
  double SecondsToNextTimer() const;

  std::string url_;
  lcm_t* lcm_ = nullptr;
  BusCounters counters_;
  SubscriptionId next_subscription_id_ = 1;
  std::map<SubscriptionId, std::unique_ptr<Subscription>> subscriptions_;
  std::vector<std::unique_ptr<Subscription>>
      retired_;  // freed after dispatch, so a handler may unsubscribe itself
  TimerId next_timer_id_ = 1;
  std::map<TimerId, Timer> timers_;
  struct FdWatch {
    int fd;
    std::function<void()> on_ready;
  };
  FdWatchId next_fd_watch_id_ = 1;
  std::map<FdWatchId, FdWatch> fd_watches_;
  bool PollWithFds(double wait_s, int* status);
};

}  // namespace frontel
