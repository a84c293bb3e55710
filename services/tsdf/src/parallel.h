#pragma once
// A small work-sharing loop: `threads` workers take chunks of [0, n) from an
// atomic counter, so uneven chunks (culled vs. full blocks) balance out.

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace frontel::tsdf::internal {

/// Calls fn(begin, end, worker) over [0, n) in chunks of `chunk`; worker is
/// in [0, threads). Exceptions from fn are rethrown on the caller's thread.
template <class Fn>
void ParallelFor(int64_t n, int64_t chunk, int threads, Fn&& fn) {
  threads = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(threads, (n + chunk - 1) / chunk)));
  std::atomic<int64_t> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto work = [&](int worker) {
    try {
      for (;;) {
        const int64_t begin = next.fetch_add(chunk);
        if (begin >= n || failed.load(std::memory_order_relaxed)) return;
        fn(begin, std::min(n, begin + chunk), worker);
      }
    } catch (...) {
      if (!failed.exchange(true)) error = std::current_exception();
    }
  };
  if (threads == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& thread : pool) thread.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace frontel::tsdf::internal
