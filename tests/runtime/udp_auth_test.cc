// The rig link's authentication: HMAC-SHA256 against independent references, the key file, and
// datagrams that must never validate (forged, damaged, signed with another key).
#include <gtest/gtest.h>
#include <openssl/hmac.h>
#include <sys/stat.h>
#include <zlib.h>

#include <cstring>
#include <random>

#include "common/error.h"
#include "runtime/udp_protocol.h"
#include "test_key.h"
#include "testing/alloc_counter.h"

namespace vsds::runtime::udp {
namespace {

std::vector<uint8_t> Hex(const std::string& h) {
  std::vector<uint8_t> v;
  for (size_t i = 0; i + 1 < h.size(); i += 2)
    v.push_back(uint8_t(std::stoi(h.substr(i, 2), 0, 16)));
  return v;
}
std::vector<uint8_t> Bytes(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}
std::vector<uint8_t> MacOf(const Authenticator& a, const std::vector<uint8_t>& m) {
  std::vector<uint8_t> out(kMacBytes);
  a.Mac(m.data(), m.size(), out.data());
  return out;
}

// RFC 4231 (HMAC-SHA-256 test vectors) cases 1, 2, 4, 6 (key longer than the 64-byte block) and 7.
TEST(UdpAuth, HmacMatchesTheRfc4231Vectors) {
  EXPECT_EQ(MacOf(Authenticator(std::vector<uint8_t>(20, 0x0b)), Bytes("Hi There")),
            Hex("b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"));
  EXPECT_EQ(MacOf(Authenticator(Bytes("Jefe")), Bytes("what do ya want for nothing?")),
            Hex("5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"));
  EXPECT_EQ(MacOf(Authenticator(Hex("0102030405060708090a0b0c0d0e0f10111213141516171819")),
                  std::vector<uint8_t>(50, 0xcd)),
            Hex("82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b"));
  EXPECT_EQ(MacOf(Authenticator(std::vector<uint8_t>(131, 0xaa)),
                  Bytes("Test Using Larger Than Block-Size Key - Hash Key First")),
            Hex("60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"));
  EXPECT_EQ(
      MacOf(Authenticator(std::vector<uint8_t>(131, 0xaa)),
            Bytes("This is a test using a larger than block-size key and a larger than block-size "
                  "data. The key needs to be hashed before being used by the HMAC algorithm.")),
      Hex("9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2"));
}

// A second, independent implementation: OpenSSL's own HMAC() over random keys and messages of
// every length a datagram can have (and across the 64-byte block boundaries).
TEST(UdpAuth, HmacEqualsOpensslHmacOnRandomInputs) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<uint8_t> key(16 + rng() % 120), msg(rng() % 260);
    for (auto& b : key) b = uint8_t(rng());
    for (auto& b : msg) b = uint8_t(rng());
    uint8_t ref[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    HMAC(EVP_sha256(), key.data(), int(key.size()), msg.data(), msg.size(), ref, &len);
    ASSERT_EQ(len, kMacBytes);
    ASSERT_EQ(MacOf(Authenticator(key), msg), std::vector<uint8_t>(ref, ref + len)) << trial;
  }
}

TEST(UdpAuth, MacAndVerifyDoNotAllocate) {
  const Authenticator a(testing::TestKey());
  uint8_t buf[kMaxDatagramBytes];
  Sensor s;
  vsds::testing::AllocationCounter count;
  Header h;
  PacketCounters c;
  bool ok = true;
  for (int i = 0; i < 100; ++i) {
    const size_t n = EncodeSensor(a, SessionNonce{1, 2}, uint64_t(i + 1), s, buf);
    ok = ok && ValidateDatagram(a, buf, n, &h, &c);
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(count.count(), 0u);
}

TEST(UdpAuth, ADatagramSignedWithAnotherKeyOrAlteredIsUnauthenticated) {
  const Authenticator ours(testing::TestKey()), theirs(testing::TestKey(1)), none;
  uint8_t buf[kMaxDatagramBytes];
  Command cmd;
  cmd.u_v[0] = 1e308;
  // The huge-sequence attack: a forged COMMAND numbered 2^64-1.
  const size_t n = EncodeCommand(theirs, SessionNonce{1, 2}, ~uint64_t(0), cmd, buf);
  PacketCounters c;
  Header h;
  EXPECT_FALSE(ValidateDatagram(ours, buf, n, &h, &c));
  EXPECT_EQ(c.unauthenticated, 1u);
  EXPECT_EQ(c.bad_crc, 0u);  // intact: a forgery, not noise
  // A keyless receiver accepts nothing.
  EncodeCommand(ours, SessionNonce{1, 2}, 1, cmd, buf);
  EXPECT_FALSE(ValidateDatagram(none, buf, n, &h, &c));
  // Changing any header field of a signed datagram (and fixing the CRC, as anyone can) breaks
  // the MAC: the session nonce and the sequence are covered.
  for (size_t byte : {16u, 24u, 32u}) {
    EncodeCommand(ours, SessionNonce{1, 2}, 1, cmd, buf);
    ASSERT_TRUE(ValidateDatagram(ours, buf, n, &h, &c));
    buf[byte] ^= 0x01;
    const size_t body = kHeaderBytes + PayloadBytes(PacketType::kCommand);
    const uint32_t crc = uint32_t(crc32(0, buf, uInt(body)));
    for (int i = 0; i < 4; ++i) buf[body + i] = uint8_t(crc >> (8 * i));
    EXPECT_FALSE(ValidateDatagram(ours, buf, n, &h, &c)) << "byte " << byte;
  }
  EXPECT_EQ(c.unauthenticated, 5u);
}

TEST(UdpAuth, KeyFileIsHexWithAClearErrorOtherwise) {
  const std::string good = testing::WriteTestKeyFile();
  std::string warning;
  EXPECT_EQ(LoadKeyFile(good, &warning), testing::TestKey());
  EXPECT_EQ(warning, "");
  chmod(good.c_str(), 0644);
  LoadKeyFile(good, &warning);
  EXPECT_NE(warning.find("chmod 600"), std::string::npos) << warning;
  const std::string dir = vsds::testing::MakeTempDir("bad_key");
  auto expect_error = [&](const std::string& text, const std::string& what) {
    const std::string path = dir + "/k";
    vsds::testing::WriteTextFile(path, text);
    try {
      LoadKeyFile(path, nullptr);
      FAIL() << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("abcd\n", "at least 32 hexadecimal digits");
  expect_error(std::string(40, 'a') + "zz\n", "not a hexadecimal digit");
  expect_error(std::string(33, 'a'), "odd number");
  EXPECT_THROW(LoadKeyFile(dir + "/missing", nullptr), InputError);
}

TEST(UdpAuth, NoncesAreRandomAndNonZero) {
  const uint64_t a = RandomNonce(), b = RandomNonce();
  EXPECT_NE(a, 0u);
  EXPECT_NE(a, b);
}

}  // namespace
}  // namespace vsds::runtime::udp
