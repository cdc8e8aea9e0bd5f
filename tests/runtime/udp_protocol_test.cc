#include "runtime/udp_protocol.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>

#include "doubles.h"
#include "test_key.h"

namespace vsds::runtime::udp {
namespace {

const Authenticator& Auth() {
  static const Authenticator a(testing::TestKey());
  return a;
}
constexpr SessionNonce kSession{0x1111222233334444ull, 0x5555666677778888ull};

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
  s.frame.airspeed_mps = 14.8;
  return s;
}

TEST(UdpProtocol, SensorRoundTripIsBitExact) {
  uint8_t buf[kMaxDatagramBytes];
  const Sensor in = SampleSensor();
  const size_t n = EncodeSensor(Auth(), kSession, 9, in, buf);
  EXPECT_EQ(n, DatagramBytes(PacketType::kSensor));
  EXPECT_EQ(n, 196u);  // 40 header + 120 payload + 4 CRC + 32 HMAC
  PacketCounters c;
  Header h;
  ASSERT_TRUE(ValidateDatagram(Auth(), buf, n, &h, &c));
  EXPECT_EQ(h.type, PacketType::kSensor);
  EXPECT_EQ(h.sequence, 9u);
  EXPECT_EQ(h.session, kSession);
  Sensor out;
  DecodeSensor(buf, &out);
  EXPECT_TRUE(testing::SameFrame(out.frame, in.frame));
  EXPECT_EQ(out.command_sequence, 77u);
  // No airspeed signal travels as "none" (NaN), never as a number.
  Sensor quiet = in;
  quiet.frame.airspeed_mps = std::nan("");
  DecodeSensor(buf, &out);
  const size_t m = EncodeSensor(Auth(), kSession, 10, quiet, buf);
  ASSERT_TRUE(ValidateDatagram(Auth(), buf, m, &h, &c));
  DecodeSensor(buf, &out);
  EXPECT_TRUE(std::isnan(out.frame.airspeed_mps));
}

TEST(UdpProtocol, CommandCarriesTheBrakeAndTunnelStopBits) {
  uint8_t buf[kMaxDatagramBytes];
  Command c;
  c.flags = kCommandBrake | kCommandTunnelStop;
  const size_t n = EncodeCommand(Auth(), kSession, 3, c, buf);
  PacketCounters counters;
  Header h;
  ASSERT_TRUE(ValidateDatagram(Auth(), buf, n, &h, &counters));
  Command out;
  DecodeCommand(buf, &out);
  EXPECT_EQ(out.flags, 6u);
}

TEST(UdpProtocol, DocumentedByteLayout) {
  uint8_t buf[kMaxDatagramBytes];
  Command c;
  c.u_v[0] = 1.0;  // 0x3FF0000000000000
  c.u_v[1] = -2.0;
  const size_t n = EncodeCommand(Auth(), kSession, 0x0A0B, c, buf);
  ASSERT_EQ(n, 100u);  // 40 header + 24 payload + 4 CRC + 32 HMAC
  EXPECT_EQ(std::memcmp(buf, "VSDR", 4), 0);
  EXPECT_EQ(buf[4], 3);  // version, little-endian u16
  EXPECT_EQ(buf[5], 0);
  EXPECT_EQ(buf[6], 2);      // type COMMAND
  EXPECT_EQ(buf[8], 24);     // payload bytes
  EXPECT_EQ(buf[16], 0x0B);  // sequence, little-endian u64
  EXPECT_EQ(buf[17], 0x0A);
  EXPECT_EQ(buf[24], 0x44);  // client nonce, little-endian u64
  EXPECT_EQ(buf[31], 0x11);
  EXPECT_EQ(buf[32], 0x88);  // server nonce
  EXPECT_EQ(buf[39], 0x55);
  EXPECT_EQ(buf[40 + 7], 0x3F);  // f64 1.0, little-endian: top byte last
  EXPECT_EQ(buf[40 + 6], 0xF0);
  // CRC-32 (zlib) of header + payload, little-endian, then the HMAC-SHA256 of header + payload.
  const uint32_t crc = uint32_t(crc32(0, buf, 64));
  EXPECT_EQ(buf[64] | (buf[65] << 8) | (buf[66] << 16) | (uint32_t(buf[67]) << 24), crc);
  uint8_t mac[kMacBytes];
  Auth().Mac(buf, 64, mac);
  EXPECT_EQ(std::memcmp(buf + 68, mac, kMacBytes), 0);
}

TEST(UdpProtocol, MalformedDatagramsAreCountedByKind) {
  uint8_t good[kMaxDatagramBytes];
  const size_t n = EncodeSensor(Auth(), kSession, 1, SampleSensor(), good);
  PacketCounters c;
  Header h;
  uint8_t bad[kMaxDatagramBytes + 8];

  EXPECT_FALSE(ValidateDatagram(Auth(), good, 10, &h, &c));     // shorter than a header
  EXPECT_FALSE(ValidateDatagram(Auth(), good, n - 1, &h, &c));  // truncated
  std::memcpy(bad, good, n);
  bad[n] = 0;
  EXPECT_FALSE(ValidateDatagram(Auth(), bad, n + 1, &h, &c));  // long
  std::memcpy(bad, good, n);
  bad[50] ^= 0x01;
  EXPECT_FALSE(ValidateDatagram(Auth(), bad, n, &h, &c));  // payload bit flip: bad CRC
  std::memcpy(bad, good, n);
  bad[4] = 1;
  EXPECT_FALSE(ValidateDatagram(Auth(), bad, n, &h, &c));  // the old version 1
  std::memcpy(bad, good, n);
  bad[0] = 'X';
  EXPECT_FALSE(ValidateDatagram(Auth(), bad, n, &h, &c));  // bad magic
  std::memcpy(bad, good, n);
  bad[6] = 99;
  EXPECT_FALSE(ValidateDatagram(Auth(), bad, n, &h, &c));  // unknown type
  EXPECT_EQ(c.short_packets, 2u);
  EXPECT_EQ(c.long_packets, 1u);
  EXPECT_EQ(c.bad_crc, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  EXPECT_EQ(c.last_bad_version, 1u);
  EXPECT_EQ(c.bad_magic, 1u);
  EXPECT_EQ(c.bad_type, 1u);
  EXPECT_EQ(c.malformed(), 7u);
  EXPECT_EQ(c.unauthenticated, 0u);
  EXPECT_TRUE(ValidateDatagram(Auth(), good, n, &h, &c));
}

TEST(UdpProtocol, SessionReplayAndLossAccounting) {
  PacketCounters c;
  uint64_t last = 0;
  Header h;
  h.session = kSession;
  auto accept = [&](uint64_t seq) {
    h.sequence = seq;
    return AcceptInSession(h, kSession, &last, &c);
  };
  EXPECT_TRUE(accept(1));
  EXPECT_TRUE(accept(2));
  EXPECT_FALSE(accept(2));  // replay
  EXPECT_FALSE(accept(1));  // old
  EXPECT_TRUE(accept(6));   // 3 lost
  h.session.server ^= 1;    // another session's datagram, even with a fresh sequence
  EXPECT_FALSE(accept(7));
  EXPECT_EQ(c.cross_session, 1u);
  EXPECT_EQ(c.replayed, 2u);
  EXPECT_EQ(c.lost, 3u);
  EXPECT_EQ(c.accepted, 3u);
  EXPECT_EQ(last, 6u);
}

}  // namespace
}  // namespace vsds::runtime::udp
