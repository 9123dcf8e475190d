#pragma once
// Counts heap allocations in this test binary (global operator new), to prove that a hot
// path does not allocate after warm-up. Include in exactly one .cc per test binary.
#include <atomic>
#include <cstdlib>
#include <new>

namespace irmocap::testing {
inline std::atomic<long> g_allocations{0};
}  // namespace irmocap::testing

void* operator new(std::size_t size) {
  irmocap::testing::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
// GCC 12 flags free() on what this operator new returned once both are inlined into a caller
// (-Wmismatched-new-delete): it does not see that the pair replaces the global one together.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
