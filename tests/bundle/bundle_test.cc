// The runtime with the bundled pieces (simulated rig, MESO, UIE-LQG from `vsds synthesize` on the
// committed default design, case 1 scenario): fault injection on the simulated rig, UDP against the
// in-process rig, the CLI contract, and no allocation in the real step.
#include <dirent.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <thread>

#include "bundle/adapters.h"
#include "bundle/run.h"
#include "bundle/sim_backend.h"
#include "common/error.h"
#include "common/json_io.h"
#include "runtime/doubles.h"
#include "runtime/dropping_proxy.h"
#include "runtime/log_parse.h"
#include "runtime/test_key.h"
#include "runtime/udp_rig.h"
#include "testing/alloc_counter.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::bundle {
namespace {

using runtime::FaultReason;
using runtime::FaultReasonName;
using runtime::RigBackend;
using runtime::SafetyState;
namespace testing = runtime::testing;
using testing::FaultInjectingRig;

std::string Case1() { return vsds::testing::SourceDir() + "/data/scenarios/case1.json"; }

// The default rig with a tunnel that spins down in 0.7 s instead of 7 s (real-time runs wait for
// the wind to go off in wall-clock time).
std::string FastTunnelRig() {
  static const std::string path = [] {
    Json rig = ReadJsonFile(vsds::testing::SourceDir() + "/data/rig/default.json");
    rig["tunnel"]["wind_down_mps_per_s"] = 20.0;
    const std::string p = vsds::testing::MakeProgramTempDir("fast_tunnel") + "/rig.json";
    vsds::testing::WriteTextFile(p, rig.dump());
    return p;
  }();
  return path;
}

// One controller config for the whole suite, from the committed default design.
class Bundled : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = vsds::testing::MakeTempDir("bundled");
    config_ = dir_ + "/controller.json";
    const auto r = vsds::testing::RunVsds(
        {"synthesize", "--design", vsds::testing::SourceDir() + "/data/designs/default.json",
         "--out", config_});
    ASSERT_EQ(r.exit_status, 0) << r.err;
  }
  RunOptions Options(const std::string& tag, double duration_s) {
    RunOptions o;
    o.config_path = config_;
    o.scenario_path = Case1();
    o.duration_s = duration_s;
    const std::string d = vsds::testing::MakeTempDir(tag);
    o.log_path = d + "/run.csv";
    o.summary_path = d + "/summary.json";
    return o;
  }
  static std::string dir_, config_;
};
std::string Bundled::dir_, Bundled::config_;

// The fault checks of the issue: FAULT with the reason, zero command from the fault period on
// (at the latest one period after the cause), a complete and readable log, the summary's safe_stop.
void ExpectFault(const RunReport& report, const RunOptions& o, FaultReason reason,
                 size_t cause_period) {
  EXPECT_EQ(report.final_state, "FAULT");
  EXPECT_EQ(report.fault, FaultReasonName(reason));
  const testing::ParsedRunLog log = testing::ParseRunLog(o.log_path);
  ASSERT_TRUE(log.readable) << log.problem;
  ASSERT_EQ(log.rows.size(), report.summary.periods);
  EXPECT_EQ(log.meta.at("safe_stop"), FaultReasonName(reason));
  EXPECT_EQ(log.meta.at("records_dropped"), "0");
  EXPECT_EQ(log.meta.at("config_hash"), report.summary.config_hash);
  size_t first = log.rows.size();
  for (size_t i = 0; i < log.rows.size(); ++i) {
    if (log.At(i, "state") == double(SafetyState::kFault)) {
      first = i;
      break;
    }
  }
  ASSERT_LT(first, log.rows.size());
  EXPECT_GE(first, cause_period);
  EXPECT_LE(first, cause_period + 1);  // zero command within one period of the cause
  EXPECT_EQ(log.At(first, "fault"), double(reason));
  for (size_t i = first; i < log.rows.size(); ++i) {
    ASSERT_EQ(log.At(i, "u_plunge_v"), 0.0) << "row " << i;
    ASSERT_EQ(log.At(i, "u_pitch_v"), 0.0) << "row " << i;
  }
  const Json summary = ReadJsonFile(o.summary_path);
  EXPECT_EQ(summary["safe_stop"]["reason"], FaultReasonName(reason));
  EXPECT_EQ(summary["log"]["records_dropped"], 0);
}

