// The test programs' main: GoogleTest's, plus what CTest needs from it.
// * A suite whose SetUpTestSuite failed fails its tests. GoogleTest would run each of them as
//   skipped ("[  SKIPPED ]", exit status 1), and CTest's skip pattern (gtest_discover_tests) then
//   reported the broken suite as skipped, not failed: a full disk once hid that way in CI. The
//   program stops at the first test of such a suite instead, before any skip is printed.
// * The folders MakeTempDir made for a passing test are removed (test_paths.h).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "testing/test_paths.h"

namespace {

class StopOnFailedSuiteSetUp : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo& info) override {
    const ::testing::TestSuite* suite = ::testing::UnitTest::GetInstance()->current_test_suite();
    if (suite == nullptr || !suite->ad_hoc_test_result().Failed()) return;
    std::printf(
        "vsds-test: %s's SetUpTestSuite failed (above); %s and the suite's other tests "
        "did not run\n",
        info.test_suite_name(), info.name());
    std::fflush(stdout);
    std::_Exit(1);
  }
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::UnitTest::GetInstance()->listeners().Append(new StopOnFailedSuiteSetUp);
  vsds::testing::InstallTempDirCleanup();
  return RUN_ALL_TESTS();
}
