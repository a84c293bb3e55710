#pragma once
// FNV-1a, 64 bit: a fast, stable checksum for payloads and map blocks (not
// cryptographic).

#include <cstddef>
#include <cstdint>

namespace frontel {

inline constexpr uint64_t kFnv1a64Offset = 14695981039346656037ull;

inline uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash = kFnv1a64Offset) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= bytes[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

}  // namespace frontel
