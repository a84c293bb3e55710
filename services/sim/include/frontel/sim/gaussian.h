#pragma once
// Standard normal samples for the simulated camera's noise, one per pixel
// and frame (9 M a second at 30 Hz): xoshiro256** (Blackman & Vigna 2018)
// for the bits, seeded through splitmix64, and Marsaglia & Tsang's
// ziggurat (2000, 128 layers) for the normal: most samples cost one 64-bit
// draw, a multiply and a compare, where std::normal_distribution over
// std::mt19937_64 paid a logarithm per two samples and took 10 of the 18 ms
// a 640x480 frame's noise cost. The layer index and the sample's 32 bits
// come from different bits of one draw. Seeded: the same seed gives the
// same sequence on any machine.

#include <cstdint>

namespace frontel::sim {

class GaussianSource {
 public:
  explicit GaussianSource(uint64_t seed);

  /// The next 64 random bits.
  uint64_t NextBits() {
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  /// Uniform in (0, 1): never 0, so a logarithm of it is finite.
  double NextUniform() { return (static_cast<double>(NextBits() >> 11) + 0.5) * 0x1.0p-53; }
  /// A standard normal sample (mean 0, variance 1).
  double NextNormal() {
    const uint64_t bits = NextBits();
    const int layer = static_cast<int>(bits & 127);
    const int32_t h = static_cast<int32_t>(bits >> 32);
    const int64_t magnitude = h < 0 ? -int64_t{h} : int64_t{h};
    if (magnitude < k_[layer]) return h * w_[layer];  // inside the layer's rectangle: most samples
    return Slow(h, layer);
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  double Slow(int32_t h, int layer);

  uint64_t s_[4];
  // The ziggurat's tables: k_ (integer bound of each layer's rectangle),
  // w_ (scale from the 32-bit sample to x), f_ (the density at the layers' edges).
  int64_t k_[128];
  double w_[128], f_[128];
};

}  // namespace frontel::sim
