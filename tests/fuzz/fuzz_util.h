#pragma once
// Shared by the libFuzzer targets of tests/fuzz (README.md there): the parsers under test read
// files, so each input is written to one scratch file per process and read back from there.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "common/error.h"

namespace vsds::fuzz {

// Writes the input to "<scratch dir>/input<extension>" (the same path every call) and returns it.
std::string WriteInput(const uint8_t* data, size_t size, const std::string& extension);

// Runs `parse` on one input. The contract of every vsds parser: it returns, or throws a
// vsds::Error (InputError for bad input) whose message is one non-empty line. Any other exception
// (a raw library exception, std::bad_alloc, std::out_of_range) or a message breaking that rule is
// a finding: abort() so that libFuzzer saves the input as a reproducer.
template <typename F>
void ExpectCleanOutcome(F parse) {
  try {
    parse();
  } catch (const vsds::Error& e) {
    const std::string msg = e.what();
    if (msg.empty() || msg.find('\n') != std::string::npos) {
      std::fprintf(stderr, "fuzz finding: malformed error message: '%s'\n", msg.c_str());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: exception outside the error policy: %s\n", e.what());
    std::abort();
  }
}

// The shared key of fuzz_udp_datagram and its seeds (make_seeds.cc): 32 bytes 0x00..0x1f.
inline std::vector<uint8_t> UdpFuzzKey() {
  std::vector<uint8_t> key(32);
  for (size_t i = 0; i < key.size(); ++i) key[i] = uint8_t(i);
  return key;
}

}  // namespace vsds::fuzz
