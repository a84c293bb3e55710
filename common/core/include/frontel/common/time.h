#pragma once
// Clocks: utime (µs since the Unix epoch, the stamp of every message) and a
// monotonic stopwatch for timeouts and phase timings.

#include <chrono>
#include <cstdint>

namespace frontel {

/// Wall-clock time in µs since the Unix epoch (message stamps).
int64_t NowUtime();

/// Monotonic seconds since an arbitrary origin (timeouts, periods).
double MonotonicSeconds();

/// CPU time of the whole process (every thread) in seconds: what a phase
/// cost, less stretched than wall time on a shared machine.
double ProcessCpuSeconds();

/// Measures elapsed monotonic time.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void Restart() { start_ = std::chrono::steady_clock::now(); }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace frontel
