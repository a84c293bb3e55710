#pragma once
// Counts the bytes requested from operator new (every std::vector/std::string
// allocation) while a CountAllocations scope is alive, so a test can prove
// that decoding a message asks for no more than a bound. A test binary gets
// this by listing support/alloc_counter.cc in its SOURCES (it replaces the
// global operator new/delete).
//
// While counting, a single request above kRefuseAboveBytes throws
// std::bad_alloc without touching malloc: a decoder that asks for gigabytes
// is seen (requested() counts it) without the machine paying for it.

#include <cstddef>
#include <cstdint>

namespace frontel::test {

class CountAllocations {
 public:
  static constexpr size_t kRefuseAboveBytes = size_t{64} << 20;

  CountAllocations();
  ~CountAllocations();
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;

  /// Bytes requested since this scope began (refused requests included),
  /// frees not subtracted: an upper bound of the peak extra memory.
  uint64_t requested() const;
  /// Largest single request since this scope began.
  uint64_t largest() const;
};

}  // namespace frontel::test
