#pragma once
// A fake ATI Net F/T sensor on loopback for the RDT client tests: answers the 8-byte start request
// with 36-byte big-endian records, like the real sensor. Knobs: ignore the first N start requests
// (lost start), a starting rdt_sequence (to cross the 2^32 wraparound), a status word, skipped
// sequence numbers, and bursts of several records per poll.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>

#include "runtime/netft.h"

namespace vsds::runtime::testing {

class FakeNetFtSensor {
 public:
  struct Options {
    int ignore_first_starts = 0;
    uint32_t first_sequence = 1;
    uint32_t sequence_step = 1;
    int32_t counts[6] = {1000000, -2000000, 3000000, 40000, -50000, 60000};
    uint32_t status = 0;
  };
  explicit FakeNetFtSensor(const Options& o);
  ~FakeNetFtSensor();
  int port() const { return port_; }
  // Sends `n` records back-to-back to the streaming client (after a start was honoured).
  void SendRecords(int n);
  // The same records (same sequence numbering), but from another socket bound to `source_ip`
  // (a loopback address) and an ephemeral port: an impostor or a second device on the network.
  void SendRecordsFrom(const char* source_ip, int n);
  int start_requests() const { return starts_.load(); }
  int stop_requests() const { return stops_.load(); }
  bool streaming() const { return streaming_.load(); }
  void set_status(uint32_t s);

 private:
  void Run();
  void SendRecordsOn(int fd, int n);
  Options o_;
  int fd_ = -1;
  int port_ = 0;
  std::thread thread_;
  std::atomic<bool> quit_{false};
  std::atomic<int> starts_{0}, stops_{0};
  std::atomic<bool> streaming_{false};
  std::mutex mu_;
  uint32_t next_seq_;
  uint8_t client_[32];
  unsigned client_len_ = 0;
};

}  // namespace vsds::runtime::testing
