// libFuzzer target: the vsds UDP rig protocol's receive path (runtime/udp_protocol.h): framing,
// CRC and HMAC validation, the session and sequence check and the payload decoder of the validated
// type. Real-time code: it must never read outside the datagram, whatever its length and content.
// Each input is tried twice: as received (an attacker without the key: framing, CRC and HMAC on
// arbitrary bytes), and re-signed with the fuzz key (its CRC and HMAC recomputed over its header
// and payload), so that mutated headers and payloads get past the HMAC to the session check and
// the decoders, as a peer holding the key could send them.
#include <zlib.h>

#include <vector>

#include "fuzz_util.h"
#include "runtime/udp_protocol.h"

using namespace vsds::runtime::udp;

namespace {
void Receive(const Authenticator& auth, const std::vector<uint8_t>& datagram) {
  PacketCounters counters;
  Header header;
  if (!ValidateDatagram(auth, datagram.data(), datagram.size(), &header, &counters)) return;
  uint64_t last = 0;
  AcceptInSession(header, header.session, &last, &counters);
  AcceptInSession(header, SessionNonce{1, 2}, &last, &counters);
  switch (header.type) {
    case PacketType::kHello: {
      Hello m;
      DecodeHello(datagram.data(), &m);
      break;
    }
    case PacketType::kCommand: {
      Command m;
      DecodeCommand(datagram.data(), &m);
      break;
    }
    case PacketType::kSensor: {
      Sensor m;
      DecodeSensor(datagram.data(), &m);
      break;
    }
    case PacketType::kInfo: {
      Info m;
      DecodeInfo(datagram.data(), &m);
      break;
    }
    default:
      break;
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const Authenticator auth(vsds::fuzz::UdpFuzzKey());
  // Exact-size heap copies, so that AddressSanitizer sees any read past the datagram's end.
  std::vector<uint8_t> datagram(data, data + size);
  Receive(auth, datagram);
  if (size < kHeaderBytes + kTrailerBytes) return 0;
  const size_t body = size - kTrailerBytes;
  const uint32_t crc = uint32_t(crc32(crc32(0L, Z_NULL, 0), datagram.data(), uInt(body)));
  for (int i = 0; i < 4; ++i) datagram[body + i] = uint8_t(crc >> (8 * i));  // little-endian
  auth.Mac(datagram.data(), body, datagram.data() + body + kCrcBytes);
  Receive(auth, datagram);
  return 0;
}
