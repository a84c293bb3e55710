#pragma once
// Request ids and the retry policy of frontel's request/reply protocols
// (DESIGN §4): every request carries a fresh id, a caller retries with the
// same id, a responder answers a repeated id from its cache. No transport
// here: frontel/bus/request.h carries them over the bus, and algorithm
// libraries (the NBV loop) keep ids in their saved progress.

#include <cstdint>

#include "frontel/common/config_checks.h"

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

}  // namespace frontel
