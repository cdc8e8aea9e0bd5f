#include "runtime/spsc_ring.h"

#include <gtest/gtest.h>

#include <thread>

namespace vsds::runtime {
namespace {

TEST(SpscRing, RoundsCapacityAndReportsFull) {
  SpscRing<int> ring(5);
  EXPECT_EQ(ring.capacity(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(ring.TryPush(i));
  EXPECT_FALSE(ring.TryPush(99));  // full: refused, not overwritten
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(ring.TryPop(&v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.TryPop(&v));
}

TEST(SpscRing, TwoThreadsDeliverEveryRecordInOrder) {
  struct Rec {
    uint64_t seq;
    double payload[6];
  };
  SpscRing<Rec> ring(64);
  constexpr uint64_t kRecords = 200000;
  uint64_t refused = 0;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kRecords;) {
      Rec r{i, {double(i), 0, 0, 0, 0, double(i)}};
      if (ring.TryPush(r)) {
        ++i;
      } else {
        ++refused;
        std::this_thread::yield();
      }
    }
  });
  uint64_t expected = 0;
  bool ordered = true;
  Rec r;
  while (expected < kRecords) {
    if (ring.TryPop(&r)) {
      if (r.seq != expected || r.payload[0] != double(expected) || r.payload[5] != double(expected))
        ordered = false;
      ++expected;
    }
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(expected, kRecords);
}

}  // namespace
}  // namespace vsds::runtime
