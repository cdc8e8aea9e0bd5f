#include "runtime/udp_protocol.h"

// The low-level SHA-256 calls are deprecated in OpenSSL 3 in favour of EVP, whose per-message
// paths allocate (see Authenticator in the header); they remain supported throughout 3.x.
#define OPENSSL_SUPPRESS_DEPRECATED
#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <openssl/sha.h>
#include <sys/stat.h>
#include <zlib.h>

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/error.h"

namespace vsds::runtime::udp {

namespace {
constexpr uint8_t kMagic[4] = {'V', 'S', 'D', 'R'};

void PutU16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v);
  p[1] = uint8_t(v >> 8);
}
void PutU32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
void PutU64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = uint8_t(v >> (8 * i));
}
void PutF64(uint8_t* p, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  PutU64(p, bits);
}
uint16_t GetU16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
uint32_t GetU32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint64_t GetU64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
double GetF64(const uint8_t* p) {
  const uint64_t bits = GetU64(p);
  double v;
  std::memcpy(&v, &bits, 8);
  return v;
}

uint32_t Crc32(const uint8_t* data, size_t n) {
  return uint32_t(crc32(crc32(0L, Z_NULL, 0), data, uInt(n)));
}

// Writes header, CRC and HMAC around a payload already placed at out + kHeaderBytes.
size_t Frame(const Authenticator& auth, PacketType type, const SessionNonce& session,
             uint64_t sequence, uint8_t* out) {
  const size_t payload = PayloadBytes(type);
  std::memcpy(out, kMagic, 4);
  PutU16(out + 4, kProtocolVersion);
  PutU16(out + 6, uint16_t(type));
  PutU32(out + 8, uint32_t(payload));
  PutU32(out + 12, 0);
  PutU64(out + 16, sequence);
  PutU64(out + 24, session.client);
  PutU64(out + 32, session.server);
  const size_t body = kHeaderBytes + payload;
  PutU32(out + body, Crc32(out, body));
  auth.Mac(out, body, out + body + kCrcBytes);
  return body + kTrailerBytes;
}
}  // namespace

uint64_t RandomNonce() {
  uint64_t v = 0;
  while (v == 0) {
    unsigned char b[8];
    VSDS_CHECK(RAND_bytes(b, 8) == 1, "RAND_bytes failed: no entropy for a session nonce");
    std::memcpy(&v, b, 8);
  }
  return v;
}

