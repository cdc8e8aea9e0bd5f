#include "runtime/udp_rig.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <iterator>
#include <sstream>

#include "common/error.h"
#include "runtime/timing.h"

namespace vsds::runtime {

namespace {
bool ResolveIpv4(const std::string& host, int port, sockaddr_in* addr, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || res == nullptr) {
    *error = "cannot resolve '" + host + "': " + gai_strerror(rc);
    return false;
  }
  std::memcpy(addr, res->ai_addr, sizeof(sockaddr_in));
  freeaddrinfo(res);
  return true;
}

std::string Endpoint(const sockaddr_in& a) {
  char ip[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &a.sin_addr, ip, sizeof(ip));
  return std::string(ip) + ":" + std::to_string(ntohs(a.sin_port));
}

bool SameEndpoint(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

bool FiniteVoltageLimits(const double v[2]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && v[0] > 0 && v[1] > 0;
}

// Writes a line to the server's log callback when there is one (RigServer::Log and ServeLoop).
void LogTo(const RigServerOptions& options, const std::string& line) {
  if (options.log) options.log(line);
}
}  // namespace

bool UdpRigClientOptions::IsValid(std::string* error) const {
  if (host.empty()) {
    *error = "udp rig: empty host";
    return false;
  }
  if (port < 1 || port > 65535) {
    *error = "udp rig: port must be in [1, 65535]";
    return false;
  }
  if (key_path.empty()) {
    *error = "udp rig udp://" + host + ":" + std::to_string(port) +
             ": no key: both ends sign every datagram with a shared key; name its file with "
             "udp://HOST:PORT?key=FILE (the one `vsds rig-server --key FILE` uses)";
    return false;
  }
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || !(read_timeout_s >= 0) ||
      !(start_timeout_s > 0) || !(hello_retry_s > 0)) {
    *error = "udp rig: rate and timeouts must be positive";
    return false;
  }
  if (!FiniteVoltageLimits(voltage_limit_v)) {
    *error = "udp rig: voltage limits must be positive numbers";
    return false;
  }
  return true;
}

UdpRigClientOptions ParseUdpRigUrl(const std::string& url) {
  const std::string prefix = "udp://";
  if (url.compare(0, prefix.size(), prefix) != 0) {
    throw InputError("--rig '" + url + "': expected sim, ideal or udp://HOST:PORT?key=FILE");
  }
  std::string rest = url.substr(prefix.size());
  UdpRigClientOptions o;
  const size_t query = rest.find('?');
  if (query != std::string::npos) {
    const std::string q = rest.substr(query + 1);
    rest = rest.substr(0, query);
    if (q.compare(0, 4, "key=") != 0 || q.size() == 4) {
      throw InputError("--rig '" + url + "': expected ?key=FILE after udp://HOST:PORT, got '?" + q +
                       "'");
    }
    o.key_path = q.substr(4);
  }
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= rest.size()) {
    throw InputError("--rig '" + url + "': expected udp://HOST:PORT?key=FILE");
  }
  o.host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (end == port.c_str() || *end != '\0' || p < 1 || p > 65535) {
    throw InputError("--rig '" + url + "': port '" + port + "' is not in [1, 65535]");
  }
  o.port = int(p);
  return o;
}

UdpRigClient::UdpRigClient(const UdpRigClientOptions& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw InputError(error);
  auth_ = udp::Authenticator(udp::LoadKeyFile(options_.key_path, &key_warning_));
}

UdpRigClient::~UdpRigClient() { Stop(); }

std::string UdpRigClient::Describe() const {
  return "udp://" + options_.host + ":" + std::to_string(options_.port);
}

