#include "testing/test_paths.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>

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

std::string MakeTempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = tag;
  if (info != nullptr) name += std::string("_") + info->test_suite_name() + "_" + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const std::filesystem::path dir =
      std::filesystem::path(VSDS_TEST_TMP_DIR) /
      (name + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace vsds::testing
