#pragma once
// The shared key of the UDP rig tests: a fixed 32-byte key, and its key file (0600) for the APIs
// that read one.
#include <sys/stat.h>

#include <cstdint>
#include <string>
#include <vector>

#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::runtime::testing {

inline std::vector<uint8_t> TestKey(uint8_t salt = 0) {
  std::vector<uint8_t> k(32);
  for (size_t i = 0; i < k.size(); ++i) k[i] = uint8_t(0xA5 ^ (7 * i) ^ salt);
  return k;
}

// Writes TestKey(salt) as hex to a fresh file readable by its owner only; returns the path.
inline std::string WriteTestKeyFile(uint8_t salt = 0) {
  static const char* kHex = "0123456789abcdef";
  std::string text;
  for (uint8_t b : TestKey(salt)) {
    text += kHex[b >> 4];
    text += kHex[b & 15];
  }
  const std::string path = vsds::testing::MakeProgramTempDir("rig_key") + "/rig.key";
  vsds::testing::WriteTextFile(path, text + "\n");
  chmod(path.c_str(), 0600);
  return path;
}

}  // namespace vsds::runtime::testing
