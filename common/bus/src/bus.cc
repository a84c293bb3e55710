#include "frontel/bus/bus.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include <poll.h>

#include "frontel/common/log.h"
#include "frontel/common/time.h"

namespace frontel {
namespace {

// Messages SpinOnce handles after the first one before it runs the timers.
constexpr int kMaxMessagesBeforeTimers = 256;

}  // namespace

struct Bus::Subscription {
  Bus* bus;
  lcm_subscription_t* handle;
  RawHandler handler;
};

Bus::Bus(const std::string& url) {
  if (url.empty()) {
    const char* env = std::getenv("LCM_DEFAULT_URL");
    url_ = env != nullptr ? env : "";
  } else {
    url_ = url;
  }
  lcm_ = lcm_create(url_.empty() ? nullptr : url_.c_str());
  if (lcm_ == nullptr) {
    throw std::runtime_error("cannot start LCM on '" + url_ +
                             "' (for udpm: is there a multicast route? see `frontel isolated`)");
  }
}

Bus::~Bus() {
  for (auto& [id, subscription] : subscriptions_) lcm_unsubscribe(lcm_, subscription->handle);
  lcm_destroy(lcm_);
}

void Bus::PublishRaw(const std::string& channel, const void* data, size_t size) {
  if (size > static_cast<size_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error("message for " + channel + " is too large for LCM");
  }
  if (lcm_publish(lcm_, channel.c_str(), data, static_cast<unsigned int>(size)) < 0) {
    throw std::runtime_error("LCM could not publish " + std::to_string(size) + " bytes on " + channel);
  }
  ++counters_.published;
}

Bus::SubscriptionId Bus::SubscribeRaw(const std::string& channel, RawHandler handler) {
  auto subscription = std::make_unique<Subscription>(Subscription{this, nullptr, std::move(handler)});
  subscription->handle = lcm_subscribe(lcm_, channel.c_str(), &Bus::Dispatch, subscription.get());
  if (subscription->handle == nullptr) throw std::runtime_error("cannot subscribe to " + channel);
  const SubscriptionId id = next_subscription_id_++;
  subscriptions_.emplace(id, std::move(subscription));
  return id;
}

void Bus::Unsubscribe(SubscriptionId id) {
  auto it = subscriptions_.find(id);
  if (it == subscriptions_.end()) return;
  lcm_unsubscribe(lcm_, it->second->handle);
  retired_.push_back(std::move(it->second));
  subscriptions_.erase(it);
}

void Bus::SetQueueCapacity(SubscriptionId id, int messages) {
  auto it = subscriptions_.find(id);
  if (it == subscriptions_.end()) {
    throw std::invalid_argument("SetQueueCapacity: no subscription " + std::to_string(id));
  }
  // 0 would mean "no limit" to LCM: a stalled loop could then hold any number.
  if (messages < 1 || messages > 100000) {
    throw std::invalid_argument("SetQueueCapacity: " + std::to_string(messages) +
                                " messages is outside [1, 100000]");
  }
  lcm_subscription_set_queue_capacity(it->second->handle, messages);
}

void Bus::Dispatch(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* subscription = static_cast<Subscription*>(user);
  Bus* bus = subscription->bus;
  ++bus->counters_.received;
  const MessageInfo info{channel, rbuf->recv_utime, rbuf->data_size};
  try {
    subscription->handler(static_cast<const uint8_t*>(rbuf->data), rbuf->data_size, info);
  } catch (const std::exception& e) {
    bus->CountHandlerError(std::string(channel) + ": handler failed: " + e.what());
  } catch (...) {
    bus->CountHandlerError(std::string(channel) + ": handler failed with a non-standard exception");
  }
}

Bus::TimerId Bus::AddTimer(double period_s, std::function<void()> fn, double first_delay_s) {
  if (!(period_s > 0) || !std::isfinite(period_s)) throw std::invalid_argument("timer period must be > 0");
  const TimerId id = next_timer_id_++;
  timers_.emplace(id, Timer{period_s, MonotonicSeconds() + std::max(0.0, first_delay_s), std::move(fn)});
  return id;
}

void Bus::CancelTimer(TimerId id) { timers_.erase(id); }

double Bus::SecondsToNextTimer() const {
  double next = std::numeric_limits<double>::infinity();
  for (const auto& [id, timer] : timers_) next = std::min(next, timer.next_s);
  return next - MonotonicSeconds();
}

void Bus::RunDueTimers() {
  const double now = MonotonicSeconds();
  std::vector<TimerId> due;
  for (const auto& [id, timer] : timers_) {
    if (timer.next_s <= now) due.push_back(id);
  }
  for (TimerId id : due) {
    auto it = timers_.find(id);
    if (it == timers_.end()) continue;  // cancelled by an earlier timer
    // Skip missed periods rather than firing a burst after a long handler.
    it->second.next_s +=
        it->second.period_s * std::max(1.0, std::ceil((now - it->second.next_s) / it->second.period_s));
    auto fn = it->second.fn;
    try {
      fn();
    } catch (const std::exception& e) {
      CountHandlerError(std::string("timer failed: ") + e.what());
    } catch (...) {
      CountHandlerError("timer failed with a non-standard exception");
    }
  }
}

Bus::FdWatchId Bus::WatchFd(int fd, std::function<void()> on_ready) {
  if (fd < 0) throw std::invalid_argument("cannot watch a negative file descriptor");
  const FdWatchId id = next_fd_watch_id_++;
  fd_watches_.emplace(id, FdWatch{fd, std::move(on_ready)});
  return id;
}

void Bus::UnwatchFd(FdWatchId id) { fd_watches_.erase(id); }

// poll() over LCM's descriptor and the watched ones; handles at most one LCM
// message and calls every ready fd's callback. Returns false when LCM has no
// descriptor to poll (then SpinOnce falls back to lcm_handle_timeout).
bool Bus::PollWithFds(double wait_s, int* status) {
  const int lcm_fd = lcm_get_fileno(lcm_);
  if (lcm_fd < 0) return false;
  std::vector<pollfd> fds{{lcm_fd, POLLIN, 0}};
  std::vector<FdWatchId> ids;
  for (const auto& [id, watch] : fd_watches_) {
    fds.push_back({watch.fd, POLLIN, 0});
    ids.push_back(id);
  }
  const int ready = poll(fds.data(), fds.size(), static_cast<int>(std::ceil(wait_s * 1000.0)));
  *status = 0;
  if (ready < 0) return true;  // EINTR (a signal): the caller's loop goes on
  if (fds[0].revents & POLLIN) *status = lcm_handle_timeout(lcm_, 0);
  for (size_t i = 1; i < fds.size(); ++i) {
    if ((fds[i].revents & (POLLIN | POLLHUP | POLLERR | POLLNVAL)) == 0) continue;
    auto it = fd_watches_.find(ids[i - 1]);
    if (it == fd_watches_.end()) continue;  // unwatched by an earlier callback
    auto fn = it->second.on_ready;
    try {
      fn();
    } catch (const std::exception& e) {
      CountHandlerError(std::string("fd watch failed: ") + e.what());
    } catch (...) {
      CountHandlerError("fd watch failed with a non-standard exception");
    }
  }
  return true;
}

bool Bus::SpinOnce(double timeout_s) {
  const double wait_s = std::clamp(std::min(timeout_s, SecondsToNextTimer()), 0.0, 3600.0);
  int status = 0;
  if (fd_watches_.empty() || !PollWithFds(wait_s, &status)) {
    status = lcm_handle_timeout(lcm_, static_cast<int>(std::ceil(wait_s * 1000.0)));
  }
  // Then what else already waits, before the timers: after a long handler a
  // due timer (a re-send) must not act before the answer in the queue (a
  // MAP_STATUS confirming the delta) is read. Bounded, so a flood cannot
  // starve the timers.
  for (int i = 0; status > 0 && i < kMaxMessagesBeforeTimers; ++i) {
    if (lcm_handle_timeout(lcm_, 0) <= 0) break;
  }
  retired_.clear();
  // A signal (SIGINT/SIGTERM asking the process to stop) interrupts the wait: not an error.
  if (status < 0 && errno != EINTR) CountHandlerError(std::string("lcm_handle_timeout failed: ") + std::strerror(errno));
  RunDueTimers();
  return status > 0;
}

void Bus::SpinFor(double duration_s) {
  const double end = MonotonicSeconds() + duration_s;
  for (double left = duration_s; left > 0; left = end - MonotonicSeconds()) SpinOnce(left);
}

bool Bus::SpinUntil(const std::function<bool()>& done, double timeout_s) {
  const double end = MonotonicSeconds() + timeout_s;
  while (!done()) {
    const double left = end - MonotonicSeconds();
    if (left <= 0) return done();
    SpinOnce(std::min(left, 0.05));
  }
  return true;
}

void Bus::CountBad(const std::string& why) {
  ++counters_.bad;
  counters_.last_error = why;
  FRONTEL_LOG(Warn) << "dropped bad message: " << why;
}

void Bus::CountDropped(int64_t n, const std::string& why) {
  counters_.dropped += n;
  counters_.last_error = why;
  FRONTEL_LOG(Warn) << "dropped " << n << ": " << why;
}

void Bus::CountHandlerError(const std::string& why) {
  ++counters_.handler_errors;
  counters_.last_error = why;
  FRONTEL_LOG(Error) << why;
}

}  // namespace frontel
