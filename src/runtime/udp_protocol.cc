#include "runtime/udp_protocol.h"

#include <zlib.h>

#include <cstring>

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

// Writes header and CRC around a payload already placed at out + kHeaderBytes.
size_t Frame(PacketType type, uint64_t sequence, uint8_t* out) {
  const size_t payload = PayloadBytes(type);
  std::memcpy(out, kMagic, 4);
  PutU16(out + 4, kProtocolVersion);
  PutU16(out + 6, uint16_t(type));
  PutU32(out + 8, uint32_t(payload));
  PutU32(out + 12, 0);
  PutU64(out + 16, sequence);
  PutU32(out + kHeaderBytes + payload, Crc32(out, kHeaderBytes + payload));
  return kHeaderBytes + payload + kCrcBytes;
}
}  // namespace

size_t PayloadBytes(PacketType type) noexcept {
  switch (type) {
    case PacketType::kHello:
      return 24;
    case PacketType::kCommand:
      return 24;
    case PacketType::kSensor:
      return 112;
    case PacketType::kInfo:
      return 64;
    case PacketType::kBye:
      return 24;
  }
  return 0;
}

size_t EncodeHello(uint64_t sequence, const Hello& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  std::memset(p, 0, PayloadBytes(PacketType::kHello));
  PutF64(p, m.rate_hz);
  PutU64(p + 8, m.client_nonce);
  return Frame(PacketType::kHello, sequence, out);
}

size_t EncodeCommand(uint64_t sequence, const Command& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  PutF64(p, m.u_v[0]);
  PutF64(p + 8, m.u_v[1]);
  PutU32(p + 16, m.flags);
  PutU32(p + 20, 0);
  return Frame(PacketType::kCommand, sequence, out);
}

size_t EncodeSensor(uint64_t sequence, const Sensor& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  const SensorFrame& f = m.frame;
  PutU64(p, f.sequence);
  PutF64(p + 8, f.time_s);
  PutU64(p + 16, uint64_t(f.encoder_counts[0]));
  PutU64(p + 24, uint64_t(f.encoder_counts[1]));
  PutF64(p + 32, f.force_n);
  PutF64(p + 40, f.torque_nm);
  PutU32(p + 48, m.status);
  PutU32(p + 52, f.has_truth ? 1u : 0u);
  PutF64(p + 56, f.truth_h_m);
  PutF64(p + 64, f.truth_alpha_rad);
  PutF64(p + 72, f.truth_h_dot_m_s);
  PutF64(p + 80, f.truth_alpha_dot_rad_s);
  PutF64(p + 88, f.truth_force_n);
  PutF64(p + 96, f.truth_torque_nm);
  PutU64(p + 104, m.command_sequence);
  return Frame(PacketType::kSensor, sequence, out);
}

size_t EncodeInfo(uint64_t sequence, const Info& m, uint8_t* out) noexcept {
  uint8_t* p = out + kHeaderBytes;
  PutF64(p, m.plunge_m_per_count);
  PutF64(p + 8, m.pitch_rad_per_count);
  PutF64(p + 16, m.rate_hz);
  PutU64(p + 24, m.client_nonce);
  std::memcpy(p + 32, m.rig_name, 32);
  p[63] = 0;
  return Frame(PacketType::kInfo, sequence, out);
}

size_t EncodeBye(uint64_t sequence, uint8_t* out) noexcept {
  std::memset(out + kHeaderBytes, 0, PayloadBytes(PacketType::kBye));
  return Frame(PacketType::kBye, sequence, out);
}

bool ValidateDatagram(const uint8_t* data, size_t size, PacketType* type, uint64_t* sequence,
                      PacketCounters* c) noexcept {
  if (size < kHeaderBytes + kCrcBytes) {
    ++c->short_packets;
    return false;
  }
  if (std::memcmp(data, kMagic, 4) != 0) {
    ++c->bad_magic;
    return false;
  }
  if (GetU16(data + 4) != kProtocolVersion) {
    ++c->bad_version;
    return false;
  }
  const auto t = PacketType(GetU16(data + 6));
  const size_t payload = PayloadBytes(t);
  if (payload == 0) {
    ++c->bad_type;
    return false;
  }
  const size_t expected = kHeaderBytes + payload + kCrcBytes;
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
  if (GetU32(data + kHeaderBytes + payload) != Crc32(data, kHeaderBytes + payload)) {
    ++c->bad_crc;
    return false;
  }
  *type = t;
  *sequence = GetU64(data + 16);
  return true;
}

bool AcceptSequence(uint64_t sequence, uint64_t* last_accepted, PacketCounters* c) noexcept {
  if (sequence <= *last_accepted) {
    ++c->replayed;
    return false;
  }
  c->lost += sequence - *last_accepted - 1;
  *last_accepted = sequence;
  ++c->accepted;
  return true;
}

void DecodeHello(const uint8_t* data, Hello* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  m->rate_hz = GetF64(p);
  m->client_nonce = GetU64(p + 8);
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
  f.has_truth = (GetU32(p + 52) & 1u) != 0;
  f.truth_h_m = GetF64(p + 56);
  f.truth_alpha_rad = GetF64(p + 64);
  f.truth_h_dot_m_s = GetF64(p + 72);
  f.truth_alpha_dot_rad_s = GetF64(p + 80);
  f.truth_force_n = GetF64(p + 88);
  f.truth_torque_nm = GetF64(p + 96);
  m->command_sequence = GetU64(p + 104);
}

void DecodeInfo(const uint8_t* data, Info* m) noexcept {
  const uint8_t* p = data + kHeaderBytes;
  m->plunge_m_per_count = GetF64(p);
  m->pitch_rad_per_count = GetF64(p + 8);
  m->rate_hz = GetF64(p + 16);
  m->client_nonce = GetU64(p + 24);
  std::memcpy(m->rig_name, p + 32, 32);
  m->rig_name[31] = 0;
}

}  // namespace vsds::runtime::udp
