#include "runtime/udp_protocol.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>

namespace vsds::runtime::udp {
namespace {

Sensor SampleSensor() {
  Sensor s;
  s.frame.sequence = 0x0102030405060708ull;
  s.frame.time_s = 1.25;
  s.frame.encoder_counts[0] = -123456789;
  s.frame.encoder_counts[1] = 42;
  s.frame.force_n = -3.5;
  s.frame.torque_nm = 0.0625;
  s.frame.has_truth = true;
  s.frame.truth_h_m = 0.001;
  s.frame.truth_alpha_rad = -0.02;
  s.frame.truth_h_dot_m_s = 0.3;
  s.frame.truth_alpha_dot_rad_s = -1.5;
  s.frame.truth_force_n = -3.4;
  s.frame.truth_torque_nm = 0.06;
  s.status = 0;
  s.command_sequence = 77;
  return s;
}

TEST(UdpProtocol, SensorRoundTripIsBitExact) {
  uint8_t buf[kMaxDatagramBytes];
  const Sensor in = SampleSensor();
  const size_t n = EncodeSensor(9, in, buf);
  EXPECT_EQ(n, DatagramBytes(PacketType::kSensor));
  EXPECT_EQ(n, 140u);
  PacketCounters c;
  PacketType type;
  uint64_t seq;
  ASSERT_TRUE(ValidateDatagram(buf, n, &type, &seq, &c));
  EXPECT_EQ(type, PacketType::kSensor);
  EXPECT_EQ(seq, 9u);
  Sensor out;
  DecodeSensor(buf, &out);
  EXPECT_EQ(std::memcmp(&out.frame, &in.frame, sizeof(SensorFrame)), 0);
  EXPECT_EQ(out.command_sequence, 77u);
}

TEST(UdpProtocol, DocumentedByteLayout) {
  uint8_t buf[kMaxDatagramBytes];
  Command c;
  c.u_v[0] = 1.0;  // 0x3FF0000000000000
  c.u_v[1] = -2.0;
  const size_t n = EncodeCommand(0x0A0B, c, buf);
  ASSERT_EQ(n, 52u);
  EXPECT_EQ(std::memcmp(buf, "VSDR", 4), 0);
  EXPECT_EQ(buf[4], 1);  // version, little-endian u16
  EXPECT_EQ(buf[5], 0);
  EXPECT_EQ(buf[6], 2);      // type COMMAND
  EXPECT_EQ(buf[8], 24);     // payload bytes
  EXPECT_EQ(buf[16], 0x0B);  // sequence, little-endian u64
  EXPECT_EQ(buf[17], 0x0A);
  EXPECT_EQ(buf[24 + 7], 0x3F);  // f64 1.0, little-endian: top byte last
  EXPECT_EQ(buf[24 + 6], 0xF0);
  // CRC-32 (zlib) of header + payload, little-endian, in the last 4 bytes.
  const uint32_t crc = uint32_t(crc32(0, buf, 48));
  EXPECT_EQ(buf[48] | (buf[49] << 8) | (buf[50] << 16) | (uint32_t(buf[51]) << 24), crc);
}

TEST(UdpProtocol, MalformedDatagramsAreCountedByKind) {
  uint8_t good[kMaxDatagramBytes];
  const size_t n = EncodeSensor(1, SampleSensor(), good);
  PacketCounters c;
  PacketType type;
  uint64_t seq;
  uint8_t bad[kMaxDatagramBytes + 8];

  EXPECT_FALSE(ValidateDatagram(good, 10, &type, &seq, &c));     // shorter than a header
  EXPECT_FALSE(ValidateDatagram(good, n - 1, &type, &seq, &c));  // truncated
  std::memcpy(bad, good, n);
  bad[n] = 0;
  EXPECT_FALSE(ValidateDatagram(bad, n + 1, &type, &seq, &c));  // long
  std::memcpy(bad, good, n);
  bad[40] ^= 0x01;
  EXPECT_FALSE(ValidateDatagram(bad, n, &type, &seq, &c));  // payload bit flip: bad CRC
  std::memcpy(bad, good, n);
  bad[4] = 2;
  EXPECT_FALSE(ValidateDatagram(bad, n, &type, &seq, &c));  // wrong version
  std::memcpy(bad, good, n);
  bad[0] = 'X';
  EXPECT_FALSE(ValidateDatagram(bad, n, &type, &seq, &c));  // bad magic
  std::memcpy(bad, good, n);
  bad[6] = 99;
  EXPECT_FALSE(ValidateDatagram(bad, n, &type, &seq, &c));  // unknown type
  EXPECT_EQ(c.short_packets, 2u);
  EXPECT_EQ(c.long_packets, 1u);
  EXPECT_EQ(c.bad_crc, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  EXPECT_EQ(c.bad_magic, 1u);
  EXPECT_EQ(c.bad_type, 1u);
  EXPECT_EQ(c.malformed(), 7u);
  EXPECT_TRUE(ValidateDatagram(good, n, &type, &seq, &c));
}

TEST(UdpProtocol, ReplayAndLossAccounting) {
  PacketCounters c;
  uint64_t last = 0;
  EXPECT_TRUE(AcceptSequence(1, &last, &c));
  EXPECT_TRUE(AcceptSequence(2, &last, &c));
  EXPECT_FALSE(AcceptSequence(2, &last, &c));  // replay
  EXPECT_FALSE(AcceptSequence(1, &last, &c));  // old
  EXPECT_TRUE(AcceptSequence(6, &last, &c));   // 3 lost
  EXPECT_EQ(c.replayed, 2u);
  EXPECT_EQ(c.lost, 3u);
  EXPECT_EQ(c.accepted, 3u);
  EXPECT_EQ(last, 6u);
}

}  // namespace
}  // namespace vsds::runtime::udp
