#include "testing/test_paths.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <vector>

namespace vsds::testing {

std::string SharedDir() {
  const char* env = std::getenv("VSDS_SHARED_DIR");
  const std::string dir = (env != nullptr && *env != '\0') ? env : VSDS_SHARED_DIR;
  struct stat st {};
  if (::stat((dir + "/data/benchmarks").c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return "";
  return dir;
}

std::string BenchmarkData(const std::string& file) {
  const std::string dir = SharedDir();
  return dir.empty() ? "" : dir + "/data/benchmarks/" + file;
}

std::string SourceDir() { return VSDS_SOURCE_DIR; }

namespace {

// The folders made so far: the running test's, and the program's (made outside a test or by
// MakeProgramTempDir). Tests may make folders from several threads.
struct TempDirRegistry {
  std::mutex mutex;
  std::vector<std::filesystem::path> test, program;
};
TempDirRegistry& Registry() {
  static TempDirRegistry r;
  return r;
}

bool KeepEveryFolder() {
  const char* env = std::getenv("VSDS_KEEP_TEST_TMP");
  return env != nullptr && *env != '\0' && std::string(env) != "0";
}

void RemoveAll(std::vector<std::filesystem::path>* dirs) {
  if (!KeepEveryFolder()) {
    std::error_code ec;
    for (const auto& d : *dirs) std::filesystem::remove_all(d, ec);
  }
  dirs->clear();
}

// A passing test's folders go when it ends (a demo test leaves ~1.8 GB of logs; a whole suite
// run, twice in CI with the sanitizer stage, had filled a nearly full disk and failed a log
// write); a failing test keeps them. The program's go when every test passed.
class TempDirCleaner : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& info) override {
    TempDirRegistry& r = Registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    if (info.result()->Failed()) {
      r.test.clear();
    } else {
      RemoveAll(&r.test);
    }
  }
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override {
    TempDirRegistry& r = Registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    if (unit.Passed()) RemoveAll(&r.program);
  }
};

enum class Scope { kTest, kProgram };

std::string MakeDir(const std::string& tag, Scope scope) {
  static std::atomic<int> counter{0};
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = tag;
  if (info != nullptr) name += std::string("_") + info->test_suite_name() + "_" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const std::filesystem::path root(VSDS_TEST_TMP_DIR);
  const std::string mine = name + "_" + std::to_string(::getpid()) + "_";
  // Earlier runs of the same test (other processes: one test never runs twice at once) are
  // removed, so the folder holds one run per test, not one per run: a demo test leaves ~1.5 GB of
  // logs, and repeated suites had filled a 250 GB disk. Only inside a test: a suite fixture's
  // SetUpTestSuite (no current test) names its folder by the tag alone, and CTest runs that
  // suite's tests in parallel processes that each set it up.
  std::error_code ec;
  if (info != nullptr && std::filesystem::is_directory(root, ec)) {
    for (const auto& e : std::filesystem::directory_iterator(root, ec)) {
      const std::string n = e.path().filename().string();
      if (n.rfind(name + "_", 0) == 0 && n.rfind(mine, 0) != 0) {
        // Exactly "<pid>_<k>": not another test whose name extends this one ("Case" / "Case_1").
        const std::string rest = n.substr(name.size() + 1);
        const size_t us = rest.find('_');
        const auto digits = [](const std::string& t) {
          return !t.empty() && std::all_of(t.begin(), t.end(),
                                           [](unsigned char c) { return std::isdigit(c) != 0; });
        };
        if (us != std::string::npos && digits(rest.substr(0, us)) && digits(rest.substr(us + 1))) {
          std::filesystem::remove_all(e.path(), ec);
        }
      }
    }
  }
  const std::filesystem::path dir = root / (mine + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  TempDirRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  (scope == Scope::kTest && info != nullptr ? r.test : r.program).push_back(dir);
  return dir.string();
}

}  // namespace

std::string MakeTempDir(const std::string& tag) { return MakeDir(tag, Scope::kTest); }

std::string MakeProgramTempDir(const std::string& tag) { return MakeDir(tag, Scope::kProgram); }

void InstallTempDirCleanup() {
  // GoogleTest owns and deletes the listener.
  ::testing::UnitTest::GetInstance()->listeners().Append(new TempDirCleaner);
}

}  // namespace vsds::testing
