#pragma once
// The vsds rig protocol (version 3): the runtime (client) and a rig I/O server exchange fixed-size
// UDP datagrams, each authenticated with the pair's shared key. Every datagram is
//
//   header (40 bytes) | payload (fixed size per type) | CRC-32 (4 bytes) | HMAC-SHA256 (32 bytes)
//
//   header:  u8[4] magic "VSDR" | u16 version (=3) | u16 type | u32 payload_bytes | u32 flags (0)
//            | u64 packet_sequence | u64 client_nonce | u64 server_nonce
//   CRC-32 (zlib/IEEE 802.3 polynomial) over header and payload: tells transmission damage apart
//   from forgery in the counters (anyone can compute a CRC, so it authenticates nothing).
//   HMAC-SHA256 (RFC 2104) with the pair's key over header and payload, i.e. over the datagram,
//   the session nonce (client_nonce, server_nonce) and the packet sequence.
//
// All integers little-endian, doubles IEEE-754 binary64 little-endian. Types and payloads:
//   1 HELLO   client->server  24 B: f64 rate_hz, f64 voltage_limit_plunge_v, f64
//   voltage_limit_pitch_v
//             (header: the client's fresh nonce, server_nonce 0)
//   2 COMMAND client->server  24 B: f64 u_plunge_v, f64 u_pitch_v, u32 flags (bit0 zero-output,
//             bit1 brake, bit2 tunnel stop), u32 0
//   3 SENSOR  server->client 120 B: u64 sample_sequence, f64 time_s, i64 enc_plunge, i64
//             enc_pitch, f64 force_n, f64 torque_nm, u32 status (0 ok, 1 rig I/O error, 2 command
//             refused), u32 flags (bit0 has_truth, bit1 has airspeed), f64 true_h_m,
//             true_alpha_rad, true_h_dot_m_s, true_alpha_dot_rad_s, true_force_n, true_torque_nm,
//             u64 command_sequence, f64 airspeed_mps
//   4 INFO    server->client  64 B: f64 plunge_m_per_count, f64 pitch_rad_per_count, f64 rate_hz,
//             f64 command_timeout_s, char[32] rig name (NUL padded)
//             (header: the client's nonce and the server's fresh nonce: the session)
//   5 BYE     client->server  24 B: zeros (the server writes zero volts and ends the session)
//
// A receiver checks, in this order: framing (length, magic, version, type, payload length), CRC,
// HMAC (a datagram not signed with the pair's key is "unauthenticated"), the session nonce (an
// authentic datagram of another session is "cross-session"), then the packet sequence: each side
// numbers its datagrams from 1 per session, a sequence not above the last accepted one is
// "replayed", a jump above +1 counts the skipped datagrams as lost. Only authentic datagrams of the
// session ever advance the sequence window, so a forged 2^64-1 cannot lock the client out.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/rig_backend.h"

namespace vsds::runtime::udp {

constexpr uint16_t kProtocolVersion = 3;
constexpr size_t kHeaderBytes = 40;
constexpr size_t kCrcBytes = 4;
constexpr size_t kMacBytes = 32;
constexpr size_t kTrailerBytes = kCrcBytes + kMacBytes;
constexpr size_t kMaxDatagramBytes = 256;  // receive buffers; every valid datagram is smaller

enum class PacketType : uint16_t { kHello = 1, kCommand = 2, kSensor = 3, kInfo = 4, kBye = 5 };

// SENSOR status words.
constexpr uint32_t kStatusOk = 0;
constexpr uint32_t kStatusRigError = 1;        // the served rig's Read/Write failed
constexpr uint32_t kStatusCommandRefused = 2;  // out of range or non-finite: zero volts applied

// Payload size of a type (0 for unknown types).
size_t PayloadBytes(PacketType type) noexcept;
inline size_t DatagramBytes(PacketType type) noexcept {
  return kHeaderBytes + PayloadBytes(type) + kTrailerBytes;
}

// The session a datagram belongs to: the client's nonce from its HELLO and the server's from its
// INFO (0 in the HELLO itself). Nonces are random and never 0.
struct SessionNonce {
  uint64_t client = 0;
  uint64_t server = 0;
  bool operator==(const SessionNonce& o) const { return client == o.client && server == o.server; }
  bool operator!=(const SessionNonce& o) const { return !(*this == o); }
};
// A random nonce from OpenSSL's CSPRNG (never 0). NOT real-time.
uint64_t RandomNonce();

// The pair's shared key, read from a file the user names: one line of hexadecimal digits, at
// least 32 of them (16 bytes; 64 digits = 32 bytes recommended: `openssl rand -hex 32 > rig.key`),
// surrounding whitespace ignored. InputError naming the file and what was expected. *warning (may
// be null) receives a note when the file is readable by group or others.
std::vector<uint8_t> LoadKeyFile(const std::string& path, std::string* warning);

// HMAC-SHA256 with a fixed key (RFC 2104 over OpenSSL's SHA-256). Real-time safe: the padded key
// blocks are hashed once here; each Mac() copies those two SHA-256 states and hashes the message,
// with no allocation (OpenSSL 3's EVP_MAC and EVP_MD_CTX reinit/copy paths allocate on every call).
// Checked against OpenSSL's HMAC() and the RFC 4231 vectors (tests/runtime/udp_auth_test.cc).
class Authenticator {
 public:
  Authenticator() = default;  // no key: Valid() false, Verify() always false
  explicit Authenticator(const std::vector<uint8_t>& key);
  bool Valid() const noexcept { return valid_; }
  void Mac(const uint8_t* data, size_t n, uint8_t out[kMacBytes]) const noexcept;
  // Constant-time comparison of Mac(data, n) with `mac`.
  bool Verify(const uint8_t* data, size_t n, const uint8_t* mac) const noexcept;

