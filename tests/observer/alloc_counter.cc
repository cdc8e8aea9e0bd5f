#include "observer/alloc_counter.h"

#include <cstdlib>
#include <new>

namespace vsds::testing_alloc {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace vsds::testing_alloc

// Replacements (kept in their own translation unit so the compiler does not pair malloc/free
// across inlined call sites and warn).
void* operator new(std::size_t n) {
  if (vsds::testing_alloc::g_counting.load(std::memory_order_relaxed)) {
    vsds::testing_alloc::g_allocations.fetch_add(1);
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
