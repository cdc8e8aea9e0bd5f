#include "runtime/log_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

bool Exists(const std::string& p) { return access(p.c_str(), F_OK) == 0; }

// Splits the CSV into metadata, header and rows (the shape `vsds identify` expects).
struct ParsedLog {
  std::vector<std::string> comments;
  std::string header;
  std::vector<std::vector<std::string>> rows;
};
ParsedLog ParseLog(const std::string& path) {
  ParsedLog p;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') {
      p.comments.push_back(line);
    } else if (p.header.empty()) {
      p.header = line;
    } else {
      std::vector<std::string> cells;
      std::stringstream ss(line);
      std::string c;
      while (std::getline(ss, c, ',')) cells.push_back(c);
      p.rows.push_back(cells);
    }
  }
  return p;
}

size_t Columns(const std::string& header) {
  return size_t(std::count(header.begin(), header.end(), ',')) + 1;
}

// Issue 19: a link planted at the .partial name is replaced, never written through (its target
// keeps its content), and a metadata value cannot inject lines into the log.
TEST(LogWriter, NeverWritesThroughAPlantedLinkAndEscapesMetadata) {
  const std::string dir = vsds::testing::MakeTempDir("log_writer_link");
  const std::string path = dir + "/run.csv";
  const std::string victim = dir + "/victim.txt";
  { std::ofstream(victim) << "keep me\n"; }
  ASSERT_EQ(symlink(victim.c_str(), (path + ".partial").c_str()), 0);
  LogWriter w;
  w.Open(path, {{"scenario", "case1\n# fake: header\nt,u,y"}});
  const LogWriterSummary s = w.Close({});
  ASSERT_TRUE(s.closed_cleanly) << s.error;
  std::ifstream in(victim);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first, "keep me");
  const ParsedLog log = ParseLog(path);
  ASSERT_EQ(log.comments.size(), 1u);  // the newline is escaped, not a second metadata line
  EXPECT_EQ(log.comments[0], "# scenario: case1\\n# fake: header\\nt,u,y");
  EXPECT_EQ(log.header.rfind("t,sequence,", 0), 0u);
}

TEST(LogWriter, RefusesADirectoryAsTheLog) {
  const std::string dir = vsds::testing::MakeTempDir("log_writer_dir");
  LogWriter w;
  EXPECT_THROW(w.Open(dir, {}), InputError);
}

TEST(LogWriter, WritesPartialThenRenamesOnCleanClose) {
  const std::string dir = vsds::testing::MakeTempDir("log_writer");
  const std::string path = dir + "/run.csv";
  LogWriter w;
  w.Open(path, {{"config_hash", "abc"}, {"rate_hz", "10000"}});
  EXPECT_TRUE(Exists(path + ".partial"));
  EXPECT_FALSE(Exists(path));
  for (int i = 0; i < 1000; ++i) {
    LogRecord r;
    r.t_s = i * 1e-4;
    r.sequence = uint64_t(i);
    r.u_v[0] = 0.5;
    r.measured[1] = i == 500 ? std::nan("") : 1.25;
    ASSERT_TRUE(w.Push(r));
  }
  const LogWriterSummary s = w.Close({{"records_dropped", "0"}});
  EXPECT_TRUE(s.closed_cleanly) << s.error;
  EXPECT_EQ(s.records_written, 1000u);
  EXPECT_EQ(s.records_dropped, 0u);
  EXPECT_TRUE(Exists(path));
  EXPECT_FALSE(Exists(path + ".partial"));
  const ParsedLog log = ParseLog(path);
  ASSERT_EQ(log.rows.size(), 1000u);
  EXPECT_EQ(log.comments.front(), "# config_hash: abc");
  EXPECT_EQ(log.comments.back(), "# records_dropped: 0");
  EXPECT_EQ(log.header, LogHeader());
  for (const auto& row : log.rows) ASSERT_EQ(row.size(), Columns(log.header));
  EXPECT_EQ(log.rows[500][16], "nan");  // torque_nm column keeps the NaN visible
  EXPECT_EQ(log.rows[999][1], "999");
  EXPECT_DOUBLE_EQ(std::stod(log.rows[999][0]), 999 * 1e-4);  // shortest round-trip decimal
}

TEST(LogWriter, CountsDroppedRecordsWhenTheRingIsFull) {
  const std::string path = vsds::testing::MakeTempDir("log_drop") + "/run.csv";
  LogWriterOptions o;
  o.ring_capacity = 16;
  o.idle_sleep_us = 100000;  // the writer sleeps: the producer fills the ring
  LogWriter w(o);
  w.Open(path, {});
  uint64_t pushed = 0;
  for (int i = 0; i < 1000; ++i) {
    LogRecord r;
    r.sequence = uint64_t(i);
    pushed += w.Push(r) ? 1 : 0;
  }
  const LogWriterSummary s = w.Close({});
  EXPECT_TRUE(s.closed_cleanly);
  EXPECT_GT(s.records_dropped, 0u);
  EXPECT_EQ(s.records_written, pushed);
  EXPECT_EQ(s.records_written + s.records_dropped, 1000u);
}

TEST(LogWriter, AbandonedLogStaysPartial) {
  const std::string path = vsds::testing::MakeTempDir("log_abandon") + "/run.csv";
  {
    LogWriter w;
    w.Open(path, {});
    w.Push(LogRecord());
  }
  EXPECT_TRUE(Exists(path + ".partial"));
  EXPECT_FALSE(Exists(path));
}

TEST(LogWriter, UnwritableDirectoryIsInputError) {
  LogWriter w;
  EXPECT_THROW(w.Open("/nonexistent-dir/run.csv", {}), InputError);
}

}  // namespace
}  // namespace vsds::runtime
