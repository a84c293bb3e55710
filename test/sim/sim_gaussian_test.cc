// The noise model's normal samples: moments and tail probabilities of a
// million draws against the standard normal's, and seeding.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "frontel/sim/gaussian.h"

namespace frontel::sim {
namespace {

double Phi(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

TEST(GaussianSource, MatchesTheStandardNormal) {
  GaussianSource source(42);
  constexpr int kSamples = 1000000;
  const double edges[] = {-4, -3, -2, -1, -0.5, 0, 0.5, 1, 2, 3, 3.442619855899, 4};
  int below[std::size(edges)] = {};
  double sum = 0, sum2 = 0, sum4 = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = source.NextNormal();
    ASSERT_TRUE(std::isfinite(x));
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
    for (size_t e = 0; e < std::size(edges); ++e) below[e] += x < edges[e];
  }
  const double n = kSamples;
  EXPECT_NEAR(sum / n, 0.0, 5 / std::sqrt(n));                  // standard error 1/sqrt(n)
  EXPECT_NEAR(sum2 / n, 1.0, 5 * std::sqrt(2.0 / n));           // var of x^2: 2
  EXPECT_NEAR(sum4 / n, 3.0, 5 * std::sqrt(96.0 / n));          // E x^4 = 3, var of x^4: 96
  for (size_t e = 0; e < std::size(edges); ++e) {
    const double p = Phi(edges[e]);
    // Five binomial standard errors, and at least a count of 5 (the far tails).
    EXPECT_NEAR(below[e] / n, p, std::max(5 * std::sqrt(p * (1 - p) / n), 5 / n)) << "x < " << edges[e];
  }
}

TEST(GaussianSource, SeededAndUniformInTheOpenInterval) {
  GaussianSource a(7), b(7), c(8);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.NextNormal();
    EXPECT_EQ(x, b.NextNormal());
    differs = differs || x != c.NextNormal();
  }
  EXPECT_TRUE(differs);
  for (int i = 0; i < 100000; ++i) {
    const double u = a.NextUniform();
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
}

}  // namespace
}  // namespace frontel::sim