bool UdpRigClient::Start(std::string* error) {
  Stop();
  sockaddr_in addr{};
  if (!ResolveIpv4(options_.host, options_.port, &addr, error)) return false;
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    *error = std::string("udp rig: socket: ") + std::strerror(errno);
    return false;
  }
  // connect(): the kernel delivers only datagrams from the server's address and port (any other
  // source never reaches this socket) and send/recv skip the address.
  if (connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    *error = Describe() + ": connect: " + std::strerror(errno);
    Close();
    return false;
  }
  session_ = udp::SessionNonce{udp::RandomNonce(), 0};
  tx_sequence_ = 0;
  commands_sent_ = 0;
  last_server_sequence_ = 0;
  counters_ = udp::PacketCounters();
  have_info_ = have_sample_ = fresh_ = false;
  superseded_ = 0;
  unreachable_ = false;
  const int64_t start = MonotonicNowNs();
  const int64_t deadline = start + int64_t(options_.start_timeout_s * 1e9);
  int64_t next_hello = start;
  while (!(have_info_ && have_sample_)) {
    const int64_t now = MonotonicNowNs();
    if (now >= deadline) {
      *error = Describe() + ": no valid answer from the rig server within " +
               std::to_string(options_.start_timeout_s) + " s";
      if (counters_.bad_version > 0) {
        *error += ": it speaks protocol version " + std::to_string(counters_.last_bad_version) +
                  ", this client version " + std::to_string(udp::kProtocolVersion) +
                  " (update the older side)";
      } else if (counters_.unauthenticated > 0) {
        *error += ": " + std::to_string(counters_.unauthenticated) +
                  " answer(s) not signed with our key (do both ends use the same key file?)";
      } else {
        *error += " (is `vsds rig-server` running, with the same key and --rate-hz?)";
      }
      Close();
      return false;
    }
    if (now >= next_hello) {
      udp::Hello hello;
      hello.rate_hz = options_.rate_hz;
      hello.voltage_limit_v[0] = options_.voltage_limit_v[0];
      hello.voltage_limit_v[1] = options_.voltage_limit_v[1];
      const size_t n = udp::EncodeHello(auth_, session_, ++tx_sequence_, hello, tx_);
      if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
      next_hello = now + int64_t(options_.hello_retry_s * 1e9);
    }
    const int64_t wait = std::min(next_hello, deadline) - now;
    if (ReceiveOne(wait > 0 ? wait : 0) == Received::kNothing && unreachable_) {
      unreachable_ = false;  // nobody listens yet: wait out the retry interval instead of spinning
      const int64_t left = std::min(next_hello, deadline) - MonotonicNowNs();
      if (left > 0) {
        timespec ts{time_t(left / 1000000000LL), long(left % 1000000000LL)};
        nanosleep(&ts, nullptr);
      }
    }
  }
  fresh_ = true;  // the first sample is for the first Read()
  wait_budget_ns_ = int64_t(options_.read_timeout_s * 1e9);
  return true;
}

UdpRigClient::Received UdpRigClient::ReceiveOne(int64_t timeout_ns) noexcept {
  ssize_t n = recv(fd_, rx_, sizeof(rx_), MSG_DONTWAIT | MSG_TRUNC);
  if (n < 0 && errno == ECONNREFUSED) {
    // ICMP port unreachable for one of our datagrams: nobody listens at the server's port.
    ++server_unreachable_;
    unreachable_ = true;
    return Received::kNothing;
  }
  if (n < 0) {
    if ((errno != EAGAIN && errno != EWOULDBLOCK) || timeout_ns <= 0) return Received::kNothing;
    pollfd p{fd_, POLLIN, 0};
    timespec ts{time_t(timeout_ns / 1000000000LL), long(timeout_ns % 1000000000LL)};
    if (ppoll(&p, 1, &ts, nullptr) <= 0) return Received::kNothing;
    n = recv(fd_, rx_, sizeof(rx_), MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
      if (errno == ECONNREFUSED) {
        ++server_unreachable_;
        unreachable_ = true;
      }
      return Received::kNothing;
    }
  }
  unreachable_ = false;
  // MSG_TRUNC makes recv return the real length of an oversized datagram, so "long" is detected.
  udp::Header h;
  if (!udp::ValidateDatagram(auth_, rx_, size_t(n), &h, &counters_)) return Received::kDropped;
  if (h.type != udp::PacketType::kSensor && h.type != udp::PacketType::kInfo) {
    ++counters_.bad_type;
    return Received::kDropped;
  }
  if (h.type == udp::PacketType::kInfo && !have_info_ && h.session.client == session_.client &&
      h.session.server != 0) {
    // The server's answer to our HELLO names the session: from now on only it is accepted.
    session_.server = h.session.server;
  }
  if (!udp::AcceptInSession(h, session_, &last_server_sequence_, &counters_)) {
    return Received::kDropped;
  }
  if (h.type == udp::PacketType::kInfo) {
    udp::DecodeInfo(rx_, &info_);
    have_info_ = true;
    return Received::kDropped;
  }
  udp::Sensor s;
  udp::DecodeSensor(rx_, &s);
  // An older sample (a retried HELLO answered twice) never replaces a newer one.
  if (have_sample_ && s.frame.sequence <= latest_.sequence) return Received::kDropped;
  if (fresh_) ++superseded_;  // the previous new sample was never read: drained, not lost
  latest_ = s.frame;
  status_ = s.status;
  if (status_ == udp::kStatusCommandRefused) ++commands_refused_;
  have_sample_ = true;
  fresh_ = true;
  return Received::kNewSample;
}