 private:
  bool valid_ = false;
  // Two SHA256_CTX (inner and outer state after the padded key block), stored opaque so this
  // header does not pull in OpenSSL; the .cc checks the size.
  alignas(16) unsigned char inner_[128] = {0};
  alignas(16) unsigned char outer_[128] = {0};
};

struct Hello {
  double rate_hz = 0;
  double voltage_limit_v[2] = {0, 0};  // the client's own limits: the server refuses beyond them
};
constexpr uint32_t kCommandZeroOutput = 1u;
constexpr uint32_t kCommandBrake = 2u;
constexpr uint32_t kCommandTunnelStop = 4u;
struct Command {
  double u_v[2] = {0, 0};
  uint32_t flags = 0;  // kCommand* bits
};
struct Sensor {
  SensorFrame frame;
  uint32_t status = kStatusOk;
  uint64_t command_sequence = 0;
};
struct Info {
  double plunge_m_per_count = 0;
  double pitch_rad_per_count = 0;
  double rate_hz = 0;
  double command_timeout_s = 0;  // the server zeroes its outputs after this long without a command
  char rig_name[32] = {0};
};

// What the header of a framed, authenticated datagram says.
struct Header {
  PacketType type = PacketType::kHello;
  uint64_t sequence = 0;
  SessionNonce session;
};

// Receive-side counters (what was dropped and why).
struct PacketCounters {
  uint64_t accepted = 0;
  uint64_t short_packets = 0;  // shorter than a header + trailer, or than its type's size
  uint64_t long_packets = 0;   // longer than its type's size
  uint64_t bad_magic = 0;
  uint64_t bad_version = 0;       // another protocol version (see last_bad_version)
  uint64_t bad_type = 0;          // unknown type, or a type this side does not accept
  uint64_t bad_crc = 0;           // damaged in transit
  uint64_t unauthenticated = 0;   // intact but not signed with the pair's key (forged, wrong key)
  uint64_t cross_session = 0;     // authentic, but of another (earlier) session
  uint64_t replayed = 0;          // authentic, this session, sequence not above the last accepted
  uint64_t lost = 0;              // sum of sequence jumps above +1
  uint16_t last_bad_version = 0;  // the version field of the last bad_version datagram
  uint64_t malformed() const noexcept {
    return short_packets + long_packets + bad_magic + bad_version + bad_type + bad_crc;
  }
  // Every datagram dropped before reaching the loop, for any reason.
  uint64_t rejected() const noexcept {
    return malformed() + unauthenticated + cross_session + replayed;
  }
};

// Encoders write exactly DatagramBytes(type) bytes into `out` (which must hold that many), signed
// with `auth`, and return the count. Real-time safe.
size_t EncodeHello(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                   const Hello& m, uint8_t* out) noexcept;
size_t EncodeCommand(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                     const Command& m, uint8_t* out) noexcept;
size_t EncodeSensor(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                    const Sensor& m, uint8_t* out) noexcept;
size_t EncodeInfo(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                  const Info& m, uint8_t* out) noexcept;
size_t EncodeBye(const Authenticator& auth, const SessionNonce& session, uint64_t sequence,
                 uint8_t* out) noexcept;

// Validates framing (length, magic, version, type, CRC) and the HMAC. On success stores the header
// and returns true; otherwise bumps the matching counter and returns false. Real-time safe.
bool ValidateDatagram(const Authenticator& auth, const uint8_t* data, size_t size, Header* header,
                      PacketCounters* counters) noexcept;

// Session and sequence check for an authentic datagram: false (counted as cross_session) when its
// session is not `session`, false (counted as replayed) when its sequence is not above
// *last_accepted; counts jumps as lost; updates *last_accepted and `accepted`.
bool AcceptInSession(const Header& header, const SessionNonce& session, uint64_t* last_accepted,
                     PacketCounters* counters) noexcept;

// Payload decoders for validated datagrams of the matching type.
void DecodeHello(const uint8_t* data, Hello* m) noexcept;
void DecodeCommand(const uint8_t* data, Command* m) noexcept;
void DecodeSensor(const uint8_t* data, Sensor* m) noexcept;
void DecodeInfo(const uint8_t* data, Info* m) noexcept;

}  // namespace vsds::runtime::udp
