#include "frontel/bus/request.h"

#include <algorithm>
#include <cmath>

namespace frontel {
namespace {

constexpr double kReportEveryS = 10.0;

}  // namespace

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
    // One line per 10 s of waiting, and at the last attempt: with a short
    // re-send period a lost datagram is routine on a lossy bus, not news.
    const double waited_s = attempts * policy.timeout_s;
    const bool report = attempts == policy.max_attempts ||
                        std::floor(waited_s / kReportEveryS) > std::floor((waited_s - policy.timeout_s) / kReportEveryS);
    if (!done() && report) {
      FRONTEL_LOG(Warn) << what << ": no complete answer after attempt " << attempts << " of "
                        << policy.max_attempts << " (" << waited_s << " s)";
    }
  }
  return attempts;
}

}  // namespace frontel