TEST_F(Bundled, SensorFreezeFaultsStale) {
  RunOptions o = Options("freeze", 0.5);
  std::unique_ptr<FaultInjectingRig> f;
  o.decorate_rig = [&](RigBackend* b) {
    f.reset(new FaultInjectingRig(b, FaultInjectingRig::Fault::kFreeze, 2000));
    return f.get();
  };
  const RunReport r = ExecuteRun(o);
  ExpectFault(r, o, FaultReason::kStaleSensor, 2000 + 20);
  EXPECT_EQ(f->last_.u_v[0], 0.0);
}

TEST_F(Bundled, NanFromASensorFaults) {
  RunOptions o = Options("nan", 0.5);
  std::unique_ptr<FaultInjectingRig> f;
  o.decorate_rig = [&](RigBackend* b) {
    f.reset(new FaultInjectingRig(b, FaultInjectingRig::Fault::kNanForce, 3000));
    return f.get();
  };
  ExpectFault(ExecuteRun(o), o, FaultReason::kNonFiniteSensor, 3000);
}

TEST_F(Bundled, PositionEnvelopeBreachFaults) {
  RunOptions o = Options("envelope", 0.5);
  std::unique_ptr<FaultInjectingRig> f;
  o.decorate_rig = [&](RigBackend* b) {
    f.reset(new FaultInjectingRig(b, FaultInjectingRig::Fault::kPositionOffset, 2500));
    f->offset_counts_ = 1000000;  // far outside the pitch envelope of the config
    return f.get();
  };
  // The sensors are still trustworthy: the run restrains the airfoil (issue 20), it does not
  // release it; the fault is latched and reported.
  const RunReport r = ExecuteRun(o);
  EXPECT_EQ(r.final_state, "SAFE");
  EXPECT_EQ(r.fault, "position_envelope");
  EXPECT_EQ(r.summary.stop.path, "restrain");
  EXPECT_EQ(r.summary.stop.cause, "fault");
  const testing::ParsedRunLog log = testing::ParseRunLog(o.log_path);
  ASSERT_TRUE(log.readable) << log.problem;
  EXPECT_EQ(log.meta.at("safe_stop"), "position_envelope");
  EXPECT_EQ(log.meta.at("stop_path"), "restrain");
  EXPECT_EQ(log.At(2500, "fault"), double(FaultReason::kPositionEnvelope));
  EXPECT_EQ(log.At(2499, "fault"), 0.0);
  EXPECT_EQ(log.At(2500, "state"), double(SafetyState::kStopping));
  for (size_t i = 0; i < log.rows.size(); ++i) ASSERT_EQ(log.At(i, "brake"), 0.0) << i;
}

TEST_F(Bundled, LateCycleBurstFaultsOnTheOverrunBudget) {
  RunOptions o = Options("burst", 0.4);
  o.realtime = true;
  o.realtime_options.lock_memory = false;
  o.realtime_options.fifo_priority = 0;
  o.overrun_total_max = 1000000;  // this machine has no RT kernel: only the burst may decide
  std::unique_ptr<FaultInjectingRig> f;
  o.decorate_rig = [&](RigBackend* b) {
    f.reset(new FaultInjectingRig(b, FaultInjectingRig::Fault::kBurstDelay, 1000, 30));
    f->delay_ns_ = 1000000;  // 1 ms of work in a 100 us period
    return f.get();
  };
  const RunReport r = ExecuteRun(o);
  EXPECT_EQ(r.fault, "overrun_consecutive");
  // The 10th consecutive overrun is known after its period's write; the next period begins the
  // stop.
  const testing::ParsedRunLog log = testing::ParseRunLog(o.log_path);
  ASSERT_TRUE(log.readable) << log.problem;
  // Overruns leave the sensors trustworthy: the stop blends into the restrain law (issue 20).
  size_t first = 0;
  while (first < log.rows.size() && log.At(first, "fault") == 0.0) ++first;
  ASSERT_LT(first, log.rows.size());
  EXPECT_EQ(log.At(first, "state"), double(SafetyState::kStopping));
  EXPECT_EQ(r.summary.stop.path, "restrain");
  EXPECT_LE(first, 1000u + 10u);
  // Still driving (the restrain law), never braking.
  EXPECT_NE(log.At(first + 10, "u_plunge_v"), 0.0);
  for (size_t i = first; i < log.rows.size(); ++i) ASSERT_EQ(log.At(i, "brake"), 0.0) << i;
  const Json summary = ReadJsonFile(o.summary_path);
  EXPECT_GE(summary["overruns"]["longest_consecutive"].get<int>(), 10);
  EXPECT_GE(summary["wake_latency_ns"]["count"].get<int>(), 1000);
  // No --cpu: the loop ran pinned to the last CPU it may use (on two or more), and says where.
  const int cpu = runtime::ResolveLoopCpu(runtime::RealtimeOptions::kAutoCpu);
  EXPECT_EQ(summary["realtime_setup"]["cpu"].get<int>(), cpu);
  EXPECT_EQ(summary["realtime_setup"]["cpu_pinned"].get<bool>(), cpu >= 0);
}

