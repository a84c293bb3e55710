#pragma once
// The device clock mapped to the host clock. A camera stamps each frame with
// its own counter (a Kinect: 32 bits at 60 MHz, wrapping every 71.6 s; an
// OpenNI2 stream: µs since the stream started), while the sensor poses
// frames against joint states on the host clock. From the frames' arrival
// times alone, the estimator fits
//   host = device * (1 + drift) + offset
// over a sliding window from the lower envelope of (arrival - device): drift
// is the slope between the fastest frame of each half of the window, offset
// the smallest residual in the window (the frame that travelled fastest), so
// a mapped time is never later than its own arrival and transport jitter
// (milliseconds, one-sided) does not leak into it. A
// jump of more than max_jump_s between prediction and arrival (device reset,
// replay restarted) starts the estimate afresh and is counted.

#include <cstdint>
#include <deque>

#include "frontel/common/config.h"

namespace frontel::camera {

/// Unwraps a device counter of `bits` bits ticking at ticks_per_s into µs.
/// Steps between calls must stay under half the wrap period.
class DeviceClock {
 public:
  DeviceClock(int bits, double ticks_per_s);
  uint64_t Microseconds(uint64_t ticks);
  void Reset() { started_ = false; }

 private:
  int bits_;
  double ticks_per_s_;
  bool started_ = false;
  uint64_t last_ = 0;
  uint64_t unwrapped_ = 0;  ///< ticks since the first sample
};

struct ClockSyncParams {
  int window = 300;               ///< frames in the fit (10 s at 30 Hz)
  double min_drift_span_s = 2.0;  ///< device time the window must span before drift is estimated
  double max_jump_s = 0.5;        ///< a larger disagreement restarts the estimate
  double max_drift_ppm = 1000.0;  ///< drift estimates beyond this are clamped (a broken clock, not drift)
  double latency_s = 0.0;         ///< fixed exposure-to-arrival latency taken off every mapped time

  template <class V>
  void Visit(V& v) {
    v("window", window, "frames in the offset/drift fit", config::InRange<int>(2, 100000));
    v("min_drift_span_s", min_drift_span_s, "device time spanned before drift is estimated, s",
      config::Positive<double>());
    v("max_jump_s", max_jump_s, "prediction error that restarts the estimate, s", config::Positive<double>());
    v("max_drift_ppm", max_drift_ppm, "drift estimates are clamped to +- this, ppm",
      config::Positive<double>());
    v("latency_s", latency_s, "fixed latency from exposure to arrival, subtracted, s",
      config::InRange<double>(0.0, 1.0));
  }
};

class ClockSync {
 public:
  explicit ClockSync(const ClockSyncParams& params = {}) : params_(params) {}

  /// Adds a frame and returns the host time (µs) of its exposure.
  int64_t Map(uint64_t device_us, int64_t arrival_utime);

  /// offset in µs: host = device * (1 + drift) + offset, with device and host
  /// relative to the first frame of the current estimate.
  double offset_us() const { return offset_us_; }
  double drift_ppm() const { return drift_ * 1e6; }
  /// Restarts after a jump (the first frame does not count).
  int64_t resets() const { return resets_; }
  int64_t samples() const { return static_cast<int64_t>(window_.size()); }

 private:
  struct Sample {
    double device_s;   ///< since device0_
    double arrival_s;  ///< since host0_
  };
  void Refit();
  double Predict(double device_s) const { return device_s * (1 + drift_) + offset_s_; }

  ClockSyncParams params_;
  std::deque<Sample> window_;
  bool started_ = false;
  uint64_t device0_ = 0;
  int64_t host0_ = 0;
  double drift_ = 0.0;
  double offset_s_ = 0.0;
  double offset_us_ = 0.0;
  int64_t resets_ = 0;
};

}  // namespace frontel::camera
