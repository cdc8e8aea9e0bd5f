// libFuzzer target: the ATI Net F/T RDT decoders (runtime/netft.h): the 8-byte request and the
// 36-byte record, on inputs of any length.
#include <vector>

#include "runtime/netft.h"

using namespace vsds::runtime::netft;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> packet(data, data + size);  // exact size: ASan sees reads past the end
  Request request;
  DecodeRequest(packet.data(), packet.size(), &request);
  RawRecord record;
  if (DecodeRecord(packet.data(), packet.size(), &record)) {
    SequenceDifference(record.rdt_sequence, record.ft_sequence);
  }
  return 0;
}
