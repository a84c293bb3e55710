#pragma once
// A small work-sharing loop: `threads` workers take chunks of [0, n) from an
// atomic counter, so uneven chunks (culled vs. full blocks) balance out. The
// workers beside the caller come from a persistent pool (WorkerPool): no
// thread is started per call, and the caller waits only for the helpers that
// took part, not for one the scheduler has not run yet (on a loaded machine
// a per-call join waited for a thread that arrived after the work was done).

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace frontel::tsdf::internal {

/// The process's helper threads, started on first use and added to as a
/// caller asks for more; one caller at a time. Never destroyed.
class WorkerPool {
 public:
  static WorkerPool& Instance();
  /// Runs body(0) on the calling thread while up to `helpers` pool threads
  /// run body(1), body(2), ... (each once, those that wake while the call is
  /// open); returns when body(0) and every body that started have returned.
  /// body must not throw. False (nothing run) while another caller holds the
  /// pool (or a body calls back in): run the work some other way.
  bool Run(int helpers, const std::function<void(int)>& body);

  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

 private:
  WorkerPool() = default;
  void Loop();

  std::atomic<bool> busy_{false};
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> threads_;
  const std::function<void(int)>* body_ = nullptr;  // the open call's
  uint64_t generation_ = 0;                         // counts calls
  int wanted_ = 0, joined_ = 0, running_ = 0;
  bool open_ = false;
};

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
  } else if (!WorkerPool::Instance().Run(threads - 1, std::function<void(int)>(std::ref(work)))) {
    // The pool is taken (another caller, or a nested loop): threads of our own.
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& thread : pool) thread.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace frontel::tsdf::internal
