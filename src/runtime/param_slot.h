#pragma once
// Live changes of the virtual laws while a run is live (`vsds set`, the monitor page): the one
// lock-free slot a change crosses from the non-real-time side to the loop, and what the loop
// records of it.
//
// The slot is a double buffer with an atomic index and the reader's acknowledgement: the writer
// fills the buffer the reader is not reading, then publishes its sequence number (release); the
// loop checks the sequence once per period (acquire) and, when it is new, copies that buffer and
// acknowledges it. The writer refuses to publish again before the acknowledgement, so it never
// writes a buffer the loop may still be copying: no lock, no wait, no torn read on either side.
// One writer thread at a time (the monitor serializes its HTTP handlers) and one reader (the
// loop).
//
// The loop ramps the laws from what is in effect to the change's target over ramp_s (linear in
// every coefficient and the damping; the bounds are intervals, so every law on the way is inside
// them too) and records the change as a LiveChangeEvent at the loop time the ramp began.
#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/live_bounds.h"
#include "common/virtual_law.h"

namespace vsds::runtime {

class LogWriter;  // runtime/log_writer.h

// One accepted change: the target laws of both DOFs [plunge, pitch] and the ramp length.
struct LawChange {
  uint64_t id = 0;  // 1, 2, ... in the order the writer accepted them
  VirtualLaw target[2];
  double ramp_s = 0;  // 0: in effect from the period that takes it
};

// What the loop did with a change (LoopResult::live_changes; the log's trailer and the summary).
struct LiveChangeEvent {
  uint64_t id = 0;
  double t_s = 0;     // loop time of the period that took it (the ramp's first period)
  double ramp_s = 0;  // the ramp ends at t_s + ramp_s
  VirtualLaw from[2], to[2];
};

class ParamSlot {
 public:
  // Writer side (not real-time; one thread at a time). False, and nothing written, while the loop
  // has not taken the previous change yet (it does within one period).
  bool TryPublish(const LawChange& change) noexcept {
    const uint64_t p = published_.load(std::memory_order_relaxed);
    if (taken_.load(std::memory_order_acquire) != p) return false;
    buffers_[(p + 1) & 1] = change;
    published_.store(p + 1, std::memory_order_release);
    return true;
  }
  // Writer side: a published change the loop has not taken yet.
  bool Pending() const noexcept {
    return taken_.load(std::memory_order_acquire) != published_.load(std::memory_order_acquire);
  }
  // Reader side (the loop, once per period; real-time safe): true, with the change, when a new one
  // was published since the last call.
  bool TryTake(LawChange* out) noexcept {
    const uint64_t p = published_.load(std::memory_order_acquire);
    if (p == seen_) return false;
    *out = buffers_[p & 1];
    seen_ = p;
    taken_.store(p, std::memory_order_release);
    return true;
  }

 private:
  LawChange buffers_[2];
  std::atomic<uint64_t> published_{0};
  std::atomic<uint64_t> taken_{0};
  uint64_t seen_ = 0;  // reader only
};

// A change to take at a given period (a replay of a logged run: `vsds run --replay-changes`).
struct ScheduledChange {
  uint64_t period = 0;  // the loop period that takes it (LiveChangeEvent::t_s * rate)
  LawChange change;
};

// What the live side learns of a run once it is assembled, before the loop (not real-time).
struct LiveRunInfo {
  std::vector<std::pair<std::string, std::string>> metadata;  // the log's (config_hash, ...)
  double rate_hz = 0;
  VirtualLaw laws[2];              // [plunge, pitch] at the start
  LiveBounds live_bounds[2];       // the controller config's
  size_t max_live_changes = 0;     // the loop records no more
  const LogWriter* log = nullptr;  // the run's log writer (records written, dropped)
};

// The law a fraction s in [0, 1] of the way from `a` to `b` (coefficient by coefficient, as
// a + s (b - a): a coefficient the change leaves alone stays bit-identical on the way).
inline VirtualLaw BlendLaws(const VirtualLaw& a, const VirtualLaw& b, double s) noexcept {
  VirtualLaw out;
  out.terms = a.terms > b.terms ? a.terms : b.terms;
  for (int i = 0; i < VirtualLaw::kMaxTerms; ++i) {
    out.stiffness_poly[i] = a.stiffness_poly[i] + s * (b.stiffness_poly[i] - a.stiffness_poly[i]);
  }
  out.damping = a.damping + s * (b.damping - a.damping);
  return out;
}

}  // namespace vsds::runtime
