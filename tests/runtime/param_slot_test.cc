// The live-change slot (runtime/param_slot.h): the handshake, the blend, and a concurrent
// writer/reader stress test in which a torn read would show as an inconsistent change.
#include "runtime/param_slot.h"

#include <gtest/gtest.h>

#include <thread>

namespace vsds::runtime {
namespace {

LawChange Change(uint64_t id) {
  LawChange c;
  c.id = id;
  for (int i = 0; i < 2; ++i) {
    c.target[i].terms = VirtualLaw::kMaxTerms;
    for (int k = 0; k < VirtualLaw::kMaxTerms; ++k) c.target[i].stiffness_poly[k] = double(id);
    c.target[i].damping = double(id);
  }
  c.ramp_s = double(id);
  return c;
}

// Every field carries the id: a copy mixing two changes is caught.
bool Consistent(const LawChange& c) {
  for (int i = 0; i < 2; ++i) {
    for (int k = 0; k < VirtualLaw::kMaxTerms; ++k) {
      if (c.target[i].stiffness_poly[k] != double(c.id)) return false;
    }
    if (c.target[i].damping != double(c.id)) return false;
  }
  return c.ramp_s == double(c.id);
}

TEST(ParamSlot, OneChangeAtATimeTakenOnce) {
  ParamSlot slot;
  LawChange got;
  EXPECT_FALSE(slot.TryTake(&got));
  EXPECT_FALSE(slot.Pending());
  ASSERT_TRUE(slot.TryPublish(Change(1)));
  EXPECT_TRUE(slot.Pending());
  EXPECT_FALSE(slot.TryPublish(Change(2)));  // not taken yet: refused, nothing written
  ASSERT_TRUE(slot.TryTake(&got));
  EXPECT_EQ(got.id, 1u);
  EXPECT_TRUE(Consistent(got));
  EXPECT_FALSE(slot.TryTake(&got));  // taken once
  EXPECT_FALSE(slot.Pending());
  ASSERT_TRUE(slot.TryPublish(Change(3)));
  ASSERT_TRUE(slot.TryTake(&got));
  EXPECT_EQ(got.id, 3u);
}

TEST(ParamSlot, ConcurrentWriterAndReaderNeverTearOrLose) {
  ParamSlot slot;
  constexpr uint64_t kChanges = 20000;  // each one a full handshake between two threads
  std::thread writer([&] {
    for (uint64_t id = 1; id <= kChanges; ++id) {
      while (!slot.TryPublish(Change(id))) std::this_thread::yield();
    }
  });
  uint64_t last = 0, torn = 0, out_of_order = 0;
  LawChange got;
  while (last < kChanges) {
    if (!slot.TryTake(&got)) continue;
    if (!Consistent(got)) ++torn;
    if (got.id != last + 1) ++out_of_order;  // the writer waits for each take: none skipped
    last = got.id;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(last, kChanges);
}

TEST(ParamSlot, BlendIsLinearInEveryCoefficient) {
  const VirtualLaw a = VirtualLaw::FromCoefficients({50, 0, 300}, 14, "a");
  const VirtualLaw b = VirtualLaw::FromCoefficients({70}, 28, "b");
  const VirtualLaw m = BlendLaws(a, b, 0.25);
  EXPECT_EQ(m.terms, 3);
  EXPECT_DOUBLE_EQ(m.stiffness_poly[0], 55);
  EXPECT_DOUBLE_EQ(m.stiffness_poly[2], 225);
  EXPECT_DOUBLE_EQ(m.damping, 17.5);
  EXPECT_EQ(BlendLaws(a, b, 0), a);
}

}  // namespace
}  // namespace vsds::runtime