ReadStatus UdpRigClient::Read(SensorFrame* frame) noexcept {
  if (fd_ < 0) return ReadStatus::kIoError;
  // Lock-step: wait (bounded by what is left of the budget) for the answer to the last command;
  // real-time: do not wait at all. A closed port ends the wait at once.
  if (!fresh_ && options_.read_timeout_s > 0 && wait_budget_ns_ > 0) {
    const int64_t start = MonotonicNowNs();
    const int64_t deadline = start + wait_budget_ns_;
    while (!fresh_ && !unreachable_) {
      const int64_t left = deadline - MonotonicNowNs();
      if (left <= 0) break;
      ReceiveOne(left);
    }
    wait_budget_ns_ = unreachable_ ? 0 : std::max<int64_t>(0, deadline - MonotonicNowNs());
  }
  // Drain whatever else is queued: the newest sample wins.
  // Bounded: a flood of datagrams cannot keep the loop here (the socket buffer holds ~200).
  for (int i = 0; i < 256 && ReceiveOne(0) != Received::kNothing; ++i) {
  }
  if (!fresh_) {
    ++reads_without_sample_;
    return ReadStatus::kNoNewSample;
  }
  fresh_ = false;
  wait_budget_ns_ = int64_t(options_.read_timeout_s * 1e9);
  *frame = latest_;
  frame->superseded = superseded_;
  superseded_ = 0;
  return status_ == udp::kStatusOk ? ReadStatus::kNewSample : ReadStatus::kIoError;
}

WriteStatus UdpRigClient::Write(const DriveCommand& command) noexcept {
  if (fd_ < 0) return WriteStatus::kIoError;
  udp::Command c;
  c.u_v[0] = command.u_v[0];
  c.u_v[1] = command.u_v[1];
  c.flags = (command.brake ? udp::kCommandBrake : 0u) |
            (command.tunnel_stop ? udp::kCommandTunnelStop : 0u);
  const size_t n = udp::EncodeCommand(auth_, session_, ++tx_sequence_, c, tx_);
  ++commands_sent_;
  // A lost or refused datagram is left to the stale-sensor watchdog, not an immediate fault.
  if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
  return WriteStatus::kOk;
}

void UdpRigClient::Close() noexcept {
  if (fd_ < 0) return;
  close(fd_);
  fd_ = -1;
}

void UdpRigClient::Stop() noexcept {
  if (fd_ < 0) return;
  const size_t n = udp::EncodeBye(auth_, session_, ++tx_sequence_, tx_);
  if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
  Close();
}

// ---------------------------------------------------------------------------------------------
bool RigServerOptions::IsValid(std::string* error) const {
  if (port < 0 || port > 65535) {
    *error = "rig server: port must be in [0, 65535]";
    return false;
  }
  if (key.size() < 16) {
    *error = "rig server: a shared key of at least 16 bytes is required (--key FILE)";
    return false;
  }
  if (rig_name.size() > 31) {
    *error = "rig server: rig name longer than 31 characters";
    return false;
  }
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || !(poll_interval_s > 0)) {
    *error = "rig server: rate_hz and poll_interval_s must be > 0";
    return false;
  }
  if (!(command_timeout_s > 0) || !(session_timeout_s >= command_timeout_s) ||
      !std::isfinite(session_timeout_s)) {
    *error = "rig server: expected 0 < command timeout <= session timeout (finite)";
    return false;
  }
  if (!FiniteVoltageLimits(voltage_limit_v)) {
    *error = "rig server: voltage limits must be positive numbers";
    return false;
  }
  return true;
}

std::string RigServerSummary::BriefReport() const {
  std::ostringstream s;
  s << "rig server: " << sessions << " session(s), " << commands_applied << " commands applied, "
    << commands_refused << " refused, " << counters.malformed() << " malformed, "
    << counters.unauthenticated << " unauthenticated, " << counters.cross_session
    << " cross-session, " << counters.replayed << " replayed, " << counters.lost << " lost, "
    << foreign_packets << " foreign, " << takeovers_refused << " takeover(s) refused, "
    << refused_hellos << " HELLO(s) refused, " << watchdog_zeroings << " watchdog zeroing(s), "
    << session_timeouts << " session timeout(s)";
  return s.str();
}

