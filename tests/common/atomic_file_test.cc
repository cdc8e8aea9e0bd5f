#include "common/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>

#include "common/error.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

namespace fs = std::filesystem;
using testing::ReadTextFile;
using testing::WriteTextFile;

size_t CountEntries(const std::string& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(AtomicFile, WritesAndReplaces) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string path = dir + "/out.json";
  WriteFileAtomically(path, "first\n");
  EXPECT_EQ(ReadTextFile(path), "first\n");
  WriteFileAtomically(path, "second\n");
  EXPECT_EQ(ReadTextFile(path), "second\n");
  EXPECT_EQ(CountEntries(dir), 1u);  // no temporary left behind
}

TEST(AtomicFile, ProducerExceptionLeavesDestinationUntouched) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string path = dir + "/out.json";
  WriteTextFile(path, "original");
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& os) {
                                     os << "half a file";
                                     throw ComputationError("producer failed");
                                   }),
               ComputationError);
  EXPECT_EQ(ReadTextFile(path), "original");
  EXPECT_EQ(CountEntries(dir), 1u);
}

TEST(AtomicFile, UnwritableDirectoryIsInputErrorAndCreatesNothing) {
  EXPECT_THROW(WriteFileAtomically("/nonexistent-dir/x/out.json", "x"), InputError);
  EXPECT_FALSE(fs::exists("/nonexistent-dir"));
}

// A write that fails midway (the file-size limit is hit after some bytes went out) must leave
// neither a partial destination nor a temporary file. Run in a child so the limit does not affect
// the test runner.
TEST(AtomicFile, WriteFailingMidwayLeavesNoPartialFile) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string path = dir + "/big.csv";
  WriteTextFile(path, "original");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);  // make write(2) return EFBIG instead of killing us
    rlimit lim{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    try {
      WriteFileAtomically(path, std::string(100000, 'x'));
    } catch (const Error&) {
      ::_exit(0);  // expected: the failure was reported
    }
    ::_exit(1);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the midway write failure was not reported";
  EXPECT_EQ(ReadTextFile(path), "original");
  EXPECT_EQ(CountEntries(dir), 1u) << "a temporary file was left behind";
}

}  // namespace
}  // namespace vsds
