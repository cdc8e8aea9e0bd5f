#pragma once
// Both ends of the vsds rig protocol (udp_protocol.h): UdpRigClient is the runtime's
// `udp://HOST:PORT` backend; RigServer serves any local RigBackend (the simulated rig in `vsds
// rig-server`, or real I/O on a separate machine) to one client at a time.
//
// Lock-step semantics, identical to an in-process rig: the client's Write() sends a COMMAND, the
// server applies it (the rig advances one period) and answers with the SENSOR sample the client's
// next Read() returns. In real-time mode (read_timeout_s = 0) Read() drains the socket without
// blocking and keeps the newest sample; a late or lost answer is "no new sample" for the watchdogs.
#include <atomic>
#include <cstdint>
#include <string>

#include "runtime/backend_registry.h"
#include "runtime/rig_backend.h"
#include "runtime/udp_protocol.h"

namespace vsds::runtime {

struct UdpRigClientOptions {
  std::string host = "127.0.0.1";  // server address (name or numeric)
  int port = 0;                    // server UDP port
  double rate_hz = 10000;          // announced in HELLO (the server may check it)
  // Lock-step: how long Read() waits for the answer to the previous COMMAND. 0 = never wait (real-
  // time mode: the loop's own period is the wait). 50 ms covers a loaded loopback by far.
  double read_timeout_s = 0.05;
  double start_timeout_s = 2.0;  // Start() gives up after this long without INFO + SENSOR
  double hello_retry_s = 0.1;    // HELLO is re-sent at this interval (UDP may lose it)
  bool IsValid(std::string* error) const;
};

// "udp://HOST:PORT" -> options (other fields default). InputError naming the URL when malformed.
UdpRigClientOptions ParseUdpRigUrl(const std::string& url);

class UdpRigClient : public RigBackend {
 public:
  explicit UdpRigClient(const UdpRigClientOptions& options);
  ~UdpRigClient() override;
  std::string Describe() const override;
  bool Start(std::string* error) override;
  ReadStatus Read(SensorFrame* frame) noexcept override;
  WriteStatus Write(const DriveCommand& command) noexcept override;
  void Stop() noexcept override;
  double plunge_m_per_count() const noexcept override { return info_.plunge_m_per_count; }
  double pitch_rad_per_count() const noexcept override { return info_.pitch_rad_per_count; }
  std::string diagnostics_key() const override { return "udp"; }
  std::vector<std::pair<std::string, uint64_t>> Diagnostics() const override;

  const udp::PacketCounters& counters() const noexcept { return counters_; }
  uint64_t send_errors() const noexcept { return send_errors_; }
  uint64_t commands_sent() const noexcept { return command_sequence_; }
  // Read() calls that returned no new sample (a late or lost answer).
  uint64_t reads_without_sample() const noexcept { return reads_without_sample_; }
  const udp::Info& info() const noexcept { return info_; }

 private:
  enum class Received { kNothing, kDropped, kNewSample };
  // Receives and handles one datagram if present (waiting up to timeout_ns): nothing arrived, a
  // datagram was consumed but not a new sample (malformed, replayed, INFO, older), or a new sample.
  Received ReceiveOne(int64_t timeout_ns) noexcept;

  UdpRigClientOptions options_;
  int fd_ = -1;
  uint64_t nonce_ = 0;
  uint64_t command_sequence_ = 0;  // our packet sequence
  uint64_t last_server_sequence_ = 0;
  udp::PacketCounters counters_;
  uint64_t send_errors_ = 0;
  uint64_t reads_without_sample_ = 0;
  udp::Info info_;
  bool have_info_ = false;
  bool have_sample_ = false;
  bool fresh_ = false;  // a sample arrived since the last Read()
  uint32_t status_ = 0;
  SensorFrame latest_;
  alignas(8) uint8_t rx_[udp::kMaxDatagramBytes];
  alignas(8) uint8_t tx_[udp::kMaxDatagramBytes];
};

struct RigServerOptions {
  std::string bind_host = "127.0.0.1";  // loopback by default: the rig I/O is not for the world
  int port = 0;                         // 0 = any free port (see RigServer::port())
  std::string rig_name = "sim";         // sent in INFO (max 31 characters)
  double rate_hz = 10000;           // the served rig's period; HELLO with another rate is refused
  bool exit_after_session = false;  // Serve() returns after the first client says BYE
  double poll_interval_s = 0.05;    // how often Serve() checks RequestStop()
  bool IsValid(std::string* error) const;
};

struct RigServerSummary {
  uint64_t sessions = 0;
  uint64_t commands_applied = 0;
  uint64_t foreign_packets = 0;  // from an address other than the session's client
  uint64_t refused_hellos = 0;   // HELLO with a different rate
  uint64_t rig_start_failures = 0;
  udp::PacketCounters counters;
  std::string BriefReport() const;
};

class RigServer {
 public:
  // `rig` must outlive the server; the server calls Start() on it for every new session.
  RigServer(RigBackend* rig, const RigServerOptions& options);
  ~RigServer();
  // Binds the socket (InputError when the address/port cannot be bound).
  void Bind();
  int port() const noexcept { return bound_port_; }
  // Serves until RequestStop() (or the first session ends, with exit_after_session). Blocking.
  RigServerSummary Serve();
  // Thread- and async-signal-safe.
  void RequestStop() noexcept { stop_.store(true); }

 private:
  RigBackend* rig_;
  RigServerOptions options_;
  int fd_ = -1;
  int bound_port_ = 0;
  std::atomic<bool> stop_{false};
};

// `--rig udp://HOST:PORT` (backend_registry.h): a UdpRigClient at the loop rate; lock-step Read()
// waits up to the request's read_timeout_s, real time never waits.
BackendEntry UdpBackendEntry();

}  // namespace vsds::runtime
