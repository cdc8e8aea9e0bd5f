#pragma once
// Runs the built vsds binary as a user would and captures its exit status, stdout and stderr.
#include <string>
#include <vector>

namespace vsds::testing {

struct CliResult {
  int exit_status = -1;
  std::string out;
  std::string err;
};

// Runs `vsds args...` (no shell interpretation of args).
CliResult RunVsds(const std::vector<std::string>& args);

// Writes `content` to `path` (test fixtures).
void WriteTextFile(const std::string& path, const std::string& content);
std::string ReadTextFile(const std::string& path);

}  // namespace vsds::testing
