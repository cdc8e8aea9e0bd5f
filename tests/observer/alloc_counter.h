#pragma once
// Counts global operator new calls while g_counting is set (alloc_counter.cc replaces the global
// operator new/delete of the test binary), to prove that real-time steps allocate nothing.
#include <atomic>

namespace vsds::testing_alloc {
extern std::atomic<bool> g_counting;
extern std::atomic<long> g_allocations;
}  // namespace vsds::testing_alloc
