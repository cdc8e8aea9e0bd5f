#pragma once
// Running a third-party parser that cannot be trusted on damaged input in a child process, with a
// deadline and a memory bound: libhdf5 (through matio, for MATLAB v7.3 files) can loop for minutes
// or crash on a corrupt file, and no check of vsds' own can rule that out before the call. The
// caller turns the child's failure into a one-line error naming its file.
#include <cstddef>
#include <functional>
#include <string>

namespace vsds {

struct IsolationLimits {
  double time_s = 30.0;  // wall-clock deadline for the child, from its start
  // Address-space bound of the child (RLIMIT_AS); 0 = none. Not applied under AddressSanitizer,
  // whose shadow memory reserves terabytes of address space.
  size_t memory_bytes = 0;
};

// Whether IsolationLimits::memory_bytes is applied in this build (not under AddressSanitizer).
bool IsolationBoundsMemory();

// How an isolated call ended when it did not return its bytes.
struct IsolationFailure {
  enum class Kind { kNone, kTimeout, kSignal, kExit, kSystem } kind = Kind::kNone;
  int code = 0;        // the signal (kSignal), the exit status (kExit) or errno (kSystem)
  std::string detail;  // "did not finish within 2 s", "was killed by signal 11 (Segmentation ...)"
};

// Runs `work` in a forked child and returns the bytes it produced, or sets `*failure` (kind not
// kNone) and returns an empty string when the child timed out, died of a signal, exited without
// producing its result, or could not be started. `work` runs in the child only: it must not rely
// on other threads of the caller (only the calling thread exists after fork) and its side effects
// on memory stay in the child. The child dies with the caller (PR_SET_PDEATHSIG).
std::string RunIsolated(const std::function<std::string()>& work, const IsolationLimits& limits,
                        IsolationFailure* failure);

}  // namespace vsds
