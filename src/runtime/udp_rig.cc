#include "runtime/udp_rig.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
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
  if (!(rate_hz > 0) || !(read_timeout_s >= 0) || !(start_timeout_s > 0) || !(hello_retry_s > 0)) {
    *error = "udp rig: rate and timeouts must be positive";
    return false;
  }
  return true;
}

UdpRigClientOptions ParseUdpRigUrl(const std::string& url) {
  const std::string prefix = "udp://";
  if (url.compare(0, prefix.size(), prefix) != 0) {
    throw InputError("--rig '" + url + "': expected sim, ideal or udp://HOST:PORT");
  }
  const std::string rest = url.substr(prefix.size());
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= rest.size()) {
    throw InputError("--rig '" + url + "': expected udp://HOST:PORT");
  }
  UdpRigClientOptions o;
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

UdpRigClient::UdpRigClient(const UdpRigClientOptions& options) : options_(options) {}

UdpRigClient::~UdpRigClient() { Stop(); }

std::string UdpRigClient::Describe() const {
  return "udp://" + options_.host + ":" + std::to_string(options_.port);
}

bool UdpRigClient::Start(std::string* error) {
  if (!options_.IsValid(error)) return false;
  Stop();
  sockaddr_in addr{};
  if (!ResolveIpv4(options_.host, options_.port, &addr, error)) return false;
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    *error = std::string("udp rig: socket: ") + std::strerror(errno);
    return false;
  }
  // connect() filters datagrams to the server's address and lets send/recv skip the address.
  if (connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    *error = Describe() + ": connect: " + std::strerror(errno);
    Stop();
    return false;
  }
  nonce_ = uint64_t(MonotonicNowNs()) ^ (uint64_t(getpid()) << 40);
  command_sequence_ = 0;
  last_server_sequence_ = 0;
  counters_ = udp::PacketCounters();
  have_info_ = have_sample_ = fresh_ = false;
  const int64_t start = MonotonicNowNs();
  const int64_t deadline = start + int64_t(options_.start_timeout_s * 1e9);
  int64_t next_hello = start;
  while (!(have_info_ && have_sample_)) {
    const int64_t now = MonotonicNowNs();
    if (now >= deadline) {
      *error = Describe() + ": no answer from the rig server within " +
               std::to_string(options_.start_timeout_s) + " s (is `vsds rig-server` running?)";
      Stop();
      return false;
    }
    if (now >= next_hello) {
      udp::Hello hello;
      hello.rate_hz = options_.rate_hz;
      hello.client_nonce = nonce_;
      const size_t n = udp::EncodeHello(++command_sequence_, hello, tx_);
      if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
      next_hello = now + int64_t(options_.hello_retry_s * 1e9);
    }
    const int64_t wait = std::min(next_hello, deadline) - now;
    ReceiveOne(wait > 0 ? wait : 0);
  }
  fresh_ = true;  // the first sample is for the first Read()
  return true;
}

UdpRigClient::Received UdpRigClient::ReceiveOne(int64_t timeout_ns) noexcept {
  ssize_t n = recv(fd_, rx_, sizeof(rx_), MSG_DONTWAIT | MSG_TRUNC);
  if (n < 0) {
    if ((errno != EAGAIN && errno != EWOULDBLOCK && errno != ECONNREFUSED) || timeout_ns <= 0) {
      return Received::kNothing;
    }
    pollfd p{fd_, POLLIN, 0};
    timespec ts{time_t(timeout_ns / 1000000000LL), long(timeout_ns % 1000000000LL)};
    if (ppoll(&p, 1, &ts, nullptr) <= 0) return Received::kNothing;
    n = recv(fd_, rx_, sizeof(rx_), MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) return Received::kNothing;
  }
  // MSG_TRUNC makes recv return the real length of an oversized datagram, so "long" is detected.
  udp::PacketType type;
  uint64_t seq;
  if (!udp::ValidateDatagram(rx_, size_t(n), &type, &seq, &counters_)) {
    return Received::kDropped;
  }
  if (type != udp::PacketType::kSensor && type != udp::PacketType::kInfo) {
    ++counters_.bad_type;
    return Received::kDropped;
  }
  if (!udp::AcceptSequence(seq, &last_server_sequence_, &counters_)) return Received::kDropped;
  if (type == udp::PacketType::kInfo) {
    udp::Info info;
    udp::DecodeInfo(rx_, &info);
    if (info.client_nonce == nonce_) {
      info_ = info;
      have_info_ = true;
    }
    return Received::kDropped;
  }
  udp::Sensor s;
  udp::DecodeSensor(rx_, &s);
  // An older sample (a retried HELLO answered twice) never replaces a newer one.
  if (have_sample_ && s.frame.sequence <= latest_.sequence) return Received::kDropped;
  latest_ = s.frame;
  status_ = s.status;
  have_sample_ = true;
  fresh_ = true;
  return Received::kNewSample;
}