RigServer::RigServer(RigBackend* rig, const RigServerOptions& options)
    : rig_(rig), options_(options) {}

RigServer::~RigServer() {
  if (fd_ >= 0) close(fd_);
}

void RigServer::Log(const std::string& line) const { LogTo(options_, line); }

void RigServer::Bind() {
  std::string error;
  if (!options_.IsValid(&error)) throw InputError(error);
  auth_ = udp::Authenticator(options_.key);
  sockaddr_in addr{};
  if (!ResolveIpv4(options_.bind_host, options_.port, &addr, &error)) throw InputError(error);
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw Error(std::string("rig server: socket: ") + std::strerror(errno));
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    throw InputError("rig server: cannot bind " + options_.bind_host + ":" +
                     std::to_string(options_.port) + ": " + std::strerror(errno));
  }
  socklen_t len = sizeof(addr);
  getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  bound_port_ = ntohs(addr.sin_port);
  loopback_ = (ntohl(addr.sin_addr.s_addr) >> 24) == 127;  // 127.0.0.0/8
  if (!loopback_) {
    Log("warning: bound to " + Endpoint(addr) +
        ", not a loopback address: hosts on that network can reach the rig (every datagram is "
        "still authenticated with the key; keep the key file private)");
  }
}

namespace {
// The state of one RigServer::Serve() call and its steps: wait for a datagram or the next
// watchdog deadline, expire the session, receive and validate, then one step per message type
// (HELLO, COMMAND, BYE). The session state lives here rather than in RigServer so that a Serve()
// starts from no session, as before.
class ServeLoop {
 public:
  ServeLoop(int fd, RigBackend* rig, const RigServerOptions& options,
            const udp::Authenticator& auth)
      : fd_(fd),
        rig_(rig),
        options_(options),
        auth_(auth),
        command_timeout_ns_(int64_t(options.command_timeout_s * 1e9)),
        session_timeout_ns_(int64_t(options.session_timeout_s * 1e9)) {}

  // Serves until `stop` (or the first session ends, with exit_after_session).
  RigServerSummary Run(const std::atomic<bool>& stop) {
    while (!stop.load()) {
      const int64_t wait_ns = WaitNs();
      pollfd p{fd_, POLLIN, 0};
      timespec ts{time_t(wait_ns / 1000000000LL), long(wait_ns % 1000000000LL)};
      const int ready = ppoll(&p, 1, &ts, nullptr);
      if (CheckWatchdogs()) break;
      if (ready <= 0) continue;
      sockaddr_in from{};
      udp::Header h;
      if (!Receive(&from, &h)) continue;
      if (HandleDatagram(from, h)) break;
    }
    return summary_;
  }

 private:
  void Log(const std::string& line) const { LogTo(options_, line); }

  void SendToClient(size_t n) {
    sendto(fd_, tx_, n, 0, reinterpret_cast<const sockaddr*>(&client_), sizeof(client_));
  }

  // Zero volts; `lost_client` also engages the brake and stops the tunnel: nobody regulates the
  // springs any more.
  void ZeroOutputs(bool lost_client = false) {
    DriveCommand zero;
    zero.brake = zero.tunnel_stop = lost_client;
    rig_->Write(zero);
    zeroed_ = true;
  }

  void EndSession(const std::string& why) {
    if (!zeroed_) ZeroOutputs();
    in_session_ = false;
    Log("session " + std::to_string(summary_.sessions) + " with " + Endpoint(client_) +
        " ended: " + why);
  }

  // How long to wait for a datagram: the poll interval (so that a stop request is seen), shorter
  // when a watchdog deadline of the session comes first.
  int64_t WaitNs() const {
    int64_t wait_ns = int64_t(options_.poll_interval_s * 1e9);
    if (in_session_) {
      const int64_t now = MonotonicNowNs();
      if (!zeroed_) wait_ns = std::min(wait_ns, last_command_ns_ + command_timeout_ns_ - now);
      wait_ns = std::min(wait_ns, last_valid_ns_ + session_timeout_ns_ - now);
      wait_ns = std::max<int64_t>(wait_ns, 0);
    }
    return wait_ns;
  }

