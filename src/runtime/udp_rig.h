#pragma once
// Both ends of the vsds rig protocol (udp_protocol.h): UdpRigClient is the runtime's
// `udp://HOST:PORT?key=FILE` backend; RigServer serves any local RigBackend (the simulated rig in
// `vsds rig-server`, or real I/O on a separate machine) to one client at a time. Both sides sign
// every datagram with the pair's shared key and drop (and count) whatever is not signed with it,
// belongs to another session, or replays an earlier datagram.
//
// Lock-step semantics, identical to an in-process rig: the client's Write() sends a COMMAND, the
// server applies it (the rig advances one period) and answers with the SENSOR sample the client's
// next Read() returns. In real-time mode (read_timeout_s = 0) Read() drains the socket without
// blocking and keeps the newest sample; a late or lost answer is "no new sample" for the watchdogs.
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/backend_registry.h"
#include "runtime/rig_backend.h"
#include "runtime/udp_protocol.h"

namespace vsds::runtime {

struct UdpRigClientOptions {
  std::string host = "127.0.0.1";  // server address (name or numeric)
  int port = 0;                    // server UDP port
  std::string key_path;            // the pair's shared key file (required; udp_protocol.h)
  double rate_hz = 10000;          // announced in HELLO (the server refuses another rate)
  // Announced in HELLO: the server refuses any command beyond these (and beyond its own limits).
  double voltage_limit_v[2] = {10, 10};
  // Lock-step: the wall-clock budget for waiting on the server's answers over a run of consecutive
  // Read()s without a new sample (refilled by every new sample). A dead server therefore costs
  // this once, not once per period: the loop's stale-sensor watchdog then runs out at loop speed.
  // 0 = never wait (real-time mode: the loop's own period is the wait).
  double read_timeout_s = 0.05;
  double start_timeout_s = 2.0;  // Start() gives up after this long without INFO + SENSOR
  double hello_retry_s = 0.1;    // HELLO is re-sent at this interval (UDP may lose it)
  bool IsValid(std::string* error) const;
};

// "udp://HOST:PORT" or "udp://HOST:PORT?key=FILE" -> options (other fields default). InputError
// naming the URL when malformed.
UdpRigClientOptions ParseUdpRigUrl(const std::string& url);

class UdpRigClient : public RigBackend {
 public:
  // Reads the key file: InputError when the options are invalid or the key file is missing or bad.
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
  std::vector<std::string> Warnings() const override {
    return key_warning_.empty() ? std::vector<std::string>{}
                                : std::vector<std::string>{key_warning_};
  }

  const udp::PacketCounters& counters() const noexcept { return counters_; }
  uint64_t send_errors() const noexcept { return send_errors_; }
  uint64_t commands_sent() const noexcept { return commands_sent_; }
  // Read() calls that returned no new sample (a late or lost answer).
  uint64_t reads_without_sample() const noexcept { return reads_without_sample_; }
  // Receives that found the server's port closed (ICMP port unreachable: the server is gone).
  uint64_t server_unreachable() const noexcept { return server_unreachable_; }
  // Answers whose status said the server refused the command (out of range): a kIoError Read().
  uint64_t commands_refused() const noexcept { return commands_refused_; }
  const udp::Info& info() const noexcept { return info_; }
  const udp::SessionNonce& session() const noexcept { return session_; }
  // Key-file warning (group/other readable), "" when none.
  const std::string& key_warning() const noexcept { return key_warning_; }

 private:
  enum class Received { kNothing, kDropped, kNewSample };
  // Receives and handles one datagram if present (waiting up to timeout_ns): nothing arrived, a
  // datagram was consumed but not a new sample (rejected, INFO, older), or a new sample.
  Received ReceiveOne(int64_t timeout_ns) noexcept;
  void Close() noexcept;

