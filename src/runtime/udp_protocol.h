#pragma once
// The vsds rig protocol (version 1): the runtime (client) and a rig I/O server exchange fixed-size
// UDP datagrams. Every datagram is
//
//   header (24 bytes) | payload (fixed size per type) | CRC-32 (4 bytes)
//
//   header:  u8[4] magic "VSDR" | u16 version (=1) | u16 type | u32 payload_bytes | u32 flags
//            | u64 packet_sequence
//   CRC-32 (zlib/IEEE 802.3 polynomial) over header and payload.
//
// All integers little-endian, doubles IEEE-754 binary64 little-endian. Types and payloads:
//   1 HELLO   client->server  24 B: f64 rate_hz, u64 client_nonce, u32 reserved, u32 reserved
//   2 COMMAND client->server  24 B: f64 u_plunge_v, f64 u_pitch_v, u32 flags (bit0 zero-output),
//   u32 0 3 SENSOR  server->client 112 B: u64 sample_sequence, f64 time_s, i64 enc_plunge, i64
//   enc_pitch,
//             f64 force_n, f64 torque_nm, u32 status (0 ok), u32 flags (bit0 has_truth),
//             f64 true_h_m, true_alpha_rad, true_h_dot_m_s, true_alpha_dot_rad_s, true_force_n,
//             true_torque_nm, u64 command_sequence (the COMMAND this sample follows; 0 after HELLO)
//   4 INFO    server->client  64 B: f64 plunge_m_per_count, f64 pitch_rad_per_count, f64 rate_hz,
//             u64 client_nonce (echo), char[32] rig name (NUL padded)
//   5 BYE     client->server  24 B: zeros (the server writes zero volts and ends the session)
// packet_sequence starts at 1 and increases by one per datagram a side sends in a session; a
// receiver drops any datagram whose sequence is not above the last one it accepted (replay,
// reorder) and counts a jump above +1 as lost datagrams. Anything else malformed (short, long, bad
// magic, wrong version, unknown type, payload length not the type's, bad CRC) is counted and
// dropped.
#include <cstddef>
#include <cstdint>

#include "runtime/rig_backend.h"

namespace vsds::runtime::udp {

constexpr uint16_t kProtocolVersion = 1;
constexpr size_t kHeaderBytes = 24;
constexpr size_t kCrcBytes = 4;
constexpr size_t kMaxDatagramBytes = 256;  // receive buffers; every valid datagram is smaller

enum class PacketType : uint16_t { kHello = 1, kCommand = 2, kSensor = 3, kInfo = 4, kBye = 5 };

// Payload size of a type (0 for unknown types).
size_t PayloadBytes(PacketType type) noexcept;
inline size_t DatagramBytes(PacketType type) noexcept {
  return kHeaderBytes + PayloadBytes(type) + kCrcBytes;
}

struct Hello {
  double rate_hz = 0;
  uint64_t client_nonce = 0;
};
struct Command {
  double u_v[2] = {0, 0};
  uint32_t flags = 0;
};
struct Sensor {
  SensorFrame frame;
  uint32_t status = 0;
  uint64_t command_sequence = 0;
};
struct Info {
  double plunge_m_per_count = 0;
  double pitch_rad_per_count = 0;
  double rate_hz = 0;
  uint64_t client_nonce = 0;
  char rig_name[32] = {0};
};

// Receive-side counters (what was dropped and why).
struct PacketCounters {
  uint64_t accepted = 0;
  uint64_t short_packets = 0;  // shorter than a header + CRC, or than its type's size
  uint64_t long_packets = 0;   // longer than its type's size
  uint64_t bad_magic = 0;
  uint64_t bad_version = 0;
  uint64_t bad_type = 0;  // unknown type, or a type this side does not accept
  uint64_t bad_crc = 0;
  uint64_t replayed = 0;  // sequence not above the last accepted
  uint64_t lost = 0;      // sum of sequence jumps above +1
  uint64_t malformed() const noexcept {
    return short_packets + long_packets + bad_magic + bad_version + bad_type + bad_crc;
  }
};

// Encoders write exactly DatagramBytes(type) bytes into `out` (which must hold that many) and
// return the count. Real-time safe.
size_t EncodeHello(uint64_t sequence, const Hello& m, uint8_t* out) noexcept;
size_t EncodeCommand(uint64_t sequence, const Command& m, uint8_t* out) noexcept;
size_t EncodeSensor(uint64_t sequence, const Sensor& m, uint8_t* out) noexcept;
size_t EncodeInfo(uint64_t sequence, const Info& m, uint8_t* out) noexcept;
size_t EncodeBye(uint64_t sequence, uint8_t* out) noexcept;

// Validates framing (length, magic, version, type, CRC). On success stores the type and sequence
// and returns true; otherwise bumps the matching counter and returns false. Real-time safe.
bool ValidateDatagram(const uint8_t* data, size_t size, PacketType* type, uint64_t* sequence,
                      PacketCounters* counters) noexcept;

// Sequence check for an already validated datagram: false (and counted as replayed) when not above
// *last_accepted; counts jumps as lost; updates *last_accepted and `accepted`.
bool AcceptSequence(uint64_t sequence, uint64_t* last_accepted, PacketCounters* counters) noexcept;

// Payload decoders for validated datagrams of the matching type.
void DecodeHello(const uint8_t* data, Hello* m) noexcept;
void DecodeCommand(const uint8_t* data, Command* m) noexcept;
void DecodeSensor(const uint8_t* data, Sensor* m) noexcept;
void DecodeInfo(const uint8_t* data, Info* m) noexcept;

}  // namespace vsds::runtime::udp
