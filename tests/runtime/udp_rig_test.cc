#include "runtime/udp_rig.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <thread>

#include "doubles.h"
#include "dropping_proxy.h"
#include "log_parse.h"
#include "runtime/loop.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

using testing::ToyRig;

// A RigServer on loopback serving a ToyRig in a background thread.
struct ServedToyRig {
  ToyRig rig{ToyRig::Params()};
  RigServer server{&rig, Opts()};
  std::thread thread;
  RigServerSummary summary;
  static RigServerOptions Opts() {
    RigServerOptions o;
    o.rig_name = "toy";
    o.poll_interval_s = 0.01;
    return o;
  }
  ServedToyRig() {
    server.Bind();
    thread = std::thread([this] { summary = server.Serve(); });
  }
  ~ServedToyRig() {
    server.RequestStop();
    thread.join();
  }
};

UdpRigClientOptions ClientFor(int port) {
  UdpRigClientOptions o;
  o.port = port;
  return o;
}

TEST(UdpRig, ParsesUrls) {
  const UdpRigClientOptions o = ParseUdpRigUrl("udp://127.0.0.1:5555");
  EXPECT_EQ(o.host, "127.0.0.1");
  EXPECT_EQ(o.port, 5555);
  EXPECT_THROW(ParseUdpRigUrl("tcp://x:1"), InputError);
  EXPECT_THROW(ParseUdpRigUrl("udp://host"), InputError);
  EXPECT_THROW(ParseUdpRigUrl("udp://host:99999"), InputError);
  EXPECT_THROW(ParseUdpRigUrl("udp://host:12ab"), InputError);
}

TEST(UdpRig, LockStepOverLoopbackEqualsTheInProcessRig) {
  ServedToyRig served;
  UdpRigClient client(ClientFor(served.server.port()));
  std::string e;
  ASSERT_TRUE(client.Start(&e)) << e;
  EXPECT_STREQ(client.info().rig_name, "toy");
  EXPECT_DOUBLE_EQ(client.plunge_m_per_count(), ToyRig::Params().m_per_count);
  ToyRig local{ToyRig::Params()};
  ASSERT_TRUE(local.Start(&e));
  for (int k = 0; k < 2000; ++k) {
    SensorFrame a, b;
    ASSERT_EQ(client.Read(&a), ReadStatus::kNewSample) << "period " << k;
    ASSERT_EQ(local.Read(&b), ReadStatus::kNewSample);
    ASSERT_EQ(std::memcmp(&a, &b, sizeof(SensorFrame)), 0) << "period " << k;
    DriveCommand c;
    c.u_v[0] = 0.01 * std::sin(0.01 * k);
    c.u_v[1] = -0.002 * k / 2000.0;
    client.Write(c);
    local.Write(c);
  }
  EXPECT_EQ(client.counters().malformed(), 0u);
  EXPECT_EQ(client.counters().lost, 0u);
  client.Stop();
}

// A hand-driven "server" socket that answers the client's HELLO and then sends crafted datagrams.
struct EvilServer {
  int fd = -1;
  int port = 0;
  sockaddr_in client{};
  socklen_t client_len = sizeof(client);
  uint64_t nonce = 0;
  EvilServer() {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    socklen_t len = sizeof(a);
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
  }
  ~EvilServer() { close(fd); }
  bool ReceiveHello() {
    uint8_t buf[256];
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 2000) <= 0) return false;
    const ssize_t n =
        recvfrom(fd, buf, sizeof(buf), 0, reinterpret_cast<sockaddr*>(&client), &client_len);
    udp::PacketCounters c;
    udp::PacketType t;
    uint64_t s;
    if (!udp::ValidateDatagram(buf, size_t(n), &t, &s, &c) || t != udp::PacketType::kHello)
      return false;
    udp::Hello h;
    udp::DecodeHello(buf, &h);
    nonce = h.client_nonce;
    return true;
  }
  void Send(const uint8_t* data, size_t n) {
    sendto(fd, data, n, 0, reinterpret_cast<sockaddr*>(&client), client_len);
  }
};

