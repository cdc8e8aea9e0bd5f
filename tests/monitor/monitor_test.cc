// The monitor's server over loopback with real sockets: the page and the charting library, the
// state stream, the operator's POSTs with their refusals (token, malformed, out of range: nothing
// changes), and the viewer of a finished log.
#include "monitor/monitor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "common/error.h"
#include "runtime/log_writer.h"
#include "runtime/param_slot.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"
#include "testing/threads.h"

// Last: httplib.h includes <resolv.h>, whose `_res` macro breaks Eigen's headers included after it.
#include <httplib.h>

namespace vsds::monitor {
namespace {

runtime::LiveRunInfo Info() {
  runtime::LiveRunInfo info;
  info.metadata = {{"config_hash", "abc123"}, {"scenario", "case1"}};
  info.rate_hz = 10000;
  info.laws[0] = VirtualLaw::FromCoefficients({50, 0, 300}, 14, "plunge");
  info.laws[1] = VirtualLaw::FromCoefficients({0.3, 0, 30}, 0.042, "pitch");
  info.live_bounds[0] = DefaultLiveBounds(DefaultPlungeLimits());
  info.live_bounds[1] = DefaultLiveBounds(DefaultPitchLimits());
  info.max_live_changes = 4;
  return info;
}

struct LiveServer {
  runtime::ParamSlot slot;
  std::atomic<bool> stop{false}, wind_off{false};
  MonitorOptions options;
  std::unique_ptr<Monitor> monitor;
  std::unique_ptr<httplib::Client> client;
  explicit LiveServer(runtime::HousekeepingOptions housekeeping = {}) {
    options.housekeeping = housekeeping;
    options.endpoint = ParseEndpoint("127.0.0.1:0", "test");
    options.token = NewToken();
    options.publish_period_s = 0.02;
    monitor = std::make_unique<Monitor>(options);
    monitor->AttachLive({&slot, &stop, &wind_off});
    monitor->OnRunStart(Info());
    std::string error;
    EXPECT_TRUE(monitor->Start(&error)) << error;
    client = std::make_unique<httplib::Client>("127.0.0.1", monitor->port());
    client->set_read_timeout(5);
  }
  httplib::Result Post(const std::string& path, const std::string& body, const std::string& token) {
    httplib::Headers h;
    if (!token.empty()) h.emplace("X-Vsds-Token", token);
    return client->Post(path.c_str(), h, body, "application/json");
  }
  void Record(double t, int state) {
    runtime::LogRecord r;
    r.t_s = t;
    r.state = state;
    r.q_measured[0] = 0.01 * t;
    r.step_ns = 1000 + t;
    monitor->OnRecord(r);
  }
};

std::string ErrorOf(const httplib::Result& r) {
  return r ? Json::parse(r->body).value("error", std::string()) : "no answer";
}

TEST(Monitor, ServesThePageAndTheChartingLibrary) {
  LiveServer s;
  auto page = s.client->Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("vsds monitor"), std::string::npos);
  EXPECT_NE(page->body.find("/dygraph.min.js"), std::string::npos);
  auto js = s.client->Get("/dygraph.min.js");
  ASSERT_TRUE(js);
  if (std::filesystem::exists("/usr/share/javascript/dygraphs/dygraph.min.js")) {
    EXPECT_EQ(js->status, 200);
    EXPECT_EQ(js->body.size(),
              std::filesystem::file_size("/usr/share/javascript/dygraphs/dygraph.min.js"));
  } else {
    EXPECT_EQ(js->status, 404);
  }
  auto info = s.client->Get("/api/info");
  ASSERT_TRUE(info);
  const Json j = Json::parse(info->body);
  EXPECT_EQ(j["mode"], "live");
  EXPECT_EQ(j["metadata"]["config_hash"], "abc123");
  EXPECT_EQ(j["laws"]["plunge"]["damping"], 14.0);
}

// Beside a real-time loop pinned to CPU 0, every thread the monitor starts (listener, publisher,
// cpp-httplib's workers, created by the listener) keeps off CPU 0 and runs at nice 10, and a page
// answered by them still works.
TEST(Monitor, ItsThreadsLeaveTheLoopsCpuAndYieldToIt) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two CPUs";
  const size_t before = vsds::testing::ProcessThreads().size();
  const int base = getpriority(PRIO_PROCESS, id_t(vsds::testing::CurrentTid()));
  if (base >= 19) GTEST_SKIP() << "the test already runs at nice 19";
  LiveServer s({true, 0});
  auto state = s.client->Get("/api/state");  // answered: the worker pool exists
  ASSERT_TRUE(state);
  EXPECT_EQ(state->status, 200);
  // Start() returns once the listener and the publisher took their place; the workers inherit it
  // from the listener. Under a loaded machine (the suite at -j2) one thread was seen in its
  // parent's place about once in a hundred runs: wait for the steady state, at most 2 s.
  const auto in_place = [&](const vsds::testing::ThreadPlace& t) {
    return t.tid == vsds::testing::CurrentTid() ||
           (!t.Allows(0) && t.nice == std::min(19, base + 10));
  };
  auto threads = vsds::testing::ProcessThreads();
  for (int i = 0; i < 200 && !std::all_of(threads.begin(), threads.end(), in_place); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    threads = vsds::testing::ProcessThreads();
  }
  ASSERT_GE(threads.size(), before + 3);  // listener, publisher and at least one worker
  size_t confined = 0;
  for (const auto& t : threads) {
    if (t.tid == vsds::testing::CurrentTid()) continue;
    // Every thread but the test's own is the monitor's (this test starts nothing else).
    EXPECT_FALSE(t.Allows(0)) << "thread " << t.tid;
    EXPECT_EQ(t.nice, std::min(19, base + 10)) << "thread " << t.tid;
    ++confined;
  }
  EXPECT_EQ(confined, threads.size() - 1);
}