  UdpRigClientOptions options_;
  udp::Authenticator auth_;
  std::string key_warning_;
  int fd_ = -1;
  udp::SessionNonce session_;  // client nonce from Start(), server nonce from INFO
  uint64_t tx_sequence_ = 0;   // our packet sequence in this session
  uint64_t commands_sent_ = 0;
  uint64_t last_server_sequence_ = 0;
  udp::PacketCounters counters_;
  uint64_t send_errors_ = 0;
  uint64_t reads_without_sample_ = 0;
  uint64_t server_unreachable_ = 0;
  uint64_t commands_refused_ = 0;
  int64_t wait_budget_ns_ = 0;  // lock-step: what is left of read_timeout_s in this stale run
  bool unreachable_ = false;    // the last receive found the port closed
  udp::Info info_;
  bool have_info_ = false;
  bool have_sample_ = false;
  bool fresh_ = false;       // a sample arrived since the last Read()
  uint32_t superseded_ = 0;  // new samples since the last Read() replaced by a newer one
  uint32_t status_ = 0;
  SensorFrame latest_;
  alignas(8) uint8_t rx_[udp::kMaxDatagramBytes];
  alignas(8) uint8_t tx_[udp::kMaxDatagramBytes];
};

struct RigServerOptions {
  std::string bind_host = "127.0.0.1";  // loopback by default: the rig I/O is not for the world
  int port = 0;                         // 0 = any free port (see RigServer::port())
  std::vector<uint8_t> key;             // the pair's shared key (required; udp::LoadKeyFile)
  std::string rig_name = "sim";         // sent in INFO (max 31 characters)
  double rate_hz = 10000;  // the served rig's period; HELLO with another (or non-finite) rate is
                           // refused
  // Absolute output limits of the served rig: a session's limits are the client's announced ones,
  // never beyond these. A command outside them (or non-finite) is refused: zero volts, status 2.
  double voltage_limit_v[2] = {10, 10};
  // Command watchdog: this long without a valid command in a session, the server writes zero volts
  // (once, counted, logged) instead of holding the last command. 0.2 s = 2000 periods at 10 kHz:
  // far beyond any scheduling stall of a live client, short against the airfoil's 0.4 s period.
  double command_timeout_s = 0.2;
  // The session ends after this long without any valid datagram from its client (its BYE lost or
  // the client dead); until then a HELLO from anyone else is refused, not a takeover.
  double session_timeout_s = 2.0;
  bool exit_after_session = false;  // Serve() returns after the first session ends
  double poll_interval_s = 0.05;    // how often Serve() checks RequestStop()
  // Receives one line per event (session start/end, watchdog, refused HELLO, warnings). Called from
  // Serve()'s thread; may be empty.
  std::function<void(const std::string&)> log;
  bool IsValid(std::string* error) const;
};

struct RigServerSummary {
  uint64_t sessions = 0;
  uint64_t commands_applied = 0;
  uint64_t commands_refused = 0;   // non-finite or beyond the session's voltage limits
  uint64_t foreign_packets = 0;    // authentic, but from an address other than the session's client
  uint64_t refused_hellos = 0;     // HELLO with another rate, bad limits, or a reused nonce
  uint64_t takeovers_refused = 0;  // HELLO from another address/port during a session
  uint64_t watchdog_zeroings = 0;  // command watchdog expiries (outputs zeroed)
  uint64_t session_timeouts = 0;   // sessions ended without BYE
  uint64_t rig_start_failures = 0;
  udp::PacketCounters counters;
  std::string BriefReport() const;
};

class RigServer {
 public:
  // `rig` must outlive the server; the server calls Start() on it for every new session.
  RigServer(RigBackend* rig, const RigServerOptions& options);
  ~RigServer();
  // Binds the socket (InputError when the options are invalid or the address/port cannot be
  // bound). Logs a warning when the address is not a loopback address.
  void Bind();
  int port() const noexcept { return bound_port_; }
  bool loopback() const noexcept { return loopback_; }
  // Serves until RequestStop() (or the first session ends, with exit_after_session). Blocking.
  RigServerSummary Serve();
  // Thread- and async-signal-safe.
  void RequestStop() noexcept { stop_.store(true); }

 private:
  void Log(const std::string& line) const;

  RigBackend* rig_;
  RigServerOptions options_;
  udp::Authenticator auth_;
  int fd_ = -1;
  int bound_port_ = 0;
  bool loopback_ = true;
  std::atomic<bool> stop_{false};
};

// `--rig udp://HOST:PORT` (backend_registry.h): a UdpRigClient at the loop rate; lock-step Read()
// waits up to the request's read_timeout_s, real time never waits.
BackendEntry UdpBackendEntry();

}  // namespace vsds::runtime
