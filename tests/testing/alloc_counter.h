#pragma once
// Counts heap allocations (malloc, calloc, realloc; operator new and Eigen end there) made on the
// calling thread while an AllocationCounter is alive, one copy for every stage's tests: other
// threads, e.g. the runtime's log writer, are not counted. Under AddressSanitizer through its
// allocation hooks, otherwise by interposing malloc in the test executable, so alloc_counter.cc is
// added to the test executables that need it, not to vsds_testing.
#include <cstdint>

namespace vsds::testing {

class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  uint64_t count() const;
};

}  // namespace vsds::testing
