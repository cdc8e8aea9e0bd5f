// Writes the binary seeds of the fuzz corpora (README.md here), with the encoders and writers of
// vsds itself:
//  * corpus/fuzz_mat_log: both layouts in v5 and v7.3, and the issue-19 reproducers, single-byte
//    mutants of the v5 dSPACE file that crashed (null field-name pointer) or hung (a Y struct
//    claiming billions of elements) the reader before it checked matio's pointers and sizes;
//  * corpus/fuzz_udp_datagram: one valid datagram of each type;
//  * corpus/fuzz_netft: a start request and a record.
//   build-sanitize/fuzz/make_seeds tests/fuzz/corpus
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "fuzz_util.h"
#include "ingest/mat_fixtures.h"
#include "runtime/netft.h"
#include "runtime/udp_protocol.h"

namespace {

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void Spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds CORPUS_DIR\n");
    return 2;
  }
  using namespace vsds::ingest;
  const std::string corpus = argv[1];
  const std::string dir = corpus + "/fuzz_mat_log";
  const MatFixture f(20);  // 20 samples: small seeds, enough for LoadLog with min_samples 2
  WriteFlatMat(dir + "/flat_v5.mat", MAT_FT_MAT5, f);
  WriteFlatMat(dir + "/flat_v73.mat", MAT_FT_MAT73, f);
  WriteDspaceMat(dir + "/dspace_v73.mat", MAT_FT_MAT73, f);
  const std::string dspace = dir + "/dspace_v5.mat";
  WriteDspaceMat(dspace, MAT_FT_MAT5, f);
  const std::string bytes = Slurp(dspace);
  // Offsets found by mutating every byte of dspace_v5.mat to 0xFF against the old reader.
  for (const auto& [offset, kind] : {std::pair<size_t, const char*>{163, "crash"},
                                     {205, "crash"},
                                     {317, "crash"},
                                     {162, "hang"},
                                     {290, "hang"}}) {
    std::string m = bytes;
    if (offset >= m.size()) continue;
    m[offset] = static_cast<char>(0xFF);
    Spit(dir + "/issue19_" + kind + "_byte" + std::to_string(offset) + ".mat", m);
  }

  namespace udp = vsds::runtime::udp;
  uint8_t buf[udp::kMaxDatagramBytes];
  auto save = [&](const std::string& name, size_t n) {
    Spit(corpus + "/" + name, std::string(reinterpret_cast<const char*>(buf), n));
  };
  // Signed with the fuzz key in one session, numbered from 1 as each side does.
  const udp::Authenticator auth(vsds::fuzz::UdpFuzzKey());
  const udp::SessionNonce hello_session{0x0123456789abcdefULL, 0};
  const udp::SessionNonce session{0x0123456789abcdefULL, 0xfedcba9876543210ULL};
  udp::Hello hello;
  hello.rate_hz = 10000;
  hello.voltage_limit_v[0] = hello.voltage_limit_v[1] = 10;
  save("fuzz_udp_datagram/hello.bin", udp::EncodeHello(auth, hello_session, 1, hello, buf));
  udp::Command command;
  command.u_v[0] = 1.5;
  command.u_v[1] = -0.25;
  command.flags = udp::kCommandBrake;
  save("fuzz_udp_datagram/command.bin", udp::EncodeCommand(auth, session, 2, command, buf));
  udp::Sensor sensor;
  sensor.status = udp::kStatusRigError;
  sensor.command_sequence = 2;
  save("fuzz_udp_datagram/sensor.bin", udp::EncodeSensor(auth, session, 3, sensor, buf));
  udp::Info info;
  info.rate_hz = 10000;
  info.plunge_m_per_count = 1e-6;
  std::snprintf(info.rig_name, sizeof(info.rig_name), "sim");
  save("fuzz_udp_datagram/info.bin", udp::EncodeInfo(auth, session, 1, info, buf));
  save("fuzz_udp_datagram/bye.bin", udp::EncodeBye(auth, session, 4, buf));

  namespace netft = vsds::runtime::netft;
  netft::Request request;
  request.command = netft::kCommandStartRealtime;
  netft::EncodeRequest(request, buf);
  save("fuzz_netft/start_request.bin", netft::kRequestBytes);
  netft::RawRecord record;
  record.rdt_sequence = 0xFFFFFFFFu;  // about to wrap
  record.ft_sequence = 7;
  for (int i = 0; i < 6; ++i) record.counts[i] = (i % 2 ? -1 : 1) * 1000000 * (i + 1);
  netft::EncodeRecord(record, buf);
  save("fuzz_netft/record.bin", netft::kRecordBytes);
  return 0;
}
