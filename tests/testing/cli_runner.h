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

// Where vsds' standard output goes: captured into CliResult::out, a pipe whose reader has already
// quit (`vsds ... | head -1` after head exits; SIGPIPE at its default disposition in vsds), or
// /dev/full (every write fails with ENOSPC, as on a full disk).
enum class StandardOutput { kCaptured, kClosedPipe, kFullDevice };

// Runs `vsds args...` (no shell interpretation of args).
CliResult RunVsds(const std::vector<std::string>& args,
                  StandardOutput stdout_to = StandardOutput::kCaptured);

// Writes `content` to `path` (test fixtures).
void WriteTextFile(const std::string& path, const std::string& content);
std::string ReadTextFile(const std::string& path);

}  // namespace vsds::testing
