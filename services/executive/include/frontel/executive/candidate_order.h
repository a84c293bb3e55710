#pragma once
// The order the executive tries candidate views in (no bus): the paper's
// decreasing gain, or the random baseline's seeded shuffle.

#include <cstddef>
#include <cstdint>
#include <set>
#include <vector>

namespace frontel::executive {

/// Indices of gains in decreasing gain (ties keep their index order).
std::vector<size_t> ByDecreasingGain(const std::vector<float>& gains);

/// The random baseline: indices 0..n-1 less those in `taken`, shuffled by a
/// Fisher-Yates pass over std::mt19937_64 seeded with (seed, view), so a
/// run is the same on every machine and a resumed task tries the same order.
std::vector<size_t> RandomOrder(size_t n, int64_t seed, int view, const std::set<size_t>& taken);

}  // namespace frontel::executive