TEST(Monitor, AcceptedChangeReachesTheSlotWithinBounds) {
  LiveServer s;
  s.Record(0.1, 2);
  auto r =
      s.Post("/api/set", R"({"changes": {"plunge.damping": 15, "pitch.k2": 31}, "ramp_s": 0.2})",
             s.options.token);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  runtime::LawChange got;
  ASSERT_TRUE(s.slot.TryTake(&got));
  EXPECT_EQ(got.id, 1u);
  EXPECT_EQ(got.ramp_s, 0.2);
  EXPECT_EQ(got.target[0].damping, 15.0);
  EXPECT_EQ(got.target[0].stiffness_poly[2], 300.0);  // untouched parameters keep their value
  EXPECT_EQ(got.target[1].stiffness_poly[2], 31.0);
  EXPECT_EQ(got.target[1].damping, 0.042);
  EXPECT_EQ(s.monitor->counters().changes_accepted, 1u);
}

TEST(Monitor, RefusalsChangeNothing) {
  LiveServer s;
  s.Record(0.1, 2);
  const std::string ok = R"({"changes": {"plunge.damping": 15}})";
  auto r = s.Post("/api/set", ok, "");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = s.Post("/api/set", ok, std::string(32, '0'));
  EXPECT_EQ(r->status, 403);
  EXPECT_EQ(s.Post("/api/stop", "{}", "nope")->status, 403);
  struct Bad {
    const char* body;
    int status;
    const char* reason;
  };
  const Bad bad[] = {
      {"{not json", 400, "not JSON"},
      {R"({"changes": {}})", 400, "key 'changes'"},
      {R"({"changes": {"roll.damping": 1}})", 400, "expected plunge.<param>"},
      {R"({"changes": {"plunge.mass": 1}})", 400, "damping or k0"},
      {R"({"changes": {"plunge.damping": "15"}})", 400, "finite number"},
      {R"({"changes": {"plunge.damping": 15}, "ramp_s": -1})", 400, "ramp_s"},
      {R"({"changes": {"plunge.damping": 15}, "speed": 1})", 400, "unknown key 'speed'"},
      // Default bounds: plunge damping <= 19.9 kg/s, pitch k0 >= 0, k3 not bounded.
      {R"({"changes": {"plunge.damping": 20}})", 422, "outside the config's live_bounds"},
      {R"({"changes": {"plunge.damping": 15, "pitch.k0": -0.1}})", 422, "pitch.k0 = -0.1"},
      {R"({"changes": {"pitch.k3": 1}})", 422, "bound only k0 ... k2"},
  };
  for (const Bad& b : bad) {
    r = s.Post("/api/set", b.body, s.options.token);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, b.status) << b.body;
    EXPECT_NE(ErrorOf(r).find(b.reason), std::string::npos) << b.body << " -> " << ErrorOf(r);
  }
  EXPECT_FALSE(s.slot.Pending());  // nothing reached the loop
  EXPECT_FALSE(s.stop.load());
  EXPECT_EQ(Json::parse(s.client->Get("/api/info")->body)["laws"]["plunge"]["damping"], 14.0);
  EXPECT_EQ(s.monitor->counters().changes_refused, 10u);
}

TEST(Monitor, ChangesOnlyWhileRunningAndNotBeforeTheLoopTookThePrevious) {
  LiveServer s;
  s.Record(0.1, 2);
  const std::string body = R"({"changes": {"plunge.damping": 16}})";
  ASSERT_EQ(s.Post("/api/set", body, s.options.token)->status, 200);
  auto r = s.Post("/api/set", body, s.options.token);  // the "loop" never takes the first
  EXPECT_EQ(r->status, 503);
  EXPECT_NE(ErrorOf(r).find("not taken the previous"), std::string::npos);
  s.Record(0.2, 3);  // STOPPING
  r = s.Post("/api/set", body, s.options.token);
  EXPECT_EQ(r->status, 409);
  EXPECT_NE(ErrorOf(r).find("STOPPING"), std::string::npos);
}

TEST(Monitor, StopAndWindOffSetTheFlags) {
  LiveServer s;
  EXPECT_EQ(s.Post("/api/stop", "", s.options.token)->status, 200);
  EXPECT_TRUE(s.stop.load());
  EXPECT_EQ(s.Post("/api/wind_off", "", s.options.token)->status, 200);
  EXPECT_TRUE(s.wind_off.load());
  s.monitor->OnRunEnd(Json{{"final_state", "SAFE"}});
  auto r = s.Post("/api/stop", "", s.options.token);
  EXPECT_EQ(r->status, 409);
  EXPECT_NE(ErrorOf(r).find("ended"), std::string::npos);
}

TEST(Monitor, StreamCarriesDecimatedSamplesAndState) {
  LiveServer s;
  // 10 kHz records for 0.1 s: every 50th reaches the 200 Hz stream.
  for (int k = 0; k < 1000; ++k) s.Record(k / 1e4, 2);
  // A newly connected client first gets the history published so far: wait (up to 5 s on a loaded
  // machine) until the publisher has published all 20 samples.
  Json m;
  for (int attempt = 0; attempt < 50; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a few publish periods
    std::string got;
    httplib::Client c("127.0.0.1", s.monitor->port());
    c.set_read_timeout(5);
    c.Get("/api/stream", [&](const char* data, size_t n) {
      got.append(data, n);
      return got.find("\n\n") == std::string::npos;  // the first whole event is enough
    });
    ASSERT_EQ(got.rfind("event: update\ndata: ", 0), 0u) << got.substr(0, 200);
    const size_t start = got.find("data: ") + 6;
    m = Json::parse(got.substr(start, got.find("\n\n") - start));
    if (m["samples"].size() >= 20u) break;
  }
  EXPECT_EQ(m["samples"].size(), 20u);
  EXPECT_EQ(m["samples"][1][0], 50 / 1e4);
  EXPECT_EQ(m["state"]["state"], "RUNNING");
  EXPECT_EQ(m["state"]["records_written"], 1000);
  EXPECT_GT(m["state"]["step_ns"]["p99"].get<double>(), 1000.0);
  EXPECT_EQ(s.monitor->counters().samples_dropped, 0u);
}

TEST(Monitor, FullQueueDropsAndCounts) {
  runtime::ParamSlot slot;
  MonitorOptions o;
  o.token = NewToken();
  o.queue_capacity = 16;
  Monitor m(o);  // not started: nobody drains the queue
  m.AttachLive({&slot, nullptr, nullptr});
  m.OnRunStart(Info());
  runtime::LogRecord r;
  for (int k = 0; k < 50 * 40; ++k) m.OnRecord(r);
  EXPECT_EQ(m.counters().samples_queued, 16u);
  EXPECT_EQ(m.counters().samples_dropped, 24u);
}

TEST(Monitor, ViewsAFinishedLogWithItsLiveChanges) {
  const std::string dir = vsds::testing::MakeTempDir("monitor_view");
  const std::string path = dir + "/run.csv";
  runtime::LogWriter log;
  log.Open(path, {{"format", "vsds.runlog/1"}, {"scenario", "case1"}, {"config_hash", "abc"}});
  runtime::LogRecord r;
  for (int k = 0; k < 100; ++k) {
    r.t_s = k * 1e-4;
    r.q_measured[0] = k;
    while (!log.Push(r)) std::this_thread::yield();
  }
  log.Close({{"final_state", "SAFE"}, {"live_change", R"({"id": 1, "t_s": 0.005})"}});
  MonitorOptions o;
  o.endpoint = ParseEndpoint("127.0.0.1:0", "test");
  o.token = NewToken();
  Monitor m(o);
  m.LoadFinishedLog(path);
  std::string error;
  ASSERT_TRUE(m.Start(&error)) << error;
  httplib::Client c("127.0.0.1", m.port());
  auto res = c.Get("/api/log");
  ASSERT_TRUE(res);
  const Json j = Json::parse(res->body);
  EXPECT_EQ(j["rows"], 100);
  EXPECT_EQ(j["samples"][42][1], 42.0);
  EXPECT_EQ(j["events"][0]["t_s"], 0.005);
  EXPECT_EQ(j["metadata"]["final_state"], "SAFE");
  res = c.Post("/api/set", {{"X-Vsds-Token", o.token}}, R"({"changes": {"plunge.damping": 1}})",
               "application/json");
  EXPECT_EQ(res->status, 409);
  // Not a run log: refused naming the file.
  vsds::testing::WriteTextFile(dir + "/bad.csv", "a,b\n1,2\n");
  Monitor bad(o);
  try {
    bad.LoadFinishedLog(dir + "/bad.csv");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:1: unknown log column 't' (header has: a, b)"),
              std::string::npos)
        << e.what();
  }
}

TEST(Monitor, EndpointsAndKeys) {
  EXPECT_EQ(ParseEndpoint("127.0.0.1:8716", "x").port, 8716);
  EXPECT_THROW(ParseEndpoint("127.0.0.1", "x"), InputError);
  EXPECT_THROW(ParseEndpoint("127.0.0.1:99999", "x"), InputError);
  EXPECT_THROW(ParseEndpoint("host:12a", "x"), InputError);
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
  const std::string a = NewToken(), b = NewToken();
  EXPECT_EQ(a.size(), 32u);
  EXPECT_NE(a, b);
  ParamKey k;
  EXPECT_EQ(ParseParamKey("pitch.k2", &k), "");
  EXPECT_EQ(k.dof, 1);
  EXPECT_EQ(k.term, 2);
  EXPECT_NE(ParseParamKey("pitch.k8", &k), "");
}

