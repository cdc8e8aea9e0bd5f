#include "common/hash.h"

#include <openssl/evp.h>

#include "common/error.h"

namespace vsds {

std::string Sha256Hex(const std::string& data) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  const int ok = EVP_Digest(data.data(), data.size(), digest, &len, EVP_sha256(), nullptr);
  VSDS_CHECK(ok == 1 && len == 32, "EVP_Digest(SHA-256) failed");
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(64);
  for (unsigned int i = 0; i < len; ++i) {
    out.push_back(hex[digest[i] >> 4]);
    out.push_back(hex[digest[i] & 15]);
  }
  return out;
}

std::string JsonContentHash(const Json& j, const std::string& exclude_key) {
  if (!j.is_object() || !j.contains(exclude_key)) return Sha256Hex(j.dump());
  Json copy = j;
  copy.erase(exclude_key);
  return Sha256Hex(copy.dump());
}

}  // namespace vsds
