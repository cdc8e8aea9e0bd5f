#pragma once
#include <string>

#include "common/json_io.h"

namespace vsds {

// SHA-256 of `data` as 64 lowercase hex digits (OpenSSL libcrypto).
std::string Sha256Hex(const std::string& data);

// Content hash of a JSON document: SHA-256 of its compact dump with `exclude_key` (e.g.
// "content_hash") removed from the top-level object. nlohmann::json objects keep keys sorted, so
// the dump is canonical for a given content.
std::string JsonContentHash(const Json& j, const std::string& exclude_key);

}  // namespace vsds
