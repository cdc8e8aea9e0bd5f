#include "identify/malloc_count.h"

#include <atomic>
#include <cstddef>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VSDS_MALLOC_OWNED_BY_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define VSDS_MALLOC_OWNED_BY_ASAN 1
#endif

namespace {
std::atomic<long> g_mallocs{0};
}  // namespace

#ifndef VSDS_MALLOC_OWNED_BY_ASAN
// glibc's allocator through its exported entry point; the program's malloc only counts.
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
#endif

namespace vsds::identify {

long CountedMallocs() { return g_mallocs.load(std::memory_order_relaxed); }

#ifdef VSDS_MALLOC_OWNED_BY_ASAN
const bool kMallocsCounted = false;
#else
const bool kMallocsCounted = true;
#endif

}  // namespace vsds::identify
