#pragma once
// Locations the tests need. The shared reference material (../shared next to the checkout) is
// absent in a user's clone: tests that need it call VSDS_REQUIRE_SHARED(), which skips with a
// message.
#include <string>

namespace vsds::testing {

// ../shared (configurable with -DVSDS_SHARED_DIR); "" when it does not exist.
std::string SharedDir();
// Path of a benchmark dataset, e.g. BenchmarkData("dryer.dat"); "" when ../shared is absent.
std::string BenchmarkData(const std::string& file);
// The source tree (for data/ files).
std::string SourceDir();
// A fresh empty directory under the build tree's tmp/ (never the source tree, whatever the
// working directory), unique per test. Made inside a test, it is that test's: the test programs'
// main (test_main.cc) removes it when the test passes and keeps it, as evidence, when it fails.
// Made outside any test (a suite fixture's SetUpTestSuite), it lasts until the program ends and is
// removed then if every test passed. VSDS_KEEP_TEST_TMP=1 keeps every folder.
std::string MakeTempDir(const std::string& tag);
// The same, always program-scoped: for a folder a test makes lazily and later tests of the same
// program reuse (a function-local static).
std::string MakeProgramTempDir(const std::string& tag);
// The test programs' main installs this GoogleTest listener (test_main.cc); it does the removals
// MakeTempDir describes.
void InstallTempDirCleanup();

}  // namespace vsds::testing

#define VSDS_REQUIRE_SHARED()                                                              \
  do {                                                                                     \
    if (::vsds::testing::SharedDir().empty()) {                                            \
      GTEST_SKIP() << "../shared is absent (a user's clone has none): skipping a test on " \
                      "the shared reference data";                                         \
    }                                                                                      \
  } while (0)