// A previous run's log and summary, and the check that a run that did not start left them alone
// (byte for byte, no .partial beside them).
const char kPreviousLog[] = "# format: vsds.runlog/1\nt\n0\n";
const char kPreviousSummary[] = "{\"previous\": true}\n";
void PlantPreviousOutputs(const RunOptions& o) {
  std::ofstream(o.log_path) << kPreviousLog;
  std::ofstream(o.summary_path) << kPreviousSummary;
}
std::string FileText(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void ExpectPreviousOutputs(const RunOptions& o) {
  EXPECT_EQ(FileText(o.log_path), kPreviousLog);
  EXPECT_EQ(FileText(o.summary_path), kPreviousSummary);
  EXPECT_FALSE(std::ifstream(o.log_path + ".partial").good());
}

// A rig that cannot start (a Comedi device or UDP server that is not there).
class NotStartingRig : public FaultInjectingRig {
 public:
  using FaultInjectingRig::FaultInjectingRig;
  bool Start(std::string* e) override {
    *e = "the rig is switched off";
    return false;
  }
};

TEST_F(Bundled, ARigThatDoesNotStartLeavesThePreviousOutputsAlone) {
  for (const char* name : {"run.csv", "run.mat"}) {
    RunOptions o = Options("no_start", 0.5);
    o.log_path = o.log_path.substr(0, o.log_path.rfind('/') + 1) + name;
    std::unique_ptr<NotStartingRig> f;
    o.decorate_rig = [&](RigBackend* b) {
      f.reset(new NotStartingRig(b, FaultInjectingRig::Fault::kNone, 0));
      return f.get();
    };
    PlantPreviousOutputs(o);
    try {
      ExecuteRun(o);
      ADD_FAILURE() << "expected InputError";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("switched off"), std::string::npos) << e.what();
    }
    ExpectPreviousOutputs(o);
  }
}

TEST_F(Bundled, WrongConfigHashIsRefusedBeforeArming) {
  // A hand-edited gain: the content no longer matches the stored hash.
  Json cfg = ReadJsonFile(config_);
  Json& kx = cfg["dofs"]["plunge"]["discrete"]["Kx"];
  kx[0][0] = kx[0][0].get<double>() * 1.5;
  const std::string tampered = vsds::testing::MakeTempDir("tampered") + "/controller.json";
  WriteJsonFileAtomically(tampered, cfg);
  RunOptions o = Options("hash", 0.5);
  o.config_path = tampered;
  // The previous run's outputs at the same paths stay as they were (issue 19: a refusal used to
  // replace them with a metadata-only record).
  PlantPreviousOutputs(o);
  try {
    ExecuteRun(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("content_hash"), std::string::npos) << e.what();
  }
  ExpectPreviousOutputs(o);
  // A correct file with a different pinned hash is refused the same way.
  RunOptions pinned = Options("pinned", 0.5);
  pinned.expected_config_hash = std::string(64, '0');
  EXPECT_THROW(ExecuteRun(pinned), InputError);
  // The CLI maps it to exit status 2 with the reason on one line.
  const auto cli = vsds::testing::RunVsds(
      {"run", "--config", tampered, "--scenario", Case1(), "--duration", "0.1"});
  EXPECT_EQ(cli.exit_status, 2);
  EXPECT_NE(cli.err.find("content_hash"), std::string::npos) << cli.err;
}

