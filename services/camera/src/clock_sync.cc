#include "frontel/camera/clock_sync.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace frontel::camera {

DeviceClock::DeviceClock(int bits, double ticks_per_s) : bits_(bits), ticks_per_s_(ticks_per_s) {
  if (bits < 8 || bits > 64)
    throw std::invalid_argument("device clock bits " + std::to_string(bits) + " not in 8..64");
  if (!(std::isfinite(ticks_per_s) && ticks_per_s > 0))
    throw std::invalid_argument("device clock rate must be > 0");
}

uint64_t DeviceClock::Microseconds(uint64_t ticks) {
  const uint64_t mask = bits_ == 64 ? ~uint64_t{0} : (uint64_t{1} << bits_) - 1;
  ticks &= mask;
  if (!started_) {
    started_ = true;
    last_ = ticks;
    unwrapped_ = 0;
  } else {
    // Modular difference: a counter that wrapped since the last frame still
    // steps forward by the small amount it advanced.
    unwrapped_ += (ticks - last_) & mask;
    last_ = ticks;
  }
  return static_cast<uint64_t>(std::llround(static_cast<double>(unwrapped_) / ticks_per_s_ * 1e6));
}

int64_t ClockSync::Map(uint64_t device_us, int64_t arrival_utime) {
  if (started_) {
    const double device_s = (static_cast<double>(device_us) - static_cast<double>(device0_)) * 1e-6;
    const double arrival_s = static_cast<double>(arrival_utime - host0_) * 1e-6;
    if (device_us < device0_ || std::abs(arrival_s - Predict(device_s)) > params_.max_jump_s) {
      ++resets_;
      started_ = false;
    }
  }
  if (!started_) {
    started_ = true;
    window_.clear();
    device0_ = device_us;
    host0_ = arrival_utime;
    drift_ = 0.0;
    offset_s_ = 0.0;
  }
  window_.push_back({(static_cast<double>(device_us) - static_cast<double>(device0_)) * 1e-6,
                     static_cast<double>(arrival_utime - host0_) * 1e-6});
  while (static_cast<int>(window_.size()) > params_.window) window_.pop_front();
  Refit();
  const double mapped_s = Predict(window_.back().device_s) - params_.latency_s;
  const int64_t mapped = host0_ + static_cast<int64_t>(std::llround(mapped_s * 1e6));
  offset_us_ = static_cast<double>(mapped) - static_cast<double>(device_us);
  return mapped;
}

void ClockSync::Refit() {
  const double span = window_.back().device_s - window_.front().device_s;
  drift_ = 0.0;
  if (window_.size() >= 4 && span >= params_.min_drift_span_s) {
    // The slope of the lower envelope: the fastest frame of each half of the
    // window. Least squares through all frames would carry the transport
    // jitter (milliseconds) into the slope; the two minima hardly move.
    const size_t half = window_.size() / 2;
    auto fastest = [&](size_t from, size_t to) {
      size_t best = from;
      for (size_t i = from; i < to; ++i) {
        if (window_[i].arrival_s - window_[i].device_s < window_[best].arrival_s - window_[best].device_s)
          best = i;
      }
      return window_[best];
    };
    const Sample a = fastest(0, half), b = fastest(half, window_.size());
    if (b.device_s - a.device_s > 0.25 * span) {
      drift_ = ((b.arrival_s - b.device_s) - (a.arrival_s - a.device_s)) / (b.device_s - a.device_s);
    }
    const double limit = params_.max_drift_ppm * 1e-6;
    drift_ = std::clamp(drift_, -limit, limit);
  }
  // Lower envelope: the fastest frame of the window defines the offset.
  double lowest = window_.front().arrival_s - window_.front().device_s * (1 + drift_);
  for (const auto& s : window_) lowest = std::min(lowest, s.arrival_s - s.device_s * (1 + drift_));
  offset_s_ = lowest;
}

}  // namespace frontel::camera
