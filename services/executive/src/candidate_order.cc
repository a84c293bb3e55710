#include "frontel/executive/candidate_order.h"

#include <algorithm>
#include <numeric>
#include <random>

namespace frontel::executive {

std::vector<size_t> ByDecreasingGain(const std::vector<float>& gains) {
  std::vector<size_t> order(gains.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return gains[a] > gains[b]; });
  return order;
}

std::vector<size_t> RandomOrder(size_t n, int64_t seed, int view, const std::set<size_t>& taken) {
  std::vector<size_t> order;
  order.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (taken.count(i) == 0) order.push_back(i);
  }
  // mt19937_64's sequence is fixed by the standard; std::shuffle's use of it is not.
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(static_cast<uint64_t>(seed) >> 32),
                    static_cast<uint32_t>(view)};
  std::mt19937_64 rng(seq);
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng() % i]);
  return order;
}

}  // namespace frontel::executive