ReadStatus UdpRigClient::Read(SensorFrame* frame) noexcept {
  if (fd_ < 0) return ReadStatus::kIoError;
  // Lock-step: wait (bounded) for the answer to the last command; real-time: do not wait at all.
  if (!fresh_ && options_.read_timeout_s > 0) {
    const int64_t deadline = MonotonicNowNs() + int64_t(options_.read_timeout_s * 1e9);
    while (!fresh_) {
      const int64_t left = deadline - MonotonicNowNs();
      if (left <= 0) break;
      ReceiveOne(left);
    }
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
  *frame = latest_;
  return status_ == 0 ? ReadStatus::kNewSample : ReadStatus::kIoError;
}

WriteStatus UdpRigClient::Write(const DriveCommand& command) noexcept {
  if (fd_ < 0) return WriteStatus::kIoError;
  udp::Command c;
  c.u_v[0] = command.u_v[0];
  c.u_v[1] = command.u_v[1];
  const size_t n = udp::EncodeCommand(++command_sequence_, c, tx_);
  // A lost or refused datagram is left to the stale-sensor watchdog, not an immediate fault.
  if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
  return WriteStatus::kOk;
}

void UdpRigClient::Stop() noexcept {
  if (fd_ < 0) return;
  const size_t n = udp::EncodeBye(++command_sequence_, tx_);
  if (send(fd_, tx_, n, 0) < 0) ++send_errors_;
  close(fd_);
  fd_ = -1;
}

// ---------------------------------------------------------------------------------------------
bool RigServerOptions::IsValid(std::string* error) const {
  if (port < 0 || port > 65535) {
    *error = "rig server: port must be in [0, 65535]";
    return false;
  }
  if (rig_name.size() > 31) {
    *error = "rig server: rig name longer than 31 characters";
    return false;
  }
  if (!(rate_hz > 0) || !(poll_interval_s > 0)) {
    *error = "rig server: rate_hz and poll_interval_s must be > 0";
    return false;
  }
  return true;
}

std::string RigServerSummary::BriefReport() const {
  std::ostringstream s;
  s << "rig server: " << sessions << " session(s), " << commands_applied << " commands applied, "
    << counters.malformed() << " malformed, " << counters.replayed << " replayed, " << counters.lost
    << " lost, " << foreign_packets << " foreign datagrams";
  return s.str();
}

RigServer::RigServer(RigBackend* rig, const RigServerOptions& options)
    : rig_(rig), options_(options) {}

RigServer::~RigServer() {
  if (fd_ >= 0) close(fd_);
}

void RigServer::Bind() {
  std::string error;
  if (!options_.IsValid(&error)) throw InputError(error);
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
}

RigServerSummary RigServer::Serve() {
  VSDS_CHECK(fd_ >= 0, "RigServer::Serve before Bind");
  RigServerSummary summary;
  uint8_t rx[udp::kMaxDatagramBytes];
  uint8_t tx[udp::kMaxDatagramBytes];
  bool in_session = false;
  sockaddr_in client{};
  uint64_t nonce = 0, last_client_seq = 0, tx_seq = 0;
  SensorFrame frame;
  auto send_to_client = [&](size_t n) {
    sendto(fd_, tx, n, 0, reinterpret_cast<const sockaddr*>(&client), sizeof(client));
  };
  auto send_sample = [&](uint64_t command_sequence) {
    udp::Sensor s;
    s.frame = frame;
    s.command_sequence = command_sequence;
    send_to_client(udp::EncodeSensor(++tx_seq, s, tx));
  };
  while (!stop_.load()) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, int(options_.poll_interval_s * 1000)) <= 0) continue;
    sockaddr_in from{};
    socklen_t from_len = sizeof(from);
    const ssize_t n =
        recvfrom(fd_, rx, sizeof(rx), MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) continue;
    udp::PacketType type;
    uint64_t seq;
    if (!udp::ValidateDatagram(rx, size_t(n), &type, &seq, &summary.counters)) continue;
    const bool from_client = in_session && from.sin_addr.s_addr == client.sin_addr.s_addr &&
                             from.sin_port == client.sin_port;
    if (type == udp::PacketType::kHello) {
      udp::Hello hello;
      udp::DecodeHello(rx, &hello);
      if (std::fabs(hello.rate_hz - options_.rate_hz) > 1e-9 * options_.rate_hz) {
        ++summary.refused_hellos;
        continue;
      }
      if (from_client && hello.client_nonce == nonce) {
        // A retried HELLO of the current session (our answer was lost): answer again, no restart.
        if (!udp::AcceptSequence(seq, &last_client_seq, &summary.counters)) continue;
      } else {
        // A new session (a second client takes the rig over, as with a Net F/T stream).
        std::string error;
        if (!rig_->Start(&error)) {
          ++summary.rig_start_failures;
          continue;
        }
        client = from;
        nonce = hello.client_nonce;
        last_client_seq = 0;
        tx_seq = 0;
        in_session = true;
        ++summary.sessions;
        udp::AcceptSequence(seq, &last_client_seq, &summary.counters);
        if (rig_->Read(&frame) == ReadStatus::kIoError) continue;
      }
      udp::Info info;
      info.plunge_m_per_count = rig_->plunge_m_per_count();
      info.pitch_rad_per_count = rig_->pitch_rad_per_count();
      info.rate_hz = options_.rate_hz;
      info.client_nonce = nonce;
      std::strncpy(info.rig_name, options_.rig_name.c_str(), sizeof(info.rig_name) - 1);
      send_to_client(udp::EncodeInfo(++tx_seq, info, tx));
      send_sample(0);
      continue;
    }
    if (!from_client) {
      ++summary.foreign_packets;
      continue;
    }
    if (type == udp::PacketType::kCommand) {
      if (!udp::AcceptSequence(seq, &last_client_seq, &summary.counters)) continue;
      udp::Command c;
      udp::DecodeCommand(rx, &c);
      DriveCommand dc;
      if ((c.flags & 1u) == 0) {
        dc.u_v[0] = c.u_v[0];
        dc.u_v[1] = c.u_v[1];
      }
      uint32_t status = 0;
      if (rig_->Write(dc) != WriteStatus::kOk) status = 1;
      if (rig_->Read(&frame) == ReadStatus::kIoError) status = 1;
      ++summary.commands_applied;
      udp::Sensor s;
      s.frame = frame;
      s.status = status;
      s.command_sequence = seq;
      send_to_client(udp::EncodeSensor(++tx_seq, s, tx));
    } else if (type == udp::PacketType::kBye) {
      if (!udp::AcceptSequence(seq, &last_client_seq, &summary.counters)) continue;
      DriveCommand zero;
      rig_->Write(zero);
      in_session = false;
      if (options_.exit_after_session) break;
    } else {
      ++summary.counters.bad_type;  // INFO/SENSOR are server->client only
    }
  }
  return summary;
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
          {"send_errors", send_errors_},
          {"commands_sent", commands_sent()},
          {"reads_without_sample", reads_without_sample_}};
}

BackendEntry UdpBackendEntry() {
  return {"udp://", "udp://HOST:PORT", "the vsds rig protocol to a rig server (vsds rig-server)",
          [](const BackendRequest& r) -> std::unique_ptr<RigBackend> {
            UdpRigClientOptions o = ParseUdpRigUrl(r.spec);
            o.rate_hz = r.rate_hz;
            o.read_timeout_s = r.realtime ? 0 : r.read_timeout_s;
            return std::make_unique<UdpRigClient>(o);
          }};
}

}  // namespace vsds::runtime
