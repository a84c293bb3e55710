// ParallelFor over the persistent worker pool: every index once, worker ids
// within the count asked for, exceptions on the caller, and the fallback to
// threads of its own when the pool is taken (a nested loop, a second caller).

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include "parallel.h"

namespace frontel::tsdf::internal {
namespace {

// Runs ParallelFor(n, chunk, threads) and checks it visited [0, n) once, in
// chunks no longer than `chunk`, with worker ids in [0, threads).
void ExpectEveryIndexOnce(int64_t n, int64_t chunk, int threads) {
  std::vector<std::atomic<int>> seen(n);
  std::atomic<bool> bad_worker{false}, bad_chunk{false};
  ParallelFor(n, chunk, threads, [&](int64_t begin, int64_t end, int worker) {
    if (worker < 0 || worker >= threads) bad_worker = true;
    if (end - begin > chunk || end <= begin) bad_chunk = true;
    for (int64_t i = begin; i < end; ++i) ++seen[i];
  });
  for (int64_t i = 0; i < n; ++i) ASSERT_EQ(seen[i].load(), 1) << "index " << i << " of " << n;
  EXPECT_FALSE(bad_worker);
  EXPECT_FALSE(bad_chunk);
}

TEST(ParallelFor, EveryIndexOnceForAnyCountOfThreads) {
  for (const int threads : {1, 2, 3, 8})
    for (const int64_t n : {int64_t{0}, int64_t{1}, int64_t{7}, int64_t{1000}, int64_t{100003}})
      for (const int64_t chunk : {int64_t{1}, int64_t{4}, int64_t{4096}}) ExpectEveryIndexOnce(n, chunk, threads);
  // Many short calls in a row (one per frame, per z slab of a shift).
  for (int call = 0; call < 500; ++call) ExpectEveryIndexOnce(64, 4, 2);
}

TEST(ParallelFor, AnExceptionReachesTheCaller) {
  for (const int threads : {1, 3}) {
    EXPECT_THROW(ParallelFor(100, 1, threads,
                             [](int64_t begin, int64_t, int) {
                               if (begin == 57) throw std::runtime_error("chunk 57");
                             }),
                 std::runtime_error);
    ExpectEveryIndexOnce(1000, 3, threads);  // the pool still works after it
  }
}

TEST(ParallelFor, NestedAndConcurrentCallsRunWhileThePoolIsTaken) {
  // A loop inside a loop: the inner finds the pool taken and runs on threads
  // of its own; the result is the same.
  std::atomic<int64_t> sum{0};
  ParallelFor(8, 1, 2, [&](int64_t begin, int64_t end, int) {
    for (int64_t i = begin; i < end; ++i)
      ParallelFor(100, 7, 2, [&](int64_t b, int64_t e, int) {
        for (int64_t j = b; j < e; ++j) sum += i * 100 + j;
      });
  });
  int64_t expected = 0;
  for (int64_t i = 0; i < 8; ++i)
    for (int64_t j = 0; j < 100; ++j) expected += i * 100 + j;
  EXPECT_EQ(sum.load(), expected);
  // Two callers at once, each many times.
  std::atomic<bool> ok{true};
  auto caller = [&] {
    for (int call = 0; call < 200; ++call) {
      std::vector<std::atomic<int>> seen(257);
      ParallelFor(257, 5, 3, [&](int64_t b, int64_t e, int) {
        for (int64_t j = b; j < e; ++j) ++seen[j];
      });
      for (auto& s : seen)
        if (s.load() != 1) ok = false;
    }
  };
  std::thread other(caller);
  caller();
  other.join();
  EXPECT_TRUE(ok);
}

}  // namespace
}  // namespace frontel::tsdf::internal