// A RigServer serving the simulated rig of case 1 in a thread.
struct ServedSim {
  sim::Scenario scenario = sim::LoadScenario(Case1());
  SimRigBackend rig{sim::DefaultRigParameters(), scenario, sim::RigOptions()};
  runtime::RigServer server{&rig, KeyedServerOptions()};
  std::thread thread;
  static runtime::RigServerOptions KeyedServerOptions() {
    runtime::RigServerOptions o;
    o.key = runtime::testing::TestKey();
    return o;
  }
  ServedSim() {
    server.Bind();
    thread = std::thread([this] { server.Serve(); });
  }
  ~ServedSim() {
    server.RequestStop();
    thread.join();
  }
};

TEST_F(Bundled, DroppedUdpDatagramsBeyondTheWatchdogFaultStale) {
  ServedSim served;
  testing::DroppingProxy proxy(served.server.port(), 1500, 1000000);
  RunOptions o = Options("udp_drop", 0.5);
  o.rig = "udp://127.0.0.1:" + std::to_string(proxy.port()) + "?key=" + testing::WriteTestKeyFile();
  o.udp_read_timeout_s = 0.2;  // the whole stale run waits this once (not per period)
  const RunReport r = ExecuteRun(o);
  // Datagram 1500 from the server (0 is INFO, 1 the sample after HELLO, k + 1 the answer to the
  // command of period k - 1) is the sample period 1499 would read: 20 stale periods are tolerated.
  ExpectFault(r, o, FaultReason::kStaleSensor, 1499 + 20);
  EXPECT_GT(proxy.dropped(), 0u);
}

// Done-criterion of the issue: 10 s of case 1 over udp://127.0.0.1 against the rig server gives
// the in-process summary, with 0 lost records. In lock-step the network path carries the same
// doubles bit for bit, so "within noise" is in fact equality; the tolerance only allows for
// a different but equally valid rounding should the transport ever change.
TEST_F(Bundled, TenSecondsOverUdpMatchTheInProcessRun) {
  constexpr double kSummaryRelTol = 1e-9;
  RunOptions local = Options("udp_local", 10);
  const RunReport a = ExecuteRun(local);
  ServedSim served;
  RunOptions remote = Options("udp_remote", 10);
  remote.rig = "udp://127.0.0.1:" + std::to_string(served.server.port()) +
               "?key=" + testing::WriteTestKeyFile();
  const RunReport b = ExecuteRun(remote);
  ASSERT_EQ(a.final_state, "SAFE");
  ASSERT_EQ(b.final_state, "SAFE");
  const Json sa = RunSummaryToJson(a.summary);
  const Json sb = RunSummaryToJson(b.summary);
  EXPECT_EQ(sa["periods"], sb["periods"]);
  for (const char* dof : {"plunge", "pitch"}) {
    for (const char* key : {"tracking_rms", "tracking_nrmse_percent", "phase_lag_deg"}) {
      const double x = sa["dofs"][dof][key], y = sb["dofs"][dof][key];
      EXPECT_NEAR(x, y, kSummaryRelTol * std::max(1.0, std::abs(x))) << dof << " " << key;
    }
  }
  for (const char* key : {"h_amplitude_m", "alpha_amplitude_rad", "frequency_hz"}) {
    const double x = sa["flutter"][key], y = sb["flutter"][key];
    EXPECT_NEAR(x, y, kSummaryRelTol * std::max(1e-12, std::abs(x))) << key;
  }
  EXPECT_EQ(sa["flutter"]["lco"], sb["flutter"]["lco"]);
  EXPECT_EQ(sa["log"]["records_dropped"], 0);
  EXPECT_EQ(sb["log"]["records_dropped"], 0);
  EXPECT_EQ(sb["log"]["records_written"], sb["periods"]);
  EXPECT_EQ(sb["udp"]["lost"], 0);
  EXPECT_EQ(sb["udp"]["reads_without_sample"], 0);
  EXPECT_EQ(sb["udp"]["bad_crc"], 0);
}

