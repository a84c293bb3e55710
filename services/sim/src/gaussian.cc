#include "frontel/sim/gaussian.h"

#include <cmath>

namespace frontel::sim {
namespace {

constexpr double kR = 3.442619855899;            // the base layer's edge (128 layers)
constexpr double kV = 9.91256303526217e-3;       // each layer's area
constexpr double kScale = 2147483648.0;          // 2^31: the sample's 32 signed bits

uint64_t SplitMix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

GaussianSource::GaussianSource(uint64_t seed) {
  for (uint64_t& s : s_) s = SplitMix64(seed);  // never all zero
  // Marsaglia & Tsang's tables, from the top layer's edge inwards.
  double d = kR, t = kR;
  const double q = kV / std::exp(-0.5 * d * d);
  k_[0] = static_cast<int64_t>((d / q) * kScale);
  k_[1] = 0;
  w_[0] = q / kScale;
  w_[127] = d / kScale;
  f_[0] = 1.0;
  f_[127] = std::exp(-0.5 * d * d);
  for (int i = 126; i >= 1; --i) {
    d = std::sqrt(-2.0 * std::log(kV / d + std::exp(-0.5 * d * d)));
    k_[i + 1] = static_cast<int64_t>((d / t) * kScale);
    t = d;
    f_[i] = std::exp(-0.5 * d * d);
    w_[i] = d / kScale;
  }
}

double GaussianSource::Slow(int32_t h, int layer) {
  for (;;) {
    const double x = h * w_[layer];
    if (layer == 0) {  // the tail beyond kR (Marsaglia's method)
      double tail, y;
      do {
        tail = -std::log(NextUniform()) / kR;
        y = -std::log(NextUniform());
      } while (y + y < tail * tail);
      return h > 0 ? kR + tail : -kR - tail;
    }
    // In the layer's wedge: under the density?
    if (f_[layer] + NextUniform() * (f_[layer - 1] - f_[layer]) < std::exp(-0.5 * x * x)) return x;
    const uint64_t bits = NextBits();
    layer = static_cast<int>(bits & 127);
    h = static_cast<int32_t>(bits >> 32);
    const int64_t magnitude = h < 0 ? -int64_t{h} : int64_t{h};
    if (magnitude < k_[layer]) return h * w_[layer];
  }
}

}  // namespace frontel::sim
