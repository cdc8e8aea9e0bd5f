// libFuzzer target: the vsds UDP rig protocol's receive path (runtime/udp_protocol.h): framing
// validation, sequence acceptance and the payload decoder of the validated type. Real-time code:
// it must never read outside the datagram, whatever its length and content.
#include <cstring>
#include <vector>

#include "runtime/udp_protocol.h"

using namespace vsds::runtime::udp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // An exact-size heap copy, so that AddressSanitizer sees any read past the datagram's end.
  std::vector<uint8_t> datagram(data, data + size);
  PacketCounters counters;
  PacketType type{};
  uint64_t sequence = 0, last = 0;
  if (!ValidateDatagram(datagram.data(), datagram.size(), &type, &sequence, &counters)) return 0;
  AcceptSequence(sequence, &last, &counters);
  switch (type) {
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
  return 0;
}
