#include "frontel/bus/request.h"

#include <algorithm>

namespace frontel {

bool WaitFor(Bus& bus, const std::function<bool()>& done, double timeout_s, const WaitHooks& hooks) {
  const Stopwatch clock;
  while (true) {
    if (hooks.interrupt) hooks.interrupt();
    if (done()) return true;
    const double left = timeout_s - clock.ElapsedSeconds();
    if (left <= 0) return false;
    bus.SpinOnce(std::min(left, 0.05));
  }
}

int RetryUntil(Bus& bus, const RetryPolicy& policy, const std::function<void(int attempt)>& send,
               const std::function<bool()>& done, const std::string& what, const WaitHooks& hooks) {
  int attempts = 0;
  while (!done() && attempts < policy.max_attempts) {
    ++attempts;
    send(attempts);
    const auto finished = [&] { return done() || (hooks.resend_now && hooks.resend_now()); };
    WaitFor(bus, finished, policy.timeout_s, hooks);
    if (!done()) {
      FRONTEL_LOG(Warn) << what << ": no complete answer after attempt " << attempts << " of "
                        << policy.max_attempts;
    }
  }
  return attempts;
}

}  // namespace frontel
