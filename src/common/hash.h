#pragma once
#include <cstdint>
#include <string>

#include "common/json_io.h"

namespace vsds {

// splitmix64's output function (Steele, Lea & Flood 2014): a bijection of 64-bit words that
// scatters neighbouring inputs over the whole range (seeds derived from seeds, the rig's noise).
constexpr uint64_t SplitMix64Finalize(uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// SHA-256 of `data` as 64 lowercase hex digits (OpenSSL libcrypto).
std::string Sha256Hex(const std::string& data);

// Content hash of a JSON document: SHA-256 of its compact dump with `exclude_key` (e.g.
// "content_hash") removed from the top-level object. nlohmann::json objects keep keys sorted, so
// the dump is canonical for a given content.
std::string JsonContentHash(const Json& j, const std::string& exclude_key);

}  // namespace vsds