  // Watchdog step: zero the outputs when no valid command came for command_timeout_s, end the
  // session when no valid datagram came for session_timeout_s. True when Serve must return.
  bool CheckWatchdogs() {
    if (!in_session_) return false;
    const int64_t now = MonotonicNowNs();
    if (!zeroed_ && now - last_command_ns_ >= command_timeout_ns_) {
      ZeroOutputs(/*lost_client=*/true);
      ++summary_.watchdog_zeroings;
      Log("command watchdog: no valid command from " + Endpoint(client_) + " for " +
          std::to_string(options_.command_timeout_s) +
          " s: outputs zeroed, brake engaged, tunnel stop requested");
    }
    if (now - last_valid_ns_ >= session_timeout_ns_) {
      ++summary_.session_timeouts;
      EndSession("no datagram for " + std::to_string(options_.session_timeout_s) + " s");
      if (options_.exit_after_session) return true;
    }
    return false;
  }

  // Receive step: one datagram into rx_, validated (framing, version, authentication) into *h.
  // False when there is nothing valid; the first foreign-version datagram is logged, because
  // that is a client to update rather than noise.
  bool Receive(sockaddr_in* from, udp::Header* h) {
    socklen_t from_len = sizeof(*from);
    const ssize_t n =
        recvfrom(fd_, rx_, sizeof(rx_), MSG_TRUNC, reinterpret_cast<sockaddr*>(from), &from_len);
    if (n < 0) return false;
    const uint64_t bad_version_before = summary_.counters.bad_version;
    if (!udp::ValidateDatagram(auth_, rx_, size_t(n), h, &summary_.counters)) {
      if (summary_.counters.bad_version > bad_version_before && bad_version_before == 0) {
        Log("refused a protocol version " + std::to_string(summary_.counters.last_bad_version) +
            " datagram from " + Endpoint(*from) + ": this server speaks version " +
            std::to_string(udp::kProtocolVersion) + " (update the client)");
      }
      return false;
    }
    return true;
  }

  // Dispatch step: HELLO from anyone, everything else only from the session's client. True when
  // Serve must return.
  bool HandleDatagram(const sockaddr_in& from, const udp::Header& h) {
    const bool from_client = in_session_ && SameEndpoint(from, client_);
    if (h.type == udp::PacketType::kHello) {
      HandleHello(from, h, from_client);
      return false;
    }
    if (!from_client) {
      ++summary_.foreign_packets;
      return false;
    }
    if (h.type == udp::PacketType::kCommand) {
      HandleCommand(h);
    } else if (h.type == udp::PacketType::kBye) {
      return HandleBye(h);
    } else {
      ++summary_.counters.bad_type;  // INFO/SENSOR are server->client only
    }
    return false;
  }

  // HELLO step: a takeover by another endpoint is refused; a retried HELLO of the current session
  // (our answer was lost) is answered again without a restart; any other HELLO starts a session.
  // The answer is INFO then a first SENSOR.
  void HandleHello(const sockaddr_in& from, const udp::Header& h, bool from_client) {
    udp::Hello hello;
    udp::DecodeHello(rx_, &hello);
    if (in_session_ && !from_client) {
      ++summary_.takeovers_refused;
      Log("refused a HELLO from " + Endpoint(from) + ": the rig is in a session with " +
          Endpoint(client_));
      return;
    }
    if (from_client && h.session.client == session_.client) {
      if (!udp::AcceptInSession(h, udp::SessionNonce{session_.client, 0}, &last_client_seq_,
                                &summary_.counters)) {
        return;
      }
      last_valid_ns_ = MonotonicNowNs();
    } else if (!StartSession(from, h, hello)) {
      return;
    }
    SendInfoAndSensor();
  }

  // Why a session-starting HELLO is refused (empty: accepted): the rate must be the rig's, the
  // limits positive numbers, the nonce well-formed and not one of a recent session (a replay).
  std::string HelloRefusal(const udp::Header& h, const udp::Hello& hello) const {
    if (!std::isfinite(hello.rate_hz) ||
        std::fabs(hello.rate_hz - options_.rate_hz) > 1e-9 * options_.rate_hz) {
      return "rate_hz " + std::to_string(hello.rate_hz) + " (the rig runs at " +
             std::to_string(options_.rate_hz) + " Hz)";
    }
    if (!FiniteVoltageLimits(hello.voltage_limit_v)) return "voltage limits not positive numbers";
    if (h.session.client == 0 || h.session.server != 0) return "malformed session nonce";
    if (std::find(std::begin(used_nonces_), std::end(used_nonces_), h.session.client) !=
        std::end(used_nonces_)) {
      return "the nonce of an earlier session (a replayed HELLO)";
    }
    return "";
  }

