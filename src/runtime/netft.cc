#include "runtime/netft.h"

#include <errno.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

#include "runtime/timing.h"

namespace vsds::runtime {

namespace netft {
namespace {
void PutBe16(uint8_t* p, uint16_t v) {
  p[0] = uint8_t(v >> 8);
  p[1] = uint8_t(v);
}
void PutBe32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (24 - 8 * i));
}
uint16_t GetBe16(const uint8_t* p) { return uint16_t((p[0] << 8) | p[1]); }
uint32_t GetBe32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}
}  // namespace

void EncodeRequest(const Request& r, uint8_t out[kRequestBytes]) noexcept {
  PutBe16(out, r.header);
  PutBe16(out + 2, r.command);
  PutBe32(out + 4, r.sample_count);  // all 32 bits (one public driver packs only 16)
}

bool DecodeRequest(const uint8_t* data, size_t size, Request* r) noexcept {
  if (size != kRequestBytes) return false;
  r->header = GetBe16(data);
  r->command = GetBe16(data + 2);
  r->sample_count = GetBe32(data + 4);
  return r->header == kRequestHeader;
}

void EncodeRecord(const RawRecord& r, uint8_t out[kRecordBytes]) noexcept {
  PutBe32(out, r.rdt_sequence);
  PutBe32(out + 4, r.ft_sequence);
  PutBe32(out + 8, r.status);
  for (int i = 0; i < 6; ++i) PutBe32(out + 12 + 4 * i, uint32_t(r.counts[i]));
}

bool DecodeRecord(const uint8_t* data, size_t size, RawRecord* r) noexcept {
  if (size != kRecordBytes) return false;
  r->rdt_sequence = GetBe32(data);
  r->ft_sequence = GetBe32(data + 4);
  r->status = GetBe32(data + 8);
  for (int i = 0; i < 6; ++i) r->counts[i] = int32_t(GetBe32(data + 12 + 4 * i));
  return true;
}
}  // namespace netft

bool NetFtOptions::IsValid(std::string* error) const {
  if (host.empty()) {
    *error = "Net F/T: host is required";
    return false;
  }
  if (port < 1 || port > 65535) {
    *error = "Net F/T: port must be in [1, 65535]";
    return false;
  }
  if (!(counts_per_force > 0) || !(counts_per_torque > 0)) {
    *error =
        "Net F/T: counts_per_force and counts_per_torque (the sensor's cfgcpf/cfgcpt) are "
        "required and must be > 0";
    return false;
  }
  if (!(start_timeout_s > 0) || !(start_retry_s > 0)) {
    *error = "Net F/T: start timeouts must be > 0";
    return false;
  }
  return true;
}

NetFtClient::NetFtClient(const NetFtOptions& options) : options_(options) {}
NetFtClient::~NetFtClient() { Stop(); }

void NetFtClient::SendRequest(uint16_t command) noexcept {
  if (fd_ < 0) return;
  netft::Request r;
  r.command = command;
  r.sample_count = 0;
  uint8_t buf[netft::kRequestBytes];
  netft::EncodeRequest(r, buf);
  (void)send(fd_, buf, sizeof(buf), 0);
}

bool NetFtClient::Start(std::string* error) {
  if (!options_.IsValid(error)) return false;
  Stop();
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc =
      getaddrinfo(options_.host.c_str(), std::to_string(options_.port).c_str(), &hints, &res);
  if (rc != 0 || res == nullptr) {
    *error = "Net F/T: cannot resolve '" + options_.host + "': " + gai_strerror(rc);
    return false;
  }
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  const bool connected = fd_ >= 0 && connect(fd_, res->ai_addr, res->ai_addrlen) == 0;
  freeaddrinfo(res);
  if (!connected) {
    *error = std::string("Net F/T: socket/connect: ") + std::strerror(errno);
    Stop();
    return false;
  }
  have_sequence_ = false;
  counters_ = NetFtCounters();
  const int64_t deadline = MonotonicNowNs() + int64_t(options_.start_timeout_s * 1e9);
  NetFtSample sample;
  while (MonotonicNowNs() < deadline) {
    SendRequest(netft::kCommandStartRealtime);
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, int(options_.start_retry_s * 1000) + 1) > 0 && ReceiveOne(&sample)) return true;
  }
  *error = "Net F/T " + options_.host + ":" + std::to_string(options_.port) +
           ": no record within " + std::to_string(options_.start_timeout_s) + " s";
  Stop();
  return false;
}

bool NetFtClient::ReceiveOne(NetFtSample* sample) noexcept {
  const ssize_t n = recv(fd_, rx_, sizeof(rx_), MSG_DONTWAIT | MSG_TRUNC);
  if (n < 0) return false;
  netft::RawRecord r;
  if (!netft::DecodeRecord(rx_, size_t(n), &r)) {
    ++counters_.malformed;
    return false;
  }
  if (have_sequence_) {
    const int32_t d = netft::SequenceDifference(last_sequence_, r.rdt_sequence);
    if (d <= 0) {
      ++counters_.out_of_order;
      return false;
    }
    counters_.lost += uint64_t(d - 1);
  }
  have_sequence_ = true;
  last_sequence_ = r.rdt_sequence;
  ++counters_.records;
  if (r.status != 0) ++counters_.status_faults;
  sample->rdt_sequence = r.rdt_sequence;
  sample->ft_sequence = r.ft_sequence;
  sample->status = r.status;
  for (int i = 0; i < 3; ++i) {
    sample->force_n[i] = double(r.counts[i]) / options_.counts_per_force;
    sample->torque_nm[i] = double(r.counts[3 + i]) / options_.counts_per_torque;
  }
  return true;
}

ReadStatus NetFtClient::Poll(NetFtSample* sample) noexcept {
  if (fd_ < 0) return ReadStatus::kIoError;
  bool got = false;
  // Drain to the newest record (bounded: a 7 kHz stream queues a handful per 10 kHz period).
  for (int i = 0; i < 1024; ++i) {
    const ssize_t pending = recv(fd_, rx_, 0, MSG_DONTWAIT | MSG_PEEK | MSG_TRUNC);
    if (pending < 0) break;
    if (ReceiveOne(sample)) got = true;
  }
  if (!got) return ReadStatus::kNoNewSample;
  return sample->status == 0 ? ReadStatus::kNewSample : ReadStatus::kIoError;
}

void NetFtClient::SoftwareBias() noexcept { SendRequest(netft::kCommandSoftwareBias); }

void NetFtClient::Stop() noexcept {
  if (fd_ < 0) return;
  SendRequest(netft::kCommandStop);
  close(fd_);
  fd_ = -1;
}

}  // namespace vsds::runtime