TEST_F(Bundled, IdealRigIsThePerfectSpring) {
  RunOptions o = Options("ideal", 2);
  o.rig = "ideal";
  const RunReport r = ExecuteRun(o);
  EXPECT_EQ(r.final_state, "SAFE");
  // The "measured" force of the ideal rig is the law on the true state: after the soft start the
  // tracking error is rounding only.
  EXPECT_LT(r.summary.dofs[0].tracking_rms, 1e-12);
  EXPECT_LT(r.summary.dofs[1].tracking_rms, 1e-12);
}

TEST_F(Bundled, RealStepAllocatesNothing) {
  const config::ControllerConfig cfg = config::LoadControllerConfig(config_);
  const sim::Scenario scenario = sim::LoadScenario(Case1());
  SimRigBackend rig(sim::DefaultRigParameters(), scenario, sim::RigOptions());
  MesoEstimator meso(cfg.meso, cfg.rate_hz);
  UieLqgController c0(cfg.dofs.at("plunge"), control::ControllerKind::kUieLqg),
      c1(cfg.dofs.at("pitch"), control::ControllerKind::kUieLqg);
  runtime::SafetyOptions so = SafetyOptionsFor(cfg);
  so.ramp_up_s = 0.2;
  runtime::SafetySupervisor safety(so);
  runtime::LoopOptions lo;
  lo.duration_s = 2;
  runtime::LoopComponents c;
  c.rig = &rig;
  c.estimator = &meso;
  c.controllers[0] = &c0;
  c.controllers[1] = &c1;
  c.laws[0] = LawFor(cfg.dofs.at("plunge"), scenario.plunge);
  c.laws[1] = LawFor(cfg.dofs.at("pitch"), scenario.pitch);
  c.safety = &safety;
  runtime::LogWriter log;
  log.Open(vsds::testing::MakeTempDir("bundled_alloc") + "/run.csv", {});
  c.log = &log;
  runtime::RuntimeLoop loop(lo, c);
  std::string e;
  ASSERT_TRUE(loop.Prepare(cfg.content_hash, &e)) << e;
  loop.Step(0);
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 5000; ++k) loop.Step(0);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(safety.state(), SafetyState::kRunning)
      << FaultReasonName(safety.fault()) << " at " << safety.fault_time_s();
  log.Close({});
}