  // New-session step of HELLO: checks the HELLO, ends a running session, starts the rig and sets
  // the session's nonce, sequence numbers and limits (the smaller of the client's and the
  // server's). False when the HELLO gets no answer (refused, rig start or first read failed).
  bool StartSession(const sockaddr_in& from, const udp::Header& h, const udp::Hello& hello) {
    const std::string refusal = HelloRefusal(h, hello);
    if (!refusal.empty()) {
      ++summary_.refused_hellos;
      Log("refused a HELLO from " + Endpoint(from) + ": " + refusal);
      return false;
    }
    if (in_session_) EndSession("the client started a new session");
    std::string error;
    if (!rig_->Start(&error) || !FloorCounts(&error)) {
      ++summary_.rig_start_failures;
      Log("rig start failed: " + error);
      return false;
    }
    client_ = from;
    session_ = udp::SessionNonce{h.session.client, udp::RandomNonce()};
    used_nonces_[used_pos_++ % 64] = h.session.client;
    last_client_seq_ = h.sequence;
    ++summary_.counters.accepted;
    tx_seq_ = 0;
    for (int i = 0; i < 2; ++i) {
      limit_v_[i] = std::min(hello.voltage_limit_v[i], options_.voltage_limit_v[i]);
    }
    in_session_ = true;
    zeroed_ = true;
    refusal_logged_ = false;
    last_command_ns_ = last_valid_ns_ = MonotonicNowNs();
    ++summary_.sessions;
    Log("session " + std::to_string(summary_.sessions) + " with " + Endpoint(client_) +
        " (limits " + std::to_string(limit_v_[0]) + " V, " + std::to_string(limit_v_[1]) + " V)");
    return rig_->Read(&frame_) != ReadStatus::kIoError;
  }

  // The protocol's INFO carries the encoder scales only: its client reads the counts as floor
  // counts (RigBackend::encoder_quantization's default), so a rig that rounds is not served.
  bool FloorCounts(std::string* error) const {
    for (int i = 0; i < 2; ++i) {
      if (rig_->encoder_quantization(i) != EncoderQuantization::kFloor) {
        *error = rig_->Describe() + ": " + (i == 0 ? "plunge" : "pitch") +
                 " encoder rounds; the UDP rig protocol carries floor counts only";
        return false;
      }
    }
    return true;
  }

  // The answer to a HELLO: the rig's description, then the latest sensor frame.
  void SendInfoAndSensor() {
    udp::Info info;
    info.plunge_m_per_count = rig_->plunge_m_per_count();
    info.pitch_rad_per_count = rig_->pitch_rad_per_count();
    info.rate_hz = options_.rate_hz;
    info.command_timeout_s = options_.command_timeout_s;
    std::strncpy(info.rig_name, options_.rig_name.c_str(), sizeof(info.rig_name) - 1);
    SendToClient(udp::EncodeInfo(auth_, session_, ++tx_seq_, info, tx_));
    udp::Sensor s;
    s.frame = frame_;
    SendToClient(udp::EncodeSensor(auth_, session_, ++tx_seq_, s, tx_));
  }

