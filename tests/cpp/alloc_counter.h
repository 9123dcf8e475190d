#pragma once
// Counts heap allocations in this test binary (global operator new), to prove that a hot
// path does not allocate after warm-up. Include in exactly one .cc per test binary.
#include <atomic>
#include <cstdlib>
#include <new>

namespace irmocap::testing {
inline std::atomic<long> g_allocations{0};
// Allocations of at least this many bytes fail (std::bad_alloc), to test what a failed
// allocation leaves behind; the default never fails.
inline std::atomic<std::size_t> g_fail_allocations_from_bytes{~std::size_t{0}};
}  // namespace irmocap::testing

void* operator new(std::size_t size) {
  irmocap::testing::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (size >= irmocap::testing::g_fail_allocations_from_bytes.load(std::memory_order_relaxed)) throw std::bad_alloc();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
// The nothrow form too (std::stable_sort's buffer uses it): with only the throwing one replaced,
// a sanitizer's own nothrow new met our free() in delete (alloc-dealloc mismatches).
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  irmocap::testing::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (size >= irmocap::testing::g_fail_allocations_from_bytes.load(std::memory_order_relaxed)) return nullptr;
  return std::malloc(size == 0 ? 1 : size);
}
// GCC 12 flags free() on what this operator new returned once both are inlined into a caller
// (-Wmismatched-new-delete): it does not see that the pair replaces the global one together.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop
