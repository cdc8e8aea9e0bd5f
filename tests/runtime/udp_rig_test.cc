#include "runtime/udp_rig.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "doubles.h"
#include "dropping_proxy.h"
#include "log_parse.h"
#include "runtime/loop.h"
#include "test_key.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

using testing::ToyRig;

// A RigServer on loopback serving a ToyRig in a background thread.
struct ServedToyRig {
  ToyRig rig{ToyRig::Params()};
  RigServer server;
  std::thread thread;
  RigServerSummary summary;
  static RigServerOptions Opts() {
    RigServerOptions o;
    o.rig_name = "toy";
    o.poll_interval_s = 0.01;
    o.key = testing::TestKey();
    return o;
  }
  explicit ServedToyRig(const RigServerOptions& o = Opts()) : server(&rig, o) {
    server.Bind();
    thread = std::thread([this] { summary = server.Serve(); });
  }
  ~ServedToyRig() { Finish(); }
  // Stops the server and returns its summary.
  const RigServerSummary& Finish() {
    if (thread.joinable()) {
      server.RequestStop();
      thread.join();
    }
    return summary;
  }
};

UdpRigClientOptions ClientFor(int port) {
  UdpRigClientOptions o;
  o.port = port;
  static const std::string key = testing::WriteTestKeyFile();
  o.key_path = key;
  return o;
}

TEST(UdpRig, ParsesUrls) {
  const UdpRigClientOptions o = ParseUdpRigUrl("udp://127.0.0.1:5555");
  EXPECT_EQ(o.host, "127.0.0.1");
  EXPECT_EQ(o.port, 5555);
  EXPECT_EQ(o.key_path, "");
  const UdpRigClientOptions k = ParseUdpRigUrl("udp://rig.lab:5555?key=/etc/vsds/rig.key");
  EXPECT_EQ(k.host, "rig.lab");
  EXPECT_EQ(k.key_path, "/etc/vsds/rig.key");
  EXPECT_THROW(ParseUdpRigUrl("udp://host:1?kye=x"), InputError);
  EXPECT_THROW(ParseUdpRigUrl("udp://host:1?key="), InputError);
  // Without a key the client refuses to exist: no unauthenticated link.
  std::string e;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("?key=FILE"), std::string::npos) << e;
  EXPECT_THROW(UdpRigClient{o}, InputError);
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
    ASSERT_TRUE(testing::SameFrame(a, b)) << "period " << k;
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

// A hand-driven "server" socket that answers the client's HELLO and then sends crafted datagrams,
// signed with the pair's key unless told otherwise.
struct EvilServer {
  int fd = -1;
  int port = 0;
  sockaddr_in client{};
  socklen_t client_len = sizeof(client);
  udp::Authenticator auth{testing::TestKey()};
  udp::SessionNonce session;
  uint64_t hello_sequence = 0;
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
    udp::Header h;
    if (!udp::ValidateDatagram(auth, buf, size_t(n), &h, &c) || h.type != udp::PacketType::kHello)
      return false;
    session = udp::SessionNonce{h.session.client, 0x5EC0DE};
    hello_sequence = h.sequence;
    return true;
  }
  void Send(const uint8_t* data, size_t n) {
    sendto(fd, data, n, 0, reinterpret_cast<sockaddr*>(&client), client_len);
  }
  // Answers the HELLO like a server: INFO (packet 1) and the first sample (packet 2).
  void Answer() {
    uint8_t buf[udp::kMaxDatagramBytes];
    udp::Info info;
    info.plunge_m_per_count = 1e-6;
    info.pitch_rad_per_count = 1e-5;
    info.rate_hz = 10000;
    Send(buf, udp::EncodeInfo(auth, session, 1, info, buf));
    udp::Sensor s;
    s.frame.sequence = 1;
    Send(buf, udp::EncodeSensor(auth, session, 2, s, buf));
  }
  size_t Sensor(const udp::Authenticator& a, const udp::SessionNonce& sn, uint64_t packet,
                uint64_t sample, double force_n, uint8_t* buf) {
    udp::Sensor s;
    s.frame.sequence = sample;
    s.frame.force_n = force_n;
    return udp::EncodeSensor(a, sn, packet, s, buf);
  }
};

// Starts `client` against `evil` (which answers its HELLO).
void StartAgainst(EvilServer* evil, UdpRigClient* client) {
  std::string e;
  bool ok = false;
  std::thread starter([&] { ok = client->Start(&e); });
  ASSERT_TRUE(evil->ReceiveHello());
  evil->Answer();
  starter.join();
  ASSERT_TRUE(ok) << e;
}

// A real-time client (never waits: drains what is there) started against an EvilServer.
struct AgainstEvil : ::testing::Test {
  EvilServer evil;
  UdpRigClient client{Options(evil.port)};
  SensorFrame f;
  static UdpRigClientOptions Options(int port) {
    UdpRigClientOptions o = ClientFor(port);
    o.read_timeout_s = 0;
    return o;
  }
  void SetUp() override {
    StartAgainst(&evil, &client);
    ASSERT_EQ(client.Read(&f), ReadStatus::kNewSample);
    ASSERT_EQ(f.sequence, 1u);
  }
  // Read() after what was sent has arrived (20 ms on loopback).
  ReadStatus ReadSettled() {
    usleep(20000);
    return client.Read(&f);
  }
};

TEST_F(AgainstEvil, MalformedDatagramsAreCountedAndDroppedNeverCrash) {
  uint8_t buf[udp::kMaxDatagramBytes + 16];
  const size_t n = evil.Sensor(evil.auth, evil.session, 3, 2, 123.0, buf);
  uint8_t bad[udp::kMaxDatagramBytes + 16];
  evil.Send(buf, 20);  // short
  std::memcpy(bad, buf, n);
  bad[n] = 0;
  evil.Send(bad, n + 1);  // long
  std::memcpy(bad, buf, n);
  bad[60] ^= 0x40;
  evil.Send(bad, n);  // bad CRC
  std::memcpy(bad, buf, n);
  bad[4] = 1;
  evil.Send(bad, n);                                   // the old protocol version
  EXPECT_EQ(ReadSettled(), ReadStatus::kNoNewSample);  // nothing valid arrived
  const udp::PacketCounters& c = client.counters();
  EXPECT_EQ(c.short_packets, 1u);
  EXPECT_EQ(c.long_packets, 1u);
  EXPECT_EQ(c.bad_crc, 1u);
  EXPECT_EQ(c.bad_version, 1u);
  // A well-formed datagram after the garbage is accepted.
  evil.Send(buf, n);
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.sequence, 2u);
  EXPECT_EQ(f.force_n, 123.0);
}

// Forged (another key), unauthenticated huge-sequence, replayed and cross-session samples never
// reach the loop, each is counted by kind, and none of them locks the real server out.
TEST_F(AgainstEvil, ClientDropsForgedReplayedAndCrossSessionSamples) {
  uint8_t buf[udp::kMaxDatagramBytes];
  const udp::Authenticator wrong_key(testing::TestKey(9));
  // 1. Forged with the huge sequence 2^64-1 (and a plausible sample) under another key.
  evil.Send(buf, evil.Sensor(wrong_key, evil.session, ~uint64_t(0), 99, 666.0, buf));
  // 2. A genuine sample, then its exact replay.
  const size_t n = evil.Sensor(evil.auth, evil.session, 3, 2, 1.0, buf);
  evil.Send(buf, n);
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.force_n, 1.0);
  evil.Send(buf, n);
  // 3. Authentic but of another (earlier) session: the same client nonce, another server nonce.
  udp::SessionNonce old_session = evil.session;
  old_session.server ^= 0xFF;
  evil.Send(buf, evil.Sensor(evil.auth, old_session, 4, 3, 666.0, buf));
  EXPECT_EQ(ReadSettled(), ReadStatus::kNoNewSample);  // none of them reached the loop
  const udp::PacketCounters& c = client.counters();
  EXPECT_EQ(c.unauthenticated, 1u);
  EXPECT_EQ(c.replayed, 1u);
  EXPECT_EQ(c.cross_session, 1u);
  EXPECT_EQ(c.rejected(), 3u);
  // The forged 2^64-1 did not advance the window: the next genuine sample is accepted.
  evil.Send(buf, evil.Sensor(evil.auth, evil.session, 4, 3, 2.0, buf));
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.force_n, 2.0);
  EXPECT_EQ(c.lost, 0u);
}

// Datagrams from any other source address or port never reach the client: its socket is
// connected to the server's address, so the kernel drops them before the client sees them.
TEST_F(AgainstEvil, ClientNeverSeesDatagramsFromAnotherSource) {
  uint8_t buf[udp::kMaxDatagramBytes];
  const size_t n = evil.Sensor(evil.auth, evil.session, 3, 2, 666.0, buf);  // validly signed
  for (const char* ip : {"127.0.0.1", "127.0.0.2"}) {  // another port; another loopback address
    const int other = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, ip, &a.sin_addr);
    ASSERT_EQ(bind(other, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0) << ip;
    sendto(other, buf, n, 0, reinterpret_cast<sockaddr*>(&evil.client), evil.client_len);
    close(other);
  }
  EXPECT_EQ(ReadSettled(), ReadStatus::kNoNewSample);
  EXPECT_EQ(client.counters().rejected(), 0u);  // never even received
  evil.Send(buf, n);  // the same bytes from the server's own address are accepted
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.force_n, 666.0);
}

// A burst of queued answers drained at once is not a gap: the client reports how many samples it
// superseded, and the supervisor's sequence-gap check counts only what was actually lost.
TEST_F(AgainstEvil, ADrainedBurstIsNotASequenceGapButRealLossIs) {
  SafetyOptions so;
  so.expected_config_hash = "h";
  so.max_sequence_gap = 10;
  SafetySupervisor safety(so);
  std::string e;
  ASSERT_TRUE(safety.Arm("h", &e));
  safety.Start(0);
  const double q[2] = {0, 0};
  ASSERT_TRUE(safety.CheckSensors(ReadStatus::kNewSample, f, q, 0));
  uint8_t buf[udp::kMaxDatagramBytes];
  uint64_t packet = 2;
  // A 1 ms server stall: 12 answers arrive at once (samples 2..13), none lost.
  for (uint64_t sample = 2; sample <= 13; ++sample) {
    evil.Send(buf, evil.Sensor(evil.auth, evil.session, ++packet, sample, 0.0, buf));
  }
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.sequence, 13u);
  EXPECT_EQ(f.superseded, 11u);
  EXPECT_TRUE(safety.CheckSensors(ReadStatus::kNewSample, f, q, 1e-4));
  EXPECT_EQ(client.counters().lost, 0u);
  // 12 samples the server never sent (a real loss): the same jump is a gap.
  evil.Send(buf, evil.Sensor(evil.auth, evil.session, ++packet, 26, 0.0, buf));
  ASSERT_EQ(ReadSettled(), ReadStatus::kNewSample);
  EXPECT_EQ(f.superseded, 0u);
  EXPECT_FALSE(safety.CheckSensors(ReadStatus::kNewSample, f, q, 2e-4));
  EXPECT_EQ(safety.fault(), FaultReason::kSequenceGap);
}

// A hand-driven client socket speaking the protocol to a real RigServer.
struct HandClient {
  int fd = -1;
  udp::Authenticator auth{testing::TestKey()};
  udp::SessionNonce session;
  uint64_t tx = 0;
  uint8_t last[udp::kMaxDatagramBytes];  // the last datagram sent
  size_t last_n = 0;
  explicit HandClient(int server_port) {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(uint16_t(server_port));
    connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  }
  ~HandClient() { close(fd); }
  void Send(const uint8_t* d, size_t n) { send(fd, d, n, 0); }
  void SendLast() { Send(last, last_n); }
  // Receives one authentic datagram within timeout_ms (false: none).
  bool Receive(udp::Header* h, uint8_t* buf, int timeout_ms = 300) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return false;
    const ssize_t n = recv(fd, buf, udp::kMaxDatagramBytes, 0);
    udp::PacketCounters c;
    return n > 0 && udp::ValidateDatagram(auth, buf, size_t(n), h, &c);
  }
  // HELLO with a fresh nonce; true when INFO + the first SENSOR came back.
  bool Hello(double rate_hz = 10000, double limit0 = 10, double limit1 = 10) {
    session = udp::SessionNonce{udp::RandomNonce(), 0};
    tx = 0;
    udp::Hello hello;
    hello.rate_hz = rate_hz;
    hello.voltage_limit_v[0] = limit0;
    hello.voltage_limit_v[1] = limit1;
    last_n = udp::EncodeHello(auth, session, ++tx, hello, last);
    SendLast();
    uint8_t buf[udp::kMaxDatagramBytes];
    udp::Header h;
    if (!Receive(&h, buf) || h.type != udp::PacketType::kInfo) return false;
    session.server = h.session.server;
    return Receive(&h, buf) && h.type == udp::PacketType::kSensor;
  }
  // COMMAND; returns the answer's status, or -1 when no answer came.
  int Command(double u0, double u1, const udp::Authenticator* key = nullptr,
              uint64_t sequence = 0) {
    udp::Command c;
    c.u_v[0] = u0;
    c.u_v[1] = u1;
    last_n = udp::EncodeCommand(key ? *key : auth, session, sequence ? sequence : ++tx, c, last);
    SendLast();
    return AnswerStatus();
  }
  int AnswerStatus(int timeout_ms = 100) {
    uint8_t buf[udp::kMaxDatagramBytes];
    udp::Header h;
    if (!Receive(&h, buf, timeout_ms) || h.type != udp::PacketType::kSensor) return -1;
    udp::Sensor s;
    udp::DecodeSensor(buf, &s);
    return int(s.status);
  }
  void Bye() {
    last_n = udp::EncodeBye(auth, session, ++tx, last);
    SendLast();
  }
};

// The server side of the same attacks, plus a second host trying to take the session over.
TEST(UdpRig, ServerDropsForgedReplayedCrossSessionAndForeignDatagrams) {
  ServedToyRig served;
  HandClient c1(served.server.port()), c2(served.server.port());
  ASSERT_TRUE(c1.Hello());
  ASSERT_EQ(c1.Command(0.1, 0.01), 0);
  uint8_t captured[udp::kMaxDatagramBytes];  // a genuine COMMAND of session 1
  std::memcpy(captured, c1.last, c1.last_n);
  const size_t captured_n = c1.last_n;
  // Forged with another key, numbered 2^64-1, from the client's own address and port.
  const udp::Authenticator wrong_key(testing::TestKey(9));
  EXPECT_EQ(c1.Command(1e308, 0, &wrong_key, ~uint64_t(0)), -1);
  c1.Send(captured, captured_n);  // replayed
  EXPECT_EQ(c1.AnswerStatus(), -1);
  EXPECT_EQ(c1.Command(0.2, 0.02), 0);  // the legitimate client is not locked out
  // Another address/port: its authentic COMMAND in c1's session and its HELLO are refused.
  c2.session = c1.session;
  EXPECT_EQ(c2.Command(5, 0), -1);
  EXPECT_FALSE(c2.Hello());
  EXPECT_EQ(c1.Command(0.3, 0.03), 0);  // still c1's session
  EXPECT_EQ(served.rig.last_command().u_v[0], 0.3);
  uint8_t old_hello[udp::kMaxDatagramBytes];
  // Session 2 of the same client: session 1's datagrams are cross-session now.
  c1.Bye();
  usleep(20000);
  ASSERT_TRUE(c1.Hello());
  std::memcpy(old_hello, c1.last, c1.last_n);
  const size_t hello_n = c1.last_n;
  c1.Send(captured, captured_n);
  EXPECT_EQ(c1.AnswerStatus(), -1);
  EXPECT_EQ(c1.Command(0.4, 0.04), 0);
  c1.Bye();
  usleep(20000);
  // A replayed HELLO cannot start a session with an earlier nonce.
  c2.Send(old_hello, hello_n);
  EXPECT_EQ(c2.AnswerStatus(), -1);
  const RigServerSummary& s = served.Finish();
  EXPECT_EQ(s.sessions, 2u);
  EXPECT_EQ(s.commands_applied, 4u);
  EXPECT_EQ(s.counters.unauthenticated, 1u);
  EXPECT_EQ(s.counters.replayed, 1u);
  EXPECT_EQ(s.counters.cross_session, 1u);
  EXPECT_EQ(s.foreign_packets, 1u);
  EXPECT_EQ(s.takeovers_refused, 1u);
  EXPECT_EQ(s.refused_hellos, 1u);
  EXPECT_EQ(served.rig.last_command().u_v[0], 0.0);  // BYE: zero volts
}

TEST(UdpRig, ServerRefusesBadHellosAndOutOfRangeCommands) {
  RigServerOptions o = ServedToyRig::Opts();
  o.voltage_limit_v[0] = 10;
  o.voltage_limit_v[1] = 1;  // the served rig's absolute pitch limit
  ServedToyRig served(o);
  HandClient c(served.server.port());
  EXPECT_FALSE(c.Hello(std::nan("")));
  EXPECT_FALSE(c.Hello(5000));  // not the rig's rate
  EXPECT_FALSE(c.Hello(10000, std::nan(""), 1));
  EXPECT_FALSE(c.Hello(10000, 5, -1));
  // The client announces 5 V and 50 V: the session allows 5 V and 1 V (the server's own limit).
  ASSERT_TRUE(c.Hello(10000, 5, 50));
  EXPECT_EQ(c.Command(4.9, 0.9), 0);
  EXPECT_EQ(served.rig.last_command().u_v[0], 4.9);
  for (const auto& u : std::vector<std::pair<double, double>>{
           {5.1, 0}, {0, 1.5}, {std::nan(""), 0}, {1e308, 0}, {0, -INFINITY}}) {
    EXPECT_EQ(c.Command(u.first, u.second), int(udp::kStatusCommandRefused)) << u.first;
    EXPECT_EQ(served.rig.last_command().u_v[0], 0.0);  // zero volts instead
    EXPECT_EQ(served.rig.last_command().u_v[1], 0.0);
  }
  const RigServerSummary& s = served.Finish();
  EXPECT_EQ(s.refused_hellos, 4u);
  EXPECT_EQ(s.commands_refused, 5u);
  EXPECT_EQ(s.commands_applied, 1u);
}

// A client that dies without BYE: the server zeroes its outputs after the command timeout instead
// of holding the last voltage, and frees the rig for another client after the session timeout.
TEST(UdpRig, CommandWatchdogZeroesOutputsAndTheSessionTimesOut) {
  RigServerOptions o = ServedToyRig::Opts();
  o.command_timeout_s = 0.05;
  o.session_timeout_s = 0.3;
  std::vector<std::string> events;
  std::mutex mu;
  o.log = [&](const std::string& line) {
    std::lock_guard<std::mutex> l(mu);
    events.push_back(line);
  };
  ServedToyRig served(o);
  HandClient dead(served.server.port()), next(served.server.port());
  ASSERT_TRUE(dead.Hello());
  ASSERT_EQ(dead.Command(3.0, 0.5), 0);
  EXPECT_EQ(served.rig.last_command().u_v[0], 3.0);
  const uint64_t writes = served.rig.writes();
  usleep(150000);  // 3 command timeouts
  EXPECT_EQ(served.rig.last_command().u_v[0], 0.0);
  EXPECT_EQ(served.rig.last_command().u_v[1], 0.0);
  EXPECT_EQ(served.rig.writes(), writes + 1);  // zeroed once, not once per poll
  EXPECT_FALSE(next.Hello());                  // the session still holds the rig
  usleep(300000);
  EXPECT_TRUE(next.Hello());  // timed out: the rig is free
  const RigServerSummary& s = served.Finish();
  EXPECT_EQ(s.watchdog_zeroings, 1u);
  EXPECT_EQ(s.session_timeouts, 1u);
  EXPECT_EQ(s.sessions, 2u);
  bool logged = false;
  for (const std::string& e : events) logged |= e.find("command watchdog") != std::string::npos;
  EXPECT_TRUE(logged);
}

TEST(UdpRig, StartTimesOutWithoutAServer) {
  EvilServer silent;  // bound but never answers
  UdpRigClientOptions o = ClientFor(silent.port);
  o.start_timeout_s = 0.2;
  UdpRigClient client(o);
  std::string e;
  EXPECT_FALSE(client.Start(&e));
  EXPECT_NE(e.find("no valid answer"), std::string::npos) << e;
}

// A server of another protocol version is named in the start error, not a silent timeout.
TEST(UdpRig, StartNamesAServerOfAnotherProtocolVersion) {
  EvilServer old;
  UdpRigClientOptions o = ClientFor(old.port);
  o.start_timeout_s = 0.3;
  UdpRigClient client(o);
  std::string e;
  bool ok = true;
  std::thread starter([&] { ok = client.Start(&e); });
  ASSERT_TRUE(old.ReceiveHello());
  uint8_t buf[udp::kMaxDatagramBytes];
  const size_t n = old.Sensor(old.auth, old.session, 1, 1, 0.0, buf);
  buf[4] = 1;  // what a version-1 server would put there
  old.Send(buf, n);
  starter.join();
  EXPECT_FALSE(ok);
  EXPECT_NE(e.find("protocol version 1, this client version 3"), std::string::npos) << e;
}

// Loopback is the whole 127.0.0.0/8: no warning there (binding a non-loopback address in a test
// would open a port to the network, so that branch is exercised by hand: `--bind 0.0.0.0`).
TEST(UdpRig, ServerOnAnyLoopbackAddressIsNotWarnedAbout) {
  RigServerOptions o = ServedToyRig::Opts();
  o.bind_host = "127.0.0.2";
  std::vector<std::string> events;
  o.log = [&](const std::string& line) { events.push_back(line); };
  ToyRig rig{ToyRig::Params()};
  RigServer server(&rig, o);
  server.Bind();
  EXPECT_TRUE(server.loopback());
  EXPECT_TRUE(events.empty());
  RigServerOptions keyless = ServedToyRig::Opts();
  keyless.key.clear();
  RigServer refused(&rig, keyless);
  EXPECT_THROW(refused.Bind(), InputError);  // no unauthenticated server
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

// The toy loop (finite-difference estimator, inverse-gain controllers) over `rig` in lock-step.
LoopResult RunToyLoop(RigBackend* rig, double duration_s, LogWriter* log = nullptr,
                      double post_fault_s = 0.01) {
  testing::DifferenceEstimator est(10000);
  testing::InverseGainController c0(10), c1(1);
  SafetyOptions so;
  so.expected_config_hash = "h";
  so.stale_sensor_periods = 20;
  so.ramp_up_s = 0.01;
  SafetySupervisor safety(so);
  LoopOptions lo;
  lo.duration_s = duration_s;
  lo.post_fault_s = post_fault_s;
  LoopComponents comp;
  comp.rig = rig;
  comp.estimator = &est;
  comp.controllers[0] = &c0;
  comp.controllers[1] = &c1;
  comp.laws[0] = VirtualLaw::FromCoefficients({50}, 14, "plunge");
  comp.laws[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
  comp.safety = &safety;
  comp.log = log;
  return RunLoop(lo, comp, "h");
}

// Fault injection: UDP answers lost beyond the stale-sensor watchdog end the run in FAULT with
// zero command within one period, and the log is complete.
TEST(UdpRig, DroppedDatagramsBeyondTheWatchdogFaultStale) {
  ServedToyRig served;
  testing::DroppingProxy proxy(served.server.port(), 500,
                               1000000);  // from the 500th answer on: all lost
  UdpRigClientOptions co = ClientFor(proxy.port());
  // Lock-step wall-clock budget for a run of missing answers (not per period): generous against
  // scheduling stalls of the server and proxy threads on a loaded machine.
  co.read_timeout_s = 0.2;
  UdpRigClient client(co);
  const std::string path = vsds::testing::MakeTempDir("udp_drop") + "/run.csv";
  LogWriter log;
  log.Open(path, {{"rig", client.Describe()}});
  const LoopResult r = RunToyLoop(&client, 1.0, &log, 0.001);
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

// kill -9 of the server in the middle of a lock-step run (here: its socket closed mid-run). The
// client waits for answers at most read_timeout_s in total over the stale run (not per period), so
// the stale-sensor watchdog fires within that wall-clock budget and the run ends at once; before,
// 21 reads x 0.5 s = 11.5 s to detect and ~60 s to exit. On loopback the closed port even answers
// ICMP "unreachable", which ends the wait before the budget is spent.
TEST(UdpRig, LockStepDetectsAKilledServerWithinTheWallClockBudget) {
  auto served = std::make_unique<ServedToyRig>();
  UdpRigClientOptions co = ClientFor(served->server.port());
  co.read_timeout_s = 0.5;  // `vsds run`'s lock-step default
  UdpRigClient client(co);
  std::atomic<int64_t> killed_ns{0};
  std::thread killer([&] {
    usleep(200000);
    served.reset();  // the server is gone, its port closed
    killed_ns = MonotonicNowNs();
  });
  const LoopResult r = RunToyLoop(&client, 60.0);  // would take ~10 s of wall clock to finish
  const double after_kill_s = (MonotonicNowNs() - killed_ns.load()) * 1e-9;
  killer.join();
  ASSERT_TRUE(r.started) << r.start_error;
  EXPECT_EQ(r.fault, FaultReason::kStaleSensor);
  // Detected and ended within the 0.5 s budget; 0.3 s of margin for a loaded machine.
  EXPECT_LT(after_kill_s, co.read_timeout_s + 0.3);
  std::printf("killed server: run ended %.3f s after the kill (%llu unreachable receives)\n",
              after_kill_s, (unsigned long long)client.server_unreachable());
}

// A server that stops answering without closing its port (a hung process, a dead link: no ICMP)
// costs the budget once: detection within read_timeout_s, not once per stale period.
TEST(UdpRig, LockStepDetectsASilentServerWithinTheWallClockBudget) {
  ServedToyRig served;
  testing::DroppingProxy proxy(served.server.port(), 200, 1000000000);
  UdpRigClientOptions co = ClientFor(proxy.port());
  co.read_timeout_s = 0.3;
  UdpRigClient client(co);
  const int64_t start = MonotonicNowNs();
  const LoopResult r = RunToyLoop(&client, 60.0);
  const double wall_s = (MonotonicNowNs() - start) * 1e-9;
  ASSERT_TRUE(r.started) << r.start_error;
  EXPECT_EQ(r.fault, FaultReason::kStaleSensor);
  EXPECT_NEAR(r.fault_time_s, (200 + 20) / 10000.0, 1.5e-4);
  // 200 answered periods (a few ms, up to ~0.2 s on a loaded machine) + one 0.3 s wait; waiting
  // per stale period would take 21 x 0.3 = 6.3 s.
  EXPECT_LT(wall_s, co.read_timeout_s + 1.0);
  EXPECT_GT(wall_s, co.read_timeout_s);  // the budget was waited once
}

}  // namespace
}  // namespace vsds::runtime