// Issue 19: a run whose log fails (here: the file-size limit, as a full disk would) exits non-zero
// naming the log, never 0 with the error only in the summary.
TEST_F(Bundled, CliRunWhoseLogFailsExitsNonZero) {
  const std::string d = vsds::testing::MakeTempDir("cli_run_log_fails");
  struct rlimit old_limit;
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  struct rlimit small = old_limit;
  small.rlim_cur = 256 * 1024;  // a 1 s run's log is ~3 MB; the summary and outputs are far smaller
  signal(SIGXFSZ, SIG_IGN);     // a write past the limit then fails with EFBIG (inherited by vsds)
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const auto r =
      vsds::testing::RunVsds({"run", "--config", config_, "--scenario", Case1(), "--duration", "1",
                              "--log", d + "/run.csv", "--summary", d + "/s.json"});
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  signal(SIGXFSZ, SIG_DFL);
  EXPECT_EQ(r.exit_status, 1) << r.err;
  EXPECT_NE(r.err.find("run log failed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("run.csv.partial"), std::string::npos) << r.err;
  const Json s = ReadJsonFile(d + "/s.json");  // the summary is still written, with the error
  EXPECT_FALSE(s.at("log").at("error").get<std::string>().empty());
}

// A reader of the run's standard output that quits mid-run (a pager, `| head`) must not end the
// run by SIGPIPE: the run completes with its log and summary and exits 1 naming the stdout.
TEST_F(Bundled, CliRunWithAClosedStandardOutputCompletesAndSaysSo) {
  const std::string d = vsds::testing::MakeTempDir("cli_run_closed_stdout");
  const auto r =
      vsds::testing::RunVsds({"run", "--config", config_, "--scenario", Case1(), "--duration",
                              "0.5", "--log", d + "/run.csv", "--summary", d + "/s.json"},
                             vsds::testing::StandardOutput::kClosedPipe);
  EXPECT_EQ(r.exit_status, 1) << r.err;
  EXPECT_NE(r.err.find("cannot write the standard output: Broken pipe"), std::string::npos)
      << r.err;
  const Json s = ReadJsonFile(d + "/s.json");
  EXPECT_TRUE(s["safe_stop"].is_null());
  EXPECT_TRUE(s.at("log").at("error").get<std::string>().empty());
  const testing::ParsedRunLog log = testing::ParseRunLog(d + "/run.csv");
  EXPECT_TRUE(log.readable) << log.problem;
}

TEST_F(Bundled, CliRunWritesTheSummaryOfTheContract) {
  const std::string d = vsds::testing::MakeTempDir("cli_run");
  const auto r =
      vsds::testing::RunVsds({"run", "--config", config_, "--scenario", Case1(), "--duration", "1",
                              "--log", d + "/run.csv", "--summary", d + "/s.json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json s = ReadJsonFile(d + "/s.json");
  for (const char* key : {"deadline_misses", "step_time_ns", "tracking_rms",
                          "tracking_nrmse_percent", "flutter", "phase_lag_deg", "safe_stop"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  for (const char* key : {"p50", "p99", "max"}) EXPECT_TRUE(s["step_time_ns"].contains(key));
  for (const char* key : {"lco", "h_amplitude_m", "alpha_amplitude_rad", "frequency_hz"})
    EXPECT_TRUE(s["flutter"].contains(key));
  EXPECT_TRUE(s["safe_stop"].is_null());
  EXPECT_TRUE(s["tracking_rms"].contains("plunge"));
  EXPECT_TRUE(s["phase_lag_deg"].contains("pitch"));
  const testing::ParsedRunLog log = testing::ParseRunLog(d + "/run.csv");
  ASSERT_TRUE(log.readable) << log.problem;
  EXPECT_EQ(log.meta.at("rate_hz"), "10000");
  EXPECT_EQ(log.meta.at("controller"), "uie-lqg");
  EXPECT_GE(log.Col("u_plunge_v"), 0);
  EXPECT_GE(log.Col("force_n"), 0);

  const auto bad = vsds::testing::RunVsds(
      {"run", "--config", config_, "--scenario", Case1(), "--rig", "tcp://x:1"});
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("--rig"), std::string::npos) << bad.err;
  const auto bad_ctl = vsds::testing::RunVsds(
      {"run", "--config", config_, "--scenario", Case1(), "--controller", "pid"});
  EXPECT_EQ(bad_ctl.exit_status, 2);
  const auto missing =
      vsds::testing::RunVsds({"run", "--config", d + "/none.json", "--scenario", Case1()});
  EXPECT_EQ(missing.exit_status, 2);
  EXPECT_NE(missing.err.find("none.json"), std::string::npos) << missing.err;
}

TEST_F(Bundled, CliRunAgainstCliRigServer) {
  const std::string d = vsds::testing::MakeTempDir("cli_udp");
  // Any free port; the server tells it through --port-file.
  const std::string port_file = d + "/port";
  const std::string key = testing::WriteTestKeyFile();
  vsds::testing::CliResult server;
  std::thread t([&] {
    server = vsds::testing::RunVsds({"rig-server", "--scenario", Case1(), "--port", "0",
                                     "--port-file", port_file, "--once", "--key", key});
  });
  std::string port;
  for (int i = 0; i < 500 && port.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ifstream f(port_file);
    std::getline(f, port);
  }
  if (port.empty()) {
    t.join();  // the server failed to start and exited
    FAIL() << "rig-server did not start: " << server.err;
  }
  const auto r = vsds::testing::RunVsds({"run", "--config", config_, "--scenario", Case1(), "--rig",
                                         "udp://127.0.0.1:" + port + "?key=" + key, "--duration",
                                         "0.5", "--summary", d + "/s.json"});
  t.join();
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(server.exit_status, 0) << server.err;
  EXPECT_NE(server.out.find("serving the simulated rig"), std::string::npos) << server.out;
  const Json s = ReadJsonFile(d + "/s.json");
  EXPECT_EQ(s["udp"]["lost"], 0);
  EXPECT_EQ(s["final_state"], "SAFE");
}

// The pid of the running process whose command line contains `marker` (0 if none yet).
pid_t FindProcessWith(const std::string& marker) {
  DIR* d = opendir("/proc");
  pid_t found = 0;
  while (dirent* e = d != nullptr ? readdir(d) : nullptr) {
    const pid_t pid = pid_t(std::atoi(e->d_name));
    if (pid <= 0) continue;
    std::ifstream f(std::string("/proc/") + e->d_name + "/cmdline", std::ios::binary);
    std::string cmd((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (cmd.find(marker) != std::string::npos && cmd.find("vsds") != std::string::npos) {
      found = pid;
      break;
    }
  }
  if (d != nullptr) closedir(d);
  return found;
}

TEST_F(Bundled, SigintGivesARampedStop) {
  const std::string d = vsds::testing::MakeTempDir("sigint");
  vsds::testing::CliResult r;
  std::thread t([&] {
    r = vsds::testing::RunVsds({"run", "--config", config_, "--scenario", Case1(), "--duration",
                                "30", "--realtime", "--rig-params", FastTunnelRig(),
                                "--overrun-total", "100000000", "--overrun-consecutive",
                                "100000000", "--log", d + "/run.csv", "--summary", d + "/s.json"});
  });
  pid_t pid = 0;
  for (int i = 0; i < 200 && pid == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    pid = FindProcessWith(d + "/run.csv");
  }
  ASSERT_GT(pid, 0);
  // Signal once the loop has run a while (the log has grown past ~3000 rows of ~330 bytes), not
  // after a fixed wall time: on a loaded machine the start-up alone can take longer than that.
  const std::string partial = d + "/run.csv.partial";
  for (int i = 0; i < 1000; ++i) {
    std::ifstream f(partial, std::ios::binary | std::ios::ate);
    if (f.good() && f.tellg() > std::streamoff(1 << 20)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGINT);
  t.join();
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json s = ReadJsonFile(d + "/s.json");
  EXPECT_EQ(s["final_state"], "SAFE");
  EXPECT_EQ(s["safe_stop"]["reason"], "signal");
  const double stop_s = s["safe_stop"]["time_s"];
  EXPECT_GT(stop_s, 0.0);
  EXPECT_LT(stop_s, 29.0);
  const testing::ParsedRunLog log = testing::ParseRunLog(d + "/run.csv");
  ASSERT_TRUE(log.readable) << log.problem;
  EXPECT_EQ(log.meta.at("safe_stop"), "signal");
  // The stop is a blend, not a cut: over --ramp (0.2 s) the virtual law hands over to the
  // restrain law (weights summing to 1), which holds until the simulated tunnel's airspeed reads
  // wind off, then ramps out.
  const size_t n = log.rows.size();
  EXPECT_EQ(log.At(n - 1, "law_scale"), 0.0);
  EXPECT_EQ(log.At(n - 1, "state"), double(SafetyState::kSafe));
  // Located by the logged time, not by row count: under load the real-time loop may skip
  // periods it overran (they are counted as missed, not logged), so rows are not 0.1 ms apart.
  size_t mid = 0;
  while (mid < n && log.At(mid, "t") < stop_s + 0.1) ++mid;  // 0.1 s after the stop: mid-blend
  ASSERT_LT(mid, n);
  EXPECT_GT(log.At(mid, "law_scale"), 0.2);
  EXPECT_LT(log.At(mid, "law_scale"), 0.8);
  EXPECT_NEAR(log.At(mid, "law_scale") + log.At(mid, "restrain_scale"), 1.0, 1e-12);
  EXPECT_EQ(log.At(mid, "tunnel_stop"), 1.0);
  const Json& stop = s["stop"];
  EXPECT_EQ(stop["path"], "restrain");
  EXPECT_EQ(stop["cause"], "signal");
  // Restrained 0.2 s after the stop (to within a few periods the loop may have overrun), held
  // while the tunnel spins down at 20 m/s^2 from 14.8 m/s to 0.5 m/s, released 0.2 s later.
  EXPECT_NEAR(stop["restrained_s"].get<double>(), stop_s + 0.2, 2e-3);
  EXPECT_NEAR(stop["wind_off_s"].get<double>() - stop_s, (14.8 - 0.5) / 20.0, 0.01);
  EXPECT_NEAR(log.At(n - 1, "t"), stop["wind_off_s"].get<double>() + 0.2, 2e-3);
}

}  // namespace
}  // namespace vsds::bundle
