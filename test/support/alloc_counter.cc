#include "support/alloc_counter.h"

#include <cstdlib>
#include <new>

namespace frontel::test {
namespace {

// One test thread counts; no atomics needed (gtest runs tests serially).
bool counting = false;
uint64_t requested_bytes = 0;
uint64_t largest_bytes = 0;

void* Allocate(size_t size, size_t alignment, bool nothrow) {
  if (counting) {
    requested_bytes += size;
    if (size > largest_bytes) largest_bytes = size;
    if (size > CountAllocations::kRefuseAboveBytes) {
      if (nothrow) return nullptr;
      throw std::bad_alloc();
    }
  }
  void* p = nullptr;
  if (alignment <= alignof(std::max_align_t)) {
    p = std::malloc(size == 0 ? 1 : size);
  } else {
    const size_t rounded = (size + alignment - 1) / alignment * alignment;
    p = std::aligned_alloc(alignment, rounded == 0 ? alignment : rounded);
  }
  if (p == nullptr && !nothrow) throw std::bad_alloc();
  return p;
}

}  // namespace

CountAllocations::CountAllocations() {
  requested_bytes = 0;
  largest_bytes = 0;
  counting = true;
}
CountAllocations::~CountAllocations() { counting = false; }
uint64_t CountAllocations::requested() const { return requested_bytes; }
uint64_t CountAllocations::largest() const { return largest_bytes; }

}  // namespace frontel::test

using frontel::test::Allocate;

void* operator new(size_t size) { return Allocate(size, 0, false); }
void* operator new[](size_t size) { return Allocate(size, 0, false); }
void* operator new(size_t size, const std::nothrow_t&) noexcept { return Allocate(size, 0, true); }
void* operator new[](size_t size, const std::nothrow_t&) noexcept { return Allocate(size, 0, true); }
void* operator new(size_t size, std::align_val_t a) { return Allocate(size, static_cast<size_t>(a), false); }
void* operator new[](size_t size, std::align_val_t a) { return Allocate(size, static_cast<size_t>(a), false); }
void* operator new(size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return Allocate(size, static_cast<size_t>(a), true);
}
void* operator new[](size_t size, std::align_val_t a, const std::nothrow_t&) noexcept {
  return Allocate(size, static_cast<size_t>(a), true);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
