#pragma once
// Request/reply over the lossy bus: every request carries an id, every reply
// names it; the caller retries the same request (same id) after a timeout,
// and the responder answers a repeated id from its ReplyCache instead of
// doing the work twice.

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <utility>

#include "frontel/bus/bus.h"
#include "frontel/common/log.h"
#include "frontel/common/request_id.h"
#include "frontel/common/time.h"

namespace frontel {

/// How a wait on the bus may end early.
struct WaitHooks {
  /// Runs between spins; throws to end the wait (e.g. an abort of the task).
  std::function<void()> interrupt;
  /// RetryUntil: when true, send again now instead of waiting out the timeout
  /// (e.g. a reply that says "not yet": the work is worth asking again for).
  std::function<bool()> resend_now;
};

/// Spins the bus until done() or timeout_s, running hooks.interrupt between
/// spins (at most 50 ms apart). Returns done().
bool WaitFor(Bus& bus, const std::function<bool()>& done, double timeout_s, const WaitHooks& hooks = {});

/// The one retry loop of frontel's request/reply over the lossy bus: calls
/// send(attempt) (1-based) and waits until done(), sending again after each
/// policy.timeout_s (or at once when hooks.resend_now() holds), at most
/// policy.max_attempts sends. `what` names the request in the warning of a
/// missed attempt. Returns the sends made; done() tells the outcome.
int RetryUntil(Bus& bus, const RetryPolicy& policy, const std::function<void(int attempt)>& send,
               const std::function<bool()>& done, const std::string& what, const WaitHooks& hooks = {});

template <class Reply>
struct CallResult {
  std::optional<Reply> reply;  ///< empty if every attempt timed out
  int attempts = 0;            ///< sends made
};

/// Publishes `request` on request_channel and spins the bus until a reply on
/// reply_channel names its request_id (and passes `accept`, if given),
/// resending after each timeout. Other handlers on the bus keep running.
template <class Reply, class Request>
CallResult<Reply> Call(Bus& bus, const std::string& request_channel, const Request& request,
                       const std::string& reply_channel, const RetryPolicy& policy,
                       std::function<bool(const Reply&)> accept = nullptr) {
  CallResult<Reply> result;
  const auto subscription = bus.Subscribe<Reply>(reply_channel, [&](const Reply& reply, const MessageInfo&) {
    if (!result.reply && reply.request_id == request.request_id && (!accept || accept(reply))) {
      result.reply = reply;
    }
  });
  try {
    result.attempts = RetryUntil(
        bus, policy, [&](int) { bus.Publish(request_channel, request); }, [&] { return result.reply.has_value(); },
        request_channel + " request " + std::to_string(request.request_id) + " (reply on " + reply_channel + ")");
  } catch (...) {
    bus.Unsubscribe(subscription);
    throw;
  }
  bus.Unsubscribe(subscription);
  return result;
}

/// The replies a responder sent most recently, by request id, so a retried
/// request is answered again without being carried out twice.
template <class Reply>
class ReplyCache {
 public:
  explicit ReplyCache(size_t capacity = 256) : capacity_(capacity) {}

  const Reply* Find(int64_t request_id) const {
    for (const auto& [id, reply] : entries_) {
      if (id == request_id) return &reply;
    }
    return nullptr;
  }

  void Store(int64_t request_id, Reply reply) {
    entries_.emplace_back(request_id, std::move(reply));
    while (entries_.size() > capacity_) entries_.pop_front();
  }

  size_t size() const { return entries_.size(); }
  /// Oldest first (what a checkpoint saves and Store()s back in order).
  const std::deque<std::pair<int64_t, Reply>>& entries() const { return entries_; }

 private:
  size_t capacity_;
  std::deque<std::pair<int64_t, Reply>> entries_;
};

}  // namespace frontel