  // COMMAND step: a command within the session's limits is written to the rig, any other one is
  // replaced by zero volts (logged once per session); the answer is the sensor frame read after
  // the write, with the status and the command's sequence number.
  void HandleCommand(const udp::Header& h) {
    if (!udp::AcceptInSession(h, session_, &last_client_seq_, &summary_.counters)) return;
    udp::Command c;
    udp::DecodeCommand(rx_, &c);
    DriveCommand dc;
    uint32_t status = udp::kStatusOk;
    if ((c.flags & udp::kCommandZeroOutput) == 0) {
      dc.u_v[0] = c.u_v[0];
      dc.u_v[1] = c.u_v[1];
    }
    bool in_range = true;
    for (int i = 0; i < 2; ++i) {
      // Written so that NaN fails: only a finite value within the limit passes.
      if (!(std::fabs(dc.u_v[i]) <= limit_v_[i])) in_range = false;
    }
    if (!in_range) {
      if (!refusal_logged_) {
        Log("refused command " + std::to_string(h.sequence) + " (" + std::to_string(dc.u_v[0]) +
            " V, " + std::to_string(dc.u_v[1]) + " V): beyond the session's limits; zero volts");
        refusal_logged_ = true;
      }
      ++summary_.commands_refused;
      dc = DriveCommand();
      status = udp::kStatusCommandRefused;
    } else {
      ++summary_.commands_applied;
    }
    // The safety outputs pass even with refused voltages: a refusal never lifts a brake.
    dc.brake = (c.flags & udp::kCommandBrake) != 0;
    dc.tunnel_stop = (c.flags & udp::kCommandTunnelStop) != 0;
    if (rig_->Write(dc) != WriteStatus::kOk) status = udp::kStatusRigError;
    if (rig_->Read(&frame_) == ReadStatus::kIoError) status = udp::kStatusRigError;
    last_command_ns_ = last_valid_ns_ = MonotonicNowNs();
    zeroed_ = status == udp::kStatusCommandRefused;
    udp::Sensor s;
    s.frame = frame_;
    s.status = status;
    s.command_sequence = h.sequence;
    SendToClient(udp::EncodeSensor(auth_, session_, ++tx_seq_, s, tx_));
  }

  // BYE step: zero the outputs and end the session. True when Serve must return.
  bool HandleBye(const udp::Header& h) {
    if (!udp::AcceptInSession(h, session_, &last_client_seq_, &summary_.counters)) return false;
    ZeroOutputs();
    EndSession("BYE");
    return options_.exit_after_session;
  }

  const int fd_;
  RigBackend* const rig_;
  const RigServerOptions& options_;
  const udp::Authenticator& auth_;
  const int64_t command_timeout_ns_;
  const int64_t session_timeout_ns_;
  RigServerSummary summary_;
  uint8_t rx_[udp::kMaxDatagramBytes];
  uint8_t tx_[udp::kMaxDatagramBytes];
  bool in_session_ = false;
  sockaddr_in client_{};
  udp::SessionNonce session_;
  uint64_t last_client_seq_ = 0, tx_seq_ = 0;
  double limit_v_[2] = {0, 0};  // this session's: min(client's announced, server's absolute)
  int64_t last_command_ns_ = 0, last_valid_ns_ = 0;
  bool zeroed_ = true;  // outputs are at zero volts (watchdog fired or no command yet applied)
  bool refusal_logged_ = false;
  // Client nonces of recent sessions: a replayed HELLO of an earlier session cannot start a new
  // one.
  uint64_t used_nonces_[64] = {0};
  size_t used_pos_ = 0;
  SensorFrame frame_;
};
}  // namespace

RigServerSummary RigServer::Serve() {
  VSDS_CHECK(fd_ >= 0, "RigServer::Serve before Bind");
  ServeLoop loop(fd_, rig_, options_, auth_);
  return loop.Run(stop_);
}

std::vector<std::pair<std::string, uint64_t>> UdpRigClient::Diagnostics() const {
  const udp::PacketCounters& k = counters_;
  return {{"accepted", k.accepted},
          {"lost", k.lost},
          {"replayed", k.replayed},
          {"short", k.short_packets},
          {"long", k.long_packets},
          {"bad_magic", k.bad_magic},
          {"bad_version", k.bad_version},
          {"bad_type", k.bad_type},
          {"bad_crc", k.bad_crc},
          {"unauthenticated", k.unauthenticated},
          {"cross_session", k.cross_session},
          {"server_unreachable", server_unreachable_},
          {"commands_refused", commands_refused_},
          {"send_errors", send_errors_},
          {"commands_sent", commands_sent()},
          {"reads_without_sample", reads_without_sample_}};
}

BackendEntry UdpBackendEntry() {
  return {"udp://", "udp://HOST:PORT?key=FILE",
          "the vsds rig protocol to a rig server (vsds rig-server), every datagram signed with the "
          "shared key in FILE",
          [](const BackendRequest& r) -> std::unique_ptr<RigBackend> {
            UdpRigClientOptions o = ParseUdpRigUrl(r.spec);
            o.rate_hz = r.rate_hz;
            o.read_timeout_s = r.realtime ? 0 : r.read_timeout_s;
            o.voltage_limit_v[0] = r.voltage_max_v[0];
            o.voltage_limit_v[1] = r.voltage_max_v[1];
            return std::make_unique<UdpRigClient>(o);
          }};
}

}  // namespace vsds::runtime
