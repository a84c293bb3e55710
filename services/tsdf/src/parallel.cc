#include "parallel.h"

namespace frontel::tsdf::internal {

WorkerPool& WorkerPool::Instance() {
  // Never destroyed: its threads sleep until the process ends (no join at
  // exit, none in a forked child, which has none of them; a loop run from
  // another static's destructor still works).
  static WorkerPool* const pool = new WorkerPool();
  return *pool;
}

bool WorkerPool::Run(int helpers, const std::function<void(int)>& body) {
  if (busy_.exchange(true, std::memory_order_acquire)) return false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    while (static_cast<int>(threads_.size()) < helpers) threads_.emplace_back([this] { Loop(); });
    body_ = &body;
    wanted_ = helpers;
    joined_ = 0;
    open_ = true;
    ++generation_;
  }
  wake_.notify_all();
  body(0);
  {
    // Closed: a helper that wakes from now on finds nothing to join; wait
    // only for those that joined.
    std::unique_lock<std::mutex> lock(mutex_);
    open_ = false;
    done_.wait(lock, [this] { return running_ == 0; });
    body_ = nullptr;
  }
  busy_.store(false, std::memory_order_release);
  return true;
}

void WorkerPool::Loop() {
  uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return open_ && generation_ != seen && joined_ < wanted_; });
    seen = generation_;
    const int worker = ++joined_;
    ++running_;
    const std::function<void(int)>* body = body_;
    lock.unlock();
    (*body)(worker);
    lock.lock();
    if (--running_ == 0) done_.notify_all();
  }
}

}  // namespace frontel::tsdf::internal
