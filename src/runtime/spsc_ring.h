#pragma once
// Lock-free single-producer / single-consumer ring of fixed-size, trivially copyable records.
// The real-time loop is the only producer, the log writer thread the only consumer. Storage is
// allocated once in the constructor; TryPush/TryPop never allocate, block or throw. When the ring
// is full TryPush returns false and the caller counts the record as dropped (never waits).
#include <atomic>
#include <cstddef>
#include <memory>
#include <type_traits>

#include "common/error.h"

namespace vsds::runtime {

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable<T>::value,
                "ring records are copied with memcpy semantics");

 public:
  // `capacity` is rounded up to a power of two (index masking instead of a modulo).
  explicit SpscRing(size_t capacity) {
    VSDS_CHECK(capacity >= 2, "SpscRing capacity must be at least 2");
    size_t c = 2;
    while (c < capacity) c <<= 1;
    mask_ = c - 1;
    slots_.reset(new T[c]);
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t capacity() const noexcept { return mask_ + 1; }

  // Producer only. False when full (the record is not stored).
  bool TryPush(const T& record) noexcept {
    const size_t head = head_.load(std::memory_order_relaxed);
    const size_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail > mask_) return false;
    slots_[head & mask_] = record;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer only. False when empty.
  bool TryPop(T* record) noexcept {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    const size_t head = head_.load(std::memory_order_acquire);
    if (tail == head) return false;
    *record = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Either side; a snapshot (exact only when the other side is idle).
  size_t SizeApprox() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  // Producer and consumer indices on separate cache lines so the two threads do not false-share.
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
  size_t mask_ = 0;
  std::unique_ptr<T[]> slots_;
};

}  // namespace vsds::runtime
