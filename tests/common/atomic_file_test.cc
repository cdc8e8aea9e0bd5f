#include "common/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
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

// Issue 19: a symlink planted at the temporary name made every writer write through it. The
// temporary is now created with O_EXCL under a fresh name: the planted links (at the old
// predictable names too) and their targets stay untouched.
TEST(AtomicFile, PlantedSymlinksAreNeverWrittenThrough) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string victim = dir + "/victim";
  const std::string out = dir + "/out.json";
  WriteTextFile(victim, "precious");
  for (const std::string& planted :
       {out + ".tmp." + std::to_string(::getpid()), out + ".tmp." + std::to_string(::getpid() + 1),
        out + ".partial"}) {
    fs::create_symlink(victim, planted);
  }
  WriteFileAtomically(out, "new content\n");
  EXPECT_EQ(ReadTextFile(out), "new content\n");
  EXPECT_EQ(ReadTextFile(victim), "precious");
  EXPECT_FALSE(fs::is_symlink(out));
  EXPECT_EQ(CountEntries(dir), 5u);  // victim, out, the three links: no temporary left
}

// A fixed temporary name (the run log's .partial): a planted link is removed, not followed.
TEST(AtomicFile, FixedTemporarySuffixRemovesAPlantedLink) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string victim = dir + "/victim";
  const std::string out = dir + "/run.csv";
  WriteTextFile(victim, "precious");
  fs::create_symlink(victim, out + ".partial");
  AtomicFileWriter::Options options;
  options.temporary_suffix = ".partial";
  options.keep_on_failure = true;
  {
    AtomicFileWriter w(out, options);
    EXPECT_EQ(w.temporary_path(), out + ".partial");
    w.Write("a,b\n");
    // Destroyed without Commit: the .partial stays (keep_on_failure), the target does not exist.
  }
  EXPECT_EQ(ReadTextFile(out + ".partial"), "a,b\n");
  EXPECT_FALSE(fs::is_symlink(out + ".partial"));
  EXPECT_FALSE(fs::exists(out));
  {
    AtomicFileWriter w(out, options);
    w.Write("t,u\n");
    w.Write(std::string(200000, 'x'));  // more than the buffer
    w.Commit();
  }
  EXPECT_EQ(fs::file_size(out), 4u + 200000u);
  EXPECT_FALSE(fs::exists(out + ".partial"));
  EXPECT_EQ(ReadTextFile(victim), "precious");
}

// Issue 19: --out /dev/null or a FIFO was replaced by a regular file.
TEST(AtomicFile, NonRegularDestinationsAreRefused) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  fs::create_directory(dir + "/sub");
  for (const std::string& target : {std::string("/dev/null"), fifo, dir + "/sub"}) {
    try {
      WriteFileAtomically(target, "x");
      ADD_FAILURE() << "wrote over " << target;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find(target + ": is a"), 0u) << msg;
      EXPECT_NE(msg.find("expected a regular file"), std::string::npos) << msg;
    }
  }
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_TRUE(fs::is_directory(dir + "/sub"));
  EXPECT_EQ(CountEntries(dir), 2u);
  EXPECT_EQ(CountEntries(dir + "/sub"), 0u);
}

// A symbolic link at the destination is replaced by the new file; its target is not written.
TEST(AtomicFile, SymlinkDestinationIsReplacedNotFollowed) {
  const std::string dir = testing::MakeTempDir("atomic");
  WriteTextFile(dir + "/victim", "precious");
  fs::create_symlink(dir + "/victim", dir + "/out");
  WriteFileAtomically(dir + "/out", "new");
  EXPECT_FALSE(fs::is_symlink(dir + "/out"));
  EXPECT_EQ(ReadTextFile(dir + "/out"), "new");
  EXPECT_EQ(ReadTextFile(dir + "/victim"), "precious");
}

TEST(AtomicFile, KeepsTheModeOfTheFileItReplaces) {
  const std::string dir = testing::MakeTempDir("atomic");
  const std::string path = dir + "/out";
  const mode_t old_mask = ::umask(027);
  WriteFileAtomically(path, "1");
  ::umask(old_mask);
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  WriteFileAtomically(path, "2");
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
}

}  // namespace
}  // namespace vsds