// The commands as a user runs them: `vsds run --monitor` and `vsds set` from another process
// (accepted, refused out of range and with a wrong token, logged), and the usage errors.
TEST(MonitorCli, SetChangesALiveRunAndTheLogAndSummaryRecordIt) {
  const std::string dir = vsds::testing::MakeTempDir("monitor_cli");
  const std::string src = vsds::testing::SourceDir();
  const auto synth = vsds::testing::RunVsds(
      {"synthesize", "--design", src + "/data/designs/default.json", "--out", dir + "/c.json"});
  ASSERT_EQ(synth.exit_status, 0) << synth.err;
  const std::string token_file = dir + "/token", log = dir + "/run.csv", err = dir + "/err.txt";
  // In the background, with its stderr in a file: the monitor's URL (and port) is printed there.
  const std::string cmd = std::string(VSDS_BINARY) + " run --config " + dir +
                          "/c.json --scenario " + src +
                          "/data/scenarios/case1.json --duration 3 --realtime --priority 0 "
                          "--overrun-consecutive 1000000000 --overrun-total 1000000000 --log " +
                          log + " --summary " + dir + "/summary.json --monitor 127.0.0.1:0 " +
                          "--monitor-token-file " + token_file + " > " + dir + "/out.txt 2> " + err;
  int run_status = -1;
  std::thread runner([&] { run_status = std::system(cmd.c_str()); });
  std::string port;
  for (int i = 0; i < 600 && port.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream in(err);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find("monitor at http://127.0.0.1:");
    if (at != std::string::npos) {
      const size_t p0 = at + std::string("monitor at http://127.0.0.1:").size();
      port = text.substr(p0, text.find('/', p0) - p0);
    }
  }
  ASSERT_FALSE(port.empty()) << "no monitor URL on the run's stderr";
  const std::string monitor = "127.0.0.1:" + port;
  // Until the loop runs, a change is refused (409/503); retry while the run starts.
  vsds::testing::CliResult set;
  for (int i = 0; i < 100; ++i) {
    set = vsds::testing::RunVsds(
        {"set", "--monitor", monitor, "--token-file", token_file, "plunge.damping=15"});
    if (set.exit_status == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(set.exit_status, 0) << set.err;
  EXPECT_NE(set.out.find("change 1 accepted"), std::string::npos) << set.out;
  const auto far = vsds::testing::RunVsds(
      {"set", "--monitor", monitor, "--token-file", token_file, "plunge.damping=25"});
  EXPECT_EQ(far.exit_status, 2);
  EXPECT_NE(far.err.find("outside the config's live_bounds"), std::string::npos) << far.err;
  const auto wrong = vsds::testing::RunVsds(
      {"set", "--monitor", monitor, "--token", std::string(32, 'f'), "plunge.damping=16"});
  EXPECT_EQ(wrong.exit_status, 2);
  EXPECT_NE(wrong.err.find("wrong token"), std::string::npos) << wrong.err;
  runner.join();
  EXPECT_EQ(run_status, 0) << vsds::testing::ReadTextFile(err);
  const std::string text = vsds::testing::ReadTextFile(log);
  const size_t line = text.find("# live_change: ");
  ASSERT_NE(line, std::string::npos);
  const Json change = Json::parse(text.substr(line + 15, text.find('\n', line) - line - 15));
  EXPECT_EQ(change["id"], 1);
  EXPECT_EQ(change["plunge"]["from"]["damping"], 14.0);
  EXPECT_EQ(change["plunge"]["to"]["damping"], 15.0);
  EXPECT_EQ(text.find("# live_change: ", line + 1), std::string::npos);  // only the accepted one
  const Json summary = ReadJsonFile(dir + "/summary.json");
  ASSERT_EQ(summary["live_changes"].size(), 1u);
  EXPECT_EQ(summary["live_changes"][0], change);
}

TEST(MonitorCli, UsageErrorsAreExitTwoWithTheReason) {
  const std::string dir = vsds::testing::MakeTempDir("monitor_cli_usage");
  auto r = vsds::testing::RunVsds(
      {"set", "--monitor", "127.0.0.1:1", "--token", "x", "plunge.damping=15"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("no monitor at 127.0.0.1:1"), std::string::npos) << r.err;
  r = vsds::testing::RunVsds({"set", "--monitor", "127.0.0.1:1", "--token", "x", "plunge.c=1"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("damping or k0"), std::string::npos) << r.err;
  r = vsds::testing::RunVsds({"set", "--monitor", "127.0.0.1:1", "--token", "x", "pitch.k0=abc"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("finite number"), std::string::npos) << r.err;
  r = vsds::testing::RunVsds({"view", dir + "/missing.csv", "--monitor", "127.0.0.1:0"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("missing.csv: cannot open"), std::string::npos) << r.err;
  const std::string src = vsds::testing::SourceDir();
  r = vsds::testing::RunVsds({"run", "--config", dir + "/none.json", "--scenario",
                              src + "/data/scenarios/case1.json", "--monitor", "127.0.0.1:0"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--monitor needs --log"), std::string::npos) << r.err;
  vsds::testing::WriteTextFile(dir + "/bad.csv", "# live_change: {\"id\": 1}\n");
  const auto synth = vsds::testing::RunVsds(
      {"synthesize", "--design", src + "/data/designs/default.json", "--out", dir + "/c.json"});
  ASSERT_EQ(synth.exit_status, 0) << synth.err;
  r = vsds::testing::RunVsds({"run", "--config", dir + "/c.json", "--scenario",
                              src + "/data/scenarios/case1.json", "--duration", "0.01",
                              "--replay-changes", dir + "/bad.csv"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("bad.csv:1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ramp_s"), std::string::npos) << r.err;
  // A run its own checks refuse (here a scenario beyond the airspeed the restrain law was checked
  // for) serves no page and writes no token file: refused before the monitor starts.
  Json fast = ReadJsonFile(src + "/data/scenarios/case1.json");
  fast["airspeed_mps"] = 80.0;
  vsds::testing::WriteTextFile(dir + "/fast.json", fast.dump());
  r = vsds::testing::RunVsds({"run", "--config", dir + "/c.json", "--scenario", dir + "/fast.json",
                              "--log", dir + "/fast.csv", "--monitor", "127.0.0.1:0",
                              "--monitor-token-file", dir + "/token"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("airspeed_mps"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("monitor at"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/token"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/fast.csv"));
}

}  // namespace
}  // namespace vsds::monitor
