#include "fake_netft.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>

namespace vsds::runtime::testing {

FakeNetFtSensor::FakeNetFtSensor(const Options& o) : o_(o), next_seq_(o.first_sequence) {
  fd_ = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a));  // ephemeral: 49152 may be taken
  socklen_t len = sizeof(a);
  getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  thread_ = std::thread([this] { Run(); });
}

FakeNetFtSensor::~FakeNetFtSensor() {
  quit_ = true;
  thread_.join();
  close(fd_);
}

void FakeNetFtSensor::set_status(uint32_t s) {
  std::lock_guard<std::mutex> l(mu_);
  o_.status = s;
}

void FakeNetFtSensor::Run() {
  uint8_t buf[64];
  while (!quit_) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 10) <= 0) continue;
    sockaddr_storage from{};
    socklen_t len = sizeof(from);
    const ssize_t n = recvfrom(fd_, buf, sizeof(buf), 0, reinterpret_cast<sockaddr*>(&from), &len);
    netft::Request r;
    if (n < 0 || !netft::DecodeRequest(buf, size_t(n), &r)) continue;
    if (r.command == netft::kCommandStartRealtime) {
      if (starts_++ < o_.ignore_first_starts) continue;  // the "lost" start requests
      {
        std::lock_guard<std::mutex> l(mu_);
        std::memcpy(client_, &from, len);
        client_len_ = len;
      }
      const bool was = streaming_.exchange(true);
      if (!was) SendRecords(1);  // the stream begins
    } else if (r.command == netft::kCommandStop) {
      ++stops_;
      streaming_ = false;
    }
  }
}

void FakeNetFtSensor::SendRecords(int n) { SendRecordsOn(fd_, n); }

void FakeNetFtSensor::SendRecordsFrom(const char* source_ip, int n) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  inet_pton(AF_INET, source_ip, &a.sin_addr);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  SendRecordsOn(fd, n);
  close(fd);
}

void FakeNetFtSensor::SendRecordsOn(int fd, int n) {
  std::lock_guard<std::mutex> l(mu_);
  for (int i = 0; i < n; ++i) {
    netft::RawRecord rec;
    rec.rdt_sequence = next_seq_;
    rec.ft_sequence = next_seq_ * 2;
    rec.status = o_.status;
    for (int k = 0; k < 6; ++k) rec.counts[k] = o_.counts[k] + int32_t(next_seq_ % 7);
    next_seq_ += o_.sequence_step;
    uint8_t out[netft::kRecordBytes];
    netft::EncodeRecord(rec, out);
    sendto(fd, out, sizeof(out), 0, reinterpret_cast<sockaddr*>(client_), client_len_);
  }
}

}  // namespace vsds::runtime::testing
