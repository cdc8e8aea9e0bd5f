#pragma once
// Counting global operator new for the allocation tests: counts allocations made on the calling
// thread while a AllocationCounter is alive (other threads, e.g. the log writer, are not counted).
#include <cstdint>

namespace vsds::runtime::testing {

class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  uint64_t count() const;
};

}  // namespace vsds::runtime::testing
