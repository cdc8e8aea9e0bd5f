#pragma once
// Counting global operator new for the allocation tests (one copy for every stage's tests): counts
// allocations made on the calling thread while an AllocationCounter is alive (other threads, e.g.
// the runtime's log writer, are not counted). Linking alloc_counter.cc replaces the test binary's
// global operator new/delete, so it is added to the test executables that need it, not to
// vsds_testing.
#include <cstdint>

namespace vsds::testing {

class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  uint64_t count() const;
};

}  // namespace vsds::testing
