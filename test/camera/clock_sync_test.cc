// The device clock -> host clock estimator: a simulated camera clock with a
// known offset and drift, frames arriving after a random transport delay.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "frontel/camera/clock_sync.h"

namespace frontel::camera {
namespace {

constexpr uint32_t kSeed = 21;
constexpr double kTrueDriftPpm = 80.0;  // a cheap crystal
constexpr double kMinLatencyUs = 3000;  // USB + driver, fastest frame
constexpr double kMeanJitterUs = 4000;  // exponential extra delay

TEST(DeviceClock, UnwrapsA32BitCounterAt60MHz) {
  DeviceClock clock(32, 60e6);
  const uint64_t wrap = uint64_t{1} << 32;
  uint64_t ticks = wrap - 60'000'000;  // one second before the wrap
  EXPECT_EQ(clock.Microseconds(ticks), 0u);
  for (int i = 1; i <= 60; ++i) {  // 2 s at 30 Hz, across the wrap
    ticks = (ticks + 2'000'000) % wrap;
    EXPECT_EQ(clock.Microseconds(ticks), static_cast<uint64_t>(std::llround(i * 1e6 / 30))) << i;
  }
  EXPECT_THROW(DeviceClock(4, 1e6), std::invalid_argument);
  EXPECT_THROW(DeviceClock(32, 0), std::invalid_argument);
}

TEST(ClockSync, RecoversOffsetAndDriftDespiteJitter) {
  std::mt19937 rng(kSeed);
  std::exponential_distribution<double> jitter(1.0 / kMeanJitterUs);
  ClockSyncParams params;
  params.window = 300;
  ClockSync sync(params);
  const int64_t host_start = 1'750'000'000'000'000;  // µs since the epoch
  const uint64_t device_start = 123'456'789;
  double worst_late_us = 0;
  for (int i = 0; i < 900; ++i) {  // 30 s at 30 Hz
    const double device_s = i / 30.0;
    const auto exposure_host = static_cast<int64_t>(host_start + device_s * (1 + kTrueDriftPpm * 1e-6) * 1e6);
    const auto arrival = static_cast<int64_t>(exposure_host + kMinLatencyUs + jitter(rng));
    const int64_t mapped = sync.Map(device_start + static_cast<uint64_t>(device_s * 1e6), arrival);
    EXPECT_LE(mapped, arrival) << "a frame is never stamped after it arrived";
    if (i >= 150) {
      // Mapped = exposure + the smallest latency seen (it cannot be observed).
      const double error_us = static_cast<double>(mapped - exposure_host) - kMinLatencyUs;
      worst_late_us = std::max(worst_late_us, std::abs(error_us));
    }
  }
  // Measured: 171 µs and 10 ppm off (least squares through all frames: 1.5 ms, 26 ppm).
  EXPECT_LT(worst_late_us, 500.0) << "after 5 s the mapping is within 0.5 ms of exposure + minimal latency";
  EXPECT_NEAR(sync.drift_ppm(), kTrueDriftPpm, 20.0);
  EXPECT_EQ(sync.resets(), 0);
  EXPECT_EQ(sync.samples(), 300);
}

TEST(ClockSync, AJumpRestartsTheEstimateAndIsCounted) {
  ClockSync sync;
  const int64_t host = 1'000'000'000;
  for (int i = 0; i < 30; ++i) sync.Map(static_cast<uint64_t>(i) * 33'333, host + i * 33'333 + 2000);
  EXPECT_EQ(sync.resets(), 0);
  // The device restarted: its clock starts again from zero.
  const int64_t mapped = sync.Map(0, host + 30 * 33'333 + 2000);
  EXPECT_EQ(sync.resets(), 1);
  EXPECT_EQ(mapped, host + 30 * 33'333 + 2000);
  EXPECT_EQ(sync.samples(), 1);
  // The host clock stepped by a second (NTP): also a restart.
  sync.Map(33'333, host + 31 * 33'333 + 2000 + 1'000'000);
  EXPECT_EQ(sync.resets(), 2);
}

TEST(ClockSync, LatencyIsTakenOff) {
  ClockSyncParams params;
  params.latency_s = 0.020;
  ClockSync sync(params);
  EXPECT_EQ(sync.Map(5'000'000, 2'000'000'000), 2'000'000'000 - 20'000);
}

}  // namespace
}  // namespace frontel::camera
