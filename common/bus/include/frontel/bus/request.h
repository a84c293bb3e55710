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
#include "frontel/common/config_checks.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"

namespace frontel {

struct RetryPolicy {
  double timeout_s = 1.0;  ///< wait for a reply this long before sending again
  int max_attempts = 3;    ///< sends in all, the first included

  template <class V>
  void Visit(V& v) {
    v("timeout_s", timeout_s, "wait for a reply this long before retrying, s", config::Positive<double>());
    v("max_attempts", max_attempts, "sends in all, the first included", config::InRange<int>(1, 1000));
  }
};

/// A fresh request id: random, positive, unique across processes and restarts
/// for all practical purposes.
int64_t NewRequestId();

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
    while (!result.reply && result.attempts < policy.max_attempts) {
      ++result.attempts;
      bus.Publish(request_channel, request);
      bus.SpinUntil([&] { return result.reply.has_value(); }, policy.timeout_s);
      if (!result.reply) {
        FRONTEL_LOG(Warn) << request_channel << " request " << request.request_id << ": no reply on "
                          << reply_channel << " after attempt " << result.attempts << " of "
                          << policy.max_attempts;
      }
    }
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