TEST(UdpRig, MalformedDatagramsAreCountedAndDroppedNeverCrash) {
  EvilServer evil;
  UdpRigClientOptions o = ClientFor(evil.port);
  o.read_timeout_s = 0;  // real-time mode: drain what is there
  UdpRigClient client(o);
  std::string e;
  std::thread starter([&] { ASSERT_TRUE(client.Start(&e)) << e; });
  ASSERT_TRUE(evil.ReceiveHello());
  uint8_t buf[udp::kMaxDatagramBytes + 16];
  udp::Info info;
  info.plunge_m_per_count = 1e-6;
  info.pitch_rad_per_count = 1e-5;
  info.rate_hz = 10000;
  info.client_nonce = evil.nonce;
  evil.Send(buf, udp::EncodeInfo(1, info, buf));
  udp::Sensor s;
  s.frame.sequence = 1;
  evil.Send(buf, udp::EncodeSensor(2, s, buf));
  starter.join();
  SensorFrame f;
  ASSERT_EQ(client.Read(&f), ReadStatus::kNewSample);
  EXPECT_EQ(f.sequence, 1u);

  s.frame.sequence = 2;
  s.frame.force_n = 123.0;  // the value a malformed copy would smuggle in
  const size_t n = udp::EncodeSensor(3, s, buf);
  uint8_t bad[udp::kMaxDatagramBytes + 16];
  evil.Send(buf, 20);  // short
  std::memcpy(bad, buf, n);
  bad[n] = 0;
  evil.Send(bad, n + 1);  // long
  std::memcpy(bad, buf, n);
  bad[60] ^= 0x40;
  evil.Send(bad, n);  // bad CRC
  std::memcpy(bad, buf, n);
  bad[4] = 7;
  evil.Send(bad, n);  // wrong version
  s.frame.sequence = 9;
  evil.Send(bad, udp::EncodeSensor(2, s, bad));  // replayed packet sequence (2 was accepted)
  usleep(20000);
  EXPECT_EQ(client.Read(&f), ReadStatus::kNoNewSample);  // nothing valid arrived
  const udp::PacketCounters& c = client.counters();
  EXPECT_EQ(c.short_packets, 1u);
  EXPECT_EQ(c.long_packets, 1u);
  EXPECT_EQ(c.bad_crc, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  EXPECT_EQ(c.replayed, 1u);
  // A well-formed datagram after the garbage is accepted.
  s.frame.sequence = 2;
  evil.Send(buf, udp::EncodeSensor(3, s, buf));
  usleep(20000);
  ASSERT_EQ(client.Read(&f), ReadStatus::kNewSample);
  EXPECT_EQ(f.sequence, 2u);
  EXPECT_EQ(f.force_n, 123.0);
}

TEST(UdpRig, StartTimesOutWithoutAServer) {
  EvilServer silent;  // bound but never answers
  UdpRigClientOptions o = ClientFor(silent.port);
  o.start_timeout_s = 0.2;
  UdpRigClient client(o);
  std::string e;
  EXPECT_FALSE(client.Start(&e));
  EXPECT_NE(e.find("no answer"), std::string::npos);
}

TEST(UdpRig, ServerRefusesAHelloWithAnotherRate) {
  ServedToyRig served;
  UdpRigClientOptions o = ClientFor(served.server.port());
  o.rate_hz = 5000;
  o.start_timeout_s = 0.3;
  UdpRigClient client(o);
  std::string e;
  EXPECT_FALSE(client.Start(&e));
}

// Fault injection: UDP answers lost beyond the stale-sensor watchdog end the run in FAULT with
// zero command within one period, and the log is complete.
TEST(UdpRig, DroppedDatagramsBeyondTheWatchdogFaultStale) {
  ServedToyRig served;
  testing::DroppingProxy proxy(served.server.port(), 500,
                               1000000);  // from the 500th answer on: all lost
  UdpRigClientOptions co = ClientFor(proxy.port());
  co.read_timeout_s = 0.002;  // lock-step wait per period before declaring "no new sample"
  UdpRigClient client(co);
  testing::DifferenceEstimator est(10000);
  testing::InverseGainController c0(10), c1(1);
  SafetyOptions so;
  so.expected_config_hash = "h";
  so.stale_sensor_periods = 20;
  so.ramp_up_s = 0.01;
  SafetySupervisor safety(so);
  LoopOptions lo;
  lo.duration_s = 1.0;
  lo.post_fault_s = 0.001;
  LoopComponents comp;
  comp.rig = &client;
  comp.estimator = &est;
  comp.controllers[0] = &c0;
  comp.controllers[1] = &c1;
  comp.laws[0] = VirtualLaw::FromCoefficients({50}, 14, "plunge");
  comp.laws[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
  comp.safety = &safety;
  const std::string path = vsds::testing::MakeTempDir("udp_drop") + "/run.csv";
  LogWriter log;
  log.Open(path, {{"rig", client.Describe()}});
  comp.log = &log;
  const LoopResult r = RunLoop(lo, comp, "h");
  const LogWriterSummary ls = log.Close({});
  ASSERT_TRUE(r.started) << r.start_error;
  EXPECT_EQ(r.final_state, SafetyState::kFault);
  EXPECT_EQ(r.fault, FaultReason::kStaleSensor);
  // First answer lost is the reply to command 499 (the 500th answer; answer 0 follows HELLO), read
  // in period 500; the fault comes after 20 stale periods.
  EXPECT_NEAR(r.fault_time_s, (500 + 20) / 10000.0, 1.5e-4);
  EXPECT_GT(proxy.dropped(), 0u);
  EXPECT_TRUE(ls.closed_cleanly);
  EXPECT_EQ(ls.records_written, r.periods);
  EXPECT_EQ(ls.records_dropped, 0u);
  const testing::ParsedRunLog parsed = testing::ParseRunLog(path);
  ASSERT_TRUE(parsed.readable) << parsed.problem;
  ASSERT_EQ(parsed.rows.size(), r.periods);
  size_t first_fault = parsed.rows.size();
  for (size_t i = 0; i < parsed.rows.size(); ++i) {
    if (parsed.At(i, "state") == double(SafetyState::kFault)) {
      first_fault = i;
      break;
    }
  }
  ASSERT_LT(first_fault, parsed.rows.size());
  EXPECT_EQ(parsed.At(first_fault, "fault"), double(FaultReason::kStaleSensor));
  EXPECT_GT(std::abs(parsed.At(first_fault - 1, "u_plunge_v")), 0.0);  // was driving before
  for (size_t i = first_fault; i < parsed.rows.size(); ++i) {
    ASSERT_EQ(parsed.At(i, "u_plunge_v"), 0.0);  // zero command in the fault period and after
    ASSERT_EQ(parsed.At(i, "u_pitch_v"), 0.0);
  }
}

}  // namespace
}  // namespace vsds::runtime
