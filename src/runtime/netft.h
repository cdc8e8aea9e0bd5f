#pragma once
// ATI Net F/T "RDT" UDP streaming client (port 49152; the protocol of rig-io.md, as implemented by
// the public ROS drivers, without their known bugs):
//   request, 8 bytes big-endian: u16 0x1234 | u16 command | u32 sample_count (0 = infinite)
//   record, 36 bytes big-endian: u32 rdt_sequence | u32 ft_sequence | u32 status |
//                                i32 Fx Fy Fz Tx Ty Tz (counts)
// Force [N] = counts / counts_per_force, torque [N m] = counts / counts_per_torque, both per sensor
// (the sensor's cfgcpf / cfgcpt): required configuration, never defaulted. The full 32-bit
// sample_count is sent; the sequence difference is signed 32-bit (wraparound-safe); Poll() drains
// the non-blocking socket to the newest record each period instead of blocking; Start() re-sends
// the start request until data arrives (UDP may lose it). A nonzero status word is a sensor fault.
// Only the sensor's address and port are heard: the socket is connect()ed to them, so the kernel
// drops datagrams from any other source (another device or host streaming to our port) before the
// client sees them (tests/runtime/netft_test.cc sends from other loopback addresses and ports).
#include <cstdint>
#include <string>

#include "runtime/rig_backend.h"

namespace vsds::runtime {

namespace netft {
constexpr uint16_t kRequestHeader = 0x1234;
constexpr uint16_t kCommandStop = 0x0000;
constexpr uint16_t kCommandStartRealtime = 0x0002;
constexpr uint16_t kCommandStartBuffered = 0x0003;
constexpr uint16_t kCommandResetLatch = 0x0041;
constexpr uint16_t kCommandSoftwareBias = 0x0042;
constexpr size_t kRequestBytes = 8;
constexpr size_t kRecordBytes = 36;
constexpr int kDefaultPort = 49152;

struct Request {
  uint16_t header = kRequestHeader;
  uint16_t command = 0;
  uint32_t sample_count = 0;
};
struct RawRecord {
  uint32_t rdt_sequence = 0;
  uint32_t ft_sequence = 0;
  uint32_t status = 0;
  int32_t counts[6] = {0, 0, 0, 0, 0, 0};  // Fx Fy Fz Tx Ty Tz
};
void EncodeRequest(const Request& r, uint8_t out[kRequestBytes]) noexcept;
bool DecodeRequest(const uint8_t* data, size_t size, Request* r) noexcept;  // false unless 8 bytes
void EncodeRecord(const RawRecord& r, uint8_t out[kRecordBytes]) noexcept;
bool DecodeRecord(const uint8_t* data, size_t size,
                  RawRecord* r) noexcept;  // false unless 36 bytes
// Signed 32-bit difference b - a, correct across the 2^32 wraparound.
inline int32_t SequenceDifference(uint32_t a, uint32_t b) noexcept { return int32_t(b - a); }
}  // namespace netft

struct NetFtOptions {
  std::string host;  // sensor address (required)
  int port = netft::kDefaultPort;
  double counts_per_force = 0;   // cfgcpf of the sensor (required, > 0)
  double counts_per_torque = 0;  // cfgcpt of the sensor (required, > 0)
  double start_timeout_s = 1.0;  // Start() gives up after this long without a record
  double start_retry_s = 0.05;   // the start request is re-sent at this interval
  bool IsValid(std::string* error) const;
};

struct NetFtSample {
  uint32_t rdt_sequence = 0;
  uint32_t ft_sequence = 0;
  uint32_t status = 0;
  double force_n[3] = {0, 0, 0};    // Fx Fy Fz
  double torque_nm[3] = {0, 0, 0};  // Tx Ty Tz
};

struct NetFtCounters {
  uint64_t records = 0;        // accepted
  uint64_t lost = 0;           // sum of positive sequence jumps above +1
  uint64_t out_of_order = 0;   // duplicates and older records (signed difference <= 0)
  uint64_t malformed = 0;      // datagrams not 36 bytes
  uint64_t status_faults = 0;  // records with a nonzero status word
};

class NetFtClient {
 public:
  explicit NetFtClient(const NetFtOptions& options);
  ~NetFtClient();
  NetFtClient(const NetFtClient&) = delete;
  NetFtClient& operator=(const NetFtClient&) = delete;

  // NOT real-time. Opens the socket, sends the start request (real-time stream, infinite count) and
  // re-sends it until a record arrives or start_timeout_s passes.
  bool Start(std::string* error);
  // Real-time safe. Drains the socket; stores the newest record. kIoError when that record's status
  // word is nonzero (the sensor reports a fault) or the socket failed.
  ReadStatus Poll(NetFtSample* sample) noexcept;
  // Sends a software-bias (tare) request. Real-time safe.
  void SoftwareBias() noexcept;
  // NOT real-time. Sends the stop request and closes. Idempotent.
  void Stop() noexcept;

  const NetFtCounters& counters() const noexcept { return counters_; }

 private:
  bool ReceiveOne(NetFtSample* sample) noexcept;  // true when a newer record was stored
  void SendRequest(uint16_t command) noexcept;

  NetFtOptions options_;
  int fd_ = -1;
  bool have_sequence_ = false;
  uint32_t last_sequence_ = 0;
  NetFtCounters counters_;
  uint8_t rx_[64];
};

}  // namespace vsds::runtime