std::vector<uint8_t> LoadKeyFile(const std::string& path, std::string* warning) {
  std::ifstream in(path);
  if (!in) throw InputError("rig key " + path + ": cannot read the file");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  size_t b = 0, e = text.size();
  while (b < e && std::isspace(static_cast<unsigned char>(text[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(text[e - 1]))) --e;
  text = text.substr(b, e - b);
  const auto expected = [&](const std::string& what) {
    return InputError("rig key " + path + ": " + what +
                      "; expected one line of at least 32 hexadecimal digits (e.g. `openssl rand "
                      "-hex 32 > " +
                      path + "`)");
  };
  if (text.size() < 32) throw expected(std::to_string(text.size()) + " characters");
  if (text.size() % 2 != 0) throw expected("an odd number of hexadecimal digits");
  std::vector<uint8_t> key;
  for (size_t i = 0; i < text.size(); i += 2) {
    if (!std::isxdigit(static_cast<unsigned char>(text[i])) ||
        !std::isxdigit(static_cast<unsigned char>(text[i + 1]))) {
      throw expected("character " + std::to_string(i + 1) + " is not a hexadecimal digit");
    }
    key.push_back(uint8_t(std::stoi(text.substr(i, 2), nullptr, 16)));
  }
  struct stat st {};
  if (warning != nullptr && stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
    *warning = "rig key " + path + " is readable by group or others (chmod 600 " + path + ")";
  }
  return key;
}

Authenticator::Authenticator(const std::vector<uint8_t>& key) {
  static_assert(sizeof(SHA256_CTX) <= sizeof(inner_), "SHA256_CTX does not fit");
  // RFC 2104: a key longer than the 64-byte block is hashed first; then zero-padded to a block.
  uint8_t block[SHA256_CBLOCK] = {0};
  if (key.size() > SHA256_CBLOCK) {
    SHA256(key.data(), key.size(), block);
  } else if (!key.empty()) {
    std::memcpy(block, key.data(), key.size());
  }
  uint8_t ipad[SHA256_CBLOCK], opad[SHA256_CBLOCK];
  for (size_t i = 0; i < SHA256_CBLOCK; ++i) {
    ipad[i] = block[i] ^ 0x36;
    opad[i] = block[i] ^ 0x5c;
  }
  SHA256_CTX inner, outer;
  SHA256_Init(&inner);
  SHA256_Update(&inner, ipad, sizeof(ipad));
  SHA256_Init(&outer);
  SHA256_Update(&outer, opad, sizeof(opad));
  std::memcpy(inner_, &inner, sizeof(inner));
  std::memcpy(outer_, &outer, sizeof(outer));
  OPENSSL_cleanse(block, sizeof(block));
  OPENSSL_cleanse(ipad, sizeof(ipad));
  OPENSSL_cleanse(opad, sizeof(opad));
  valid_ = !key.empty();
}

void Authenticator::Mac(const uint8_t* data, size_t n, uint8_t out[kMacBytes]) const noexcept {
  SHA256_CTX c;
  uint8_t inner_digest[SHA256_DIGEST_LENGTH];
  std::memcpy(&c, inner_, sizeof(c));
  SHA256_Update(&c, data, n);
  SHA256_Final(inner_digest, &c);
  std::memcpy(&c, outer_, sizeof(c));
  SHA256_Update(&c, inner_digest, sizeof(inner_digest));
  SHA256_Final(out, &c);
}

bool Authenticator::Verify(const uint8_t* data, size_t n, const uint8_t* mac) const noexcept {
  if (!valid_) return false;
  uint8_t expected[kMacBytes];
  Mac(data, n, expected);
  return CRYPTO_memcmp(expected, mac, kMacBytes) == 0;
}

size_t PayloadBytes(PacketType type) noexcept {
  switch (type) {
    case PacketType::kHello:
      return 24;
    case PacketType::kCommand:
      return 24;
    case PacketType::kSensor:
      return 120;
    case PacketType::kInfo:
      return 64;
    case PacketType::kBye:
      return 24;
  }
  return 0;
}

size_t EncodeHello(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                   const Hello& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  PutF64(p, m.rate_hz);
  PutF64(p + 8, m.voltage_limit_v[0]);
  PutF64(p + 16, m.voltage_limit_v[1]);
  return Frame(auth, PacketType::kHello, session, sequence, out);
}

size_t EncodeCommand(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                     const Command& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  PutF64(p, m.u_v[0]);
  PutF64(p + 8, m.u_v[1]);
  PutU32(p + 16, m.flags);
  PutU32(p + 20, 0);
  return Frame(auth, PacketType::kCommand, session, sequence, out);
}

size_t EncodeSensor(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                    const Sensor& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  const SensorFrame& f = m.frame;
  PutU64(p, f.sequence);
  PutF64(p + 8, f.time_s);
  PutU64(p + 16, uint64_t(f.encoder_counts[0]));
  PutU64(p + 24, uint64_t(f.encoder_counts[1]));
  PutF64(p + 32, f.force_n);
  PutF64(p + 40, f.torque_nm);
  PutU32(p + 48, m.status);
  PutU32(p + 52, (f.has_truth ? 1u : 0u) | (std::isnan(f.airspeed_mps) ? 0u : 2u));
  PutF64(p + 56, f.truth_h_m);
  PutF64(p + 64, f.truth_alpha_rad);
  PutF64(p + 72, f.truth_h_dot_m_s);
  PutF64(p + 80, f.truth_alpha_dot_rad_s);
  PutF64(p + 88, f.truth_force_n);
  PutF64(p + 96, f.truth_torque_nm);
  PutU64(p + 104, m.command_sequence);
  PutF64(p + 112, f.airspeed_mps);
  return Frame(auth, PacketType::kSensor, session, sequence, out);
}

size_t EncodeInfo(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                  const Info& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  PutF64(p, m.plunge_m_per_count);
  PutF64(p + 8, m.pitch_rad_per_count);
  PutF64(p + 16, m.rate_hz);
  PutF64(p + 24, m.command_timeout_s);
  std::memcpy(p + 32, m.rig_name, 32);
  p[63] = 0;
  return Frame(auth, PacketType::kInfo, session, sequence, out);
}

size_t EncodeBye(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                 uint8_t* out) noexcept {
  std::memset(out + kHeaderBytes, 0, PayloadBytes(PacketType::kBye));
  return Frame(auth, PacketType::kBye, session, sequence, out);
}

bool ValidateDatagram(const Authenticator& auth, const uint8_t* data, size_t size, Header* header,
                      PacketCounters* c) noexcept {
  if (size < kHeaderBytes + kTrailerBytes) {
    ++c->short_packets;
    return false;
  }
  if (std::memcmp(data, kMagic, 4) != 0) {
    ++c->bad_magic;
    return false;
  }
  const uint16_t version = GetU16(data + 4);
  if (version != kProtocolVersion) {
    ++c->bad_version;
    c->last_bad_version = version;
    return false;
  }
  const auto t = PacketType(GetU16(data + 6));
  const size_t payload = PayloadBytes(t);
  if (payload == 0) {
    ++c->bad_type;
    return false;
  }
  const size_t body = kHeaderBytes + payload;
  const size_t expected = body + kTrailerBytes;
  if (size < expected) {
    ++c->short_packets;
    return false;
  }
  if (size > expected) {
    ++c->long_packets;
    return false;
  }
  if (GetU32(data + 8) != payload) {
    ++c->bad_type;
    return false;
  }
  if (GetU32(data + body) != Crc32(data, body)) {
    ++c->bad_crc;
    return false;
  }
  if (!auth.Verify(data, body, data + body + kCrcBytes)) {
    ++c->unauthenticated;
    return false;
  }
  header->type = t;
  header->sequence = GetU64(data + 16);
  header->session.client = GetU64(data + 24);
  header->session.server = GetU64(data + 32);
  return true;
}

bool AcceptInSession(const Header& header, const SessionNonce& session, uint64_t* last_accepted,
                     PacketCounters* c) noexcept {
  if (header.session != session) {
    ++c->cross_session;
    return false;
  }
  if (header.sequence <= *last_accepted) {
    ++c->replayed;
    return false;
  }
  c->lost += header.sequence - *last_accepted - 1;
  *last_accepted = header.sequence;
  ++c->accepted;
  return true;
}

void DecodeHello(const uint8_t* data, Hello* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  m->rate_hz = GetF64(p);
  m->voltage_limit_v[0] = GetF64(p + 8);
  m->voltage_limit_v[1] = GetF64(p + 16);
}

void DecodeCommand(const uint8_t* data, Command* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  m->u_v[0] = GetF64(p);
  m->u_v[1] = GetF64(p + 8);
  m->flags = GetU32(p + 16);
}

void DecodeSensor(const uint8_t* data, Sensor* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  SensorFrame& f = m->frame;
  f.sequence = GetU64(p);
  f.time_s = GetF64(p + 8);
  f.encoder_counts[0] = int64_t(GetU64(p + 16));
  f.encoder_counts[1] = int64_t(GetU64(p + 24));
  f.force_n = GetF64(p + 32);
  f.torque_nm = GetF64(p + 40);
  m->status = GetU32(p + 48);
  const uint32_t flags = GetU32(p + 52);
  f.has_truth = (flags & 1u) != 0;
  f.truth_h_m = GetF64(p + 56);
  f.truth_alpha_rad = GetF64(p + 64);
  f.truth_h_dot_m_s = GetF64(p + 72);
  f.truth_alpha_dot_rad_s = GetF64(p + 80);
  f.truth_force_n = GetF64(p + 88);
  f.truth_torque_nm = GetF64(p + 96);
  m->command_sequence = GetU64(p + 104);
  f.airspeed_mps = (flags & 2u) != 0 ? GetF64(p + 112) : std::numeric_limits<double>::quiet_NaN();
}

void DecodeInfo(const uint8_t* data, Info* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  m->plunge_m_per_count = GetF64(p);
  m->pitch_rad_per_count = GetF64(p + 8);
  m->rate_hz = GetF64(p + 16);
  m->command_timeout_s = GetF64(p + 24);
  std::memcpy(m->rig_name, p + 32, 32);
  m->rig_name[31] = 0;
}

}  // namespace vsds::runtime::udp
