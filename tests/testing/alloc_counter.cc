#include "testing/alloc_counter.h"

#include <cstddef>

// AddressSanitizer owns malloc: it reports every allocation (operator new included) to the hooks
// installed below. Otherwise the executable interposes malloc, calloc and realloc (glibc lets an
// executable do so) and forwards to glibc's own; operator new and Eigen's aligned allocator both
// end in malloc, so one counter sees them all.
#if defined(__SANITIZE_ADDRESS__)
#define VSDS_ALLOC_COUNTER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VSDS_ALLOC_COUNTER_ASAN 1
#endif
#endif

namespace {
// Constant-initialized thread-locals of the executable: reading them allocates nothing.
thread_local bool g_counting = false;
thread_local uint64_t g_allocations = 0;

inline void Count() noexcept {
  if (g_counting) ++g_allocations;
}
}  // namespace

#ifdef VSDS_ALLOC_COUNTER_ASAN
#include <sanitizer/allocator_interface.h>

namespace {
void CountingMallocHook(const volatile void*, std::size_t) { Count(); }
void IgnoreFree(const volatile void*) {}
const int g_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(CountingMallocHook, IgnoreFree);
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t n);
void* __libc_calloc(std::size_t count, std::size_t n);
void* __libc_realloc(void* p, std::size_t n);

void* malloc(std::size_t n) {
  Count();
  return __libc_malloc(n);
}
void* calloc(std::size_t count, std::size_t n) {
  Count();
  return __libc_calloc(count, n);
}
void* realloc(void* p, std::size_t n) {
  Count();
  return __libc_realloc(p, n);
}
}
#endif

namespace vsds::testing {
AllocationCounter::AllocationCounter() {
  g_allocations = 0;
  g_counting = true;
}
AllocationCounter::~AllocationCounter() { g_counting = false; }
uint64_t AllocationCounter::count() const { return g_allocations; }
}  // namespace vsds::testing
