#pragma once
// Every heap allocation of a test program (operator new and Eigen's aligned malloc both end in
// malloc), counted, so that a test can tell allocations per sample from a fixed number per call
// (malloc_count.cc; its own translation unit, so no test sees the replaced malloc's definition).

namespace vsds::identify {

// Calls of malloc so far (0 and false when not counted: under AddressSanitizer, whose runtime is
// the program's malloc).
long CountedMallocs();
extern const bool kMallocsCounted;

}  // namespace vsds::identify
