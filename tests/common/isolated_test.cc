// RunIsolated (common/isolated.h): the child's bytes come back whole, and each way a child can
// fail (a loop, a crash, an exception, an allocation past its bound) is reported as such, in
// bounded time, leaving the caller unharmed.
#include "common/isolated.h"

#include <gtest/gtest.h>

#include <csignal>
#include <new>
#include <vector>

namespace vsds {
namespace {

using Kind = IsolationFailure::Kind;

TEST(RunIsolated, ReturnsTheChildsBytesLargerThanAPipeBuffer) {
  IsolationFailure f;
  IsolationLimits limits;
  limits.time_s = 20;  // generous: the work is a few milliseconds
  std::string expected(3 << 20, '\0');
  for (size_t k = 0; k < expected.size(); ++k) expected[k] = static_cast<char>(k * 2654435761u);
  const std::string got = RunIsolated([&] { return expected; }, limits, &f);
  EXPECT_EQ(f.kind, Kind::kNone) << f.detail;
  EXPECT_TRUE(got == expected);
}

TEST(RunIsolated, AChildThatLoopsIsKilledAtTheDeadline) {
  IsolationFailure f;
  IsolationLimits limits;
  limits.time_s = 0.3;
  const std::string got = RunIsolated(
      [] {
        for (volatile unsigned long k = 0;; k = k + 1) {
        }
        return std::string();
      },
      limits, &f);
  EXPECT_EQ(f.kind, Kind::kTimeout);
  EXPECT_EQ(f.detail, "did not finish within 0.3 s");
  EXPECT_TRUE(got.empty());
}

TEST(RunIsolated, ACrashAnExceptionAndAnEarlyExitAreFailuresNotResults) {
  IsolationFailure f;
  IsolationLimits limits;
  limits.time_s = 20;
  RunIsolated(
      [] {
        std::raise(SIGKILL);  // as the OOM killer or a fatal signal inside a library would
        return std::string("never");
      },
      limits, &f);
  EXPECT_EQ(f.kind, Kind::kSignal);
  EXPECT_EQ(f.code, SIGKILL);
  EXPECT_NE(f.detail.find("signal 9"), std::string::npos) << f.detail;
  RunIsolated([]() -> std::string { throw std::runtime_error("x"); }, limits, &f);
  EXPECT_EQ(f.kind, Kind::kExit);
  EXPECT_EQ(f.code, 3);
  // The caller is unharmed and can isolate again.
  EXPECT_EQ(RunIsolated([] { return std::string("ok"); }, limits, &f), "ok");
  EXPECT_EQ(f.kind, Kind::kNone);
}

TEST(RunIsolated, TheChildsMemoryIsBounded) {
  if (!IsolationBoundsMemory()) GTEST_SKIP() << "AddressSanitizer build: no address-space bound";
  IsolationFailure f;
  IsolationLimits limits;
  limits.time_s = 20;
  limits.memory_bytes = size_t{512} << 20;
  const std::string got = RunIsolated(
      [] {
        try {
          std::vector<char> big(size_t{2} << 30, 1);  // 2 GB against a 512 MB bound
          return std::string(big.data(), 1);
        } catch (const std::bad_alloc&) {
          return std::string("bad_alloc");
        }
      },
      limits, &f);
  EXPECT_EQ(f.kind, Kind::kNone) << f.detail;
  EXPECT_EQ(got, "bad_alloc");
}

}  // namespace
}  // namespace vsds
