// The typed run summary: its one writer and one reader agree, the reader names a missing key, and
// the written keys are the contract's (interfaces.md `vsds run`).
#include "bundle/run_summary.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "bundle/backends.h"
#include "bundle/run.h"
#include "common/error.h"
#include "testing/test_paths.h"

namespace vsds::bundle {
namespace {

RunSummary SomeSummary() {
  RunSummary s;
  s.armed = true;
  s.vsds_version = "0.1.0";
  s.config_hash = std::string(64, 'a');
  s.scenario = "case1";
  s.rig = "udp://127.0.0.1:5555";
  s.controller = "uie-lqg";
  s.rate_hz = 10000;
  s.duration_s = 2.5;
  s.realtime = true;
  s.periods = 27001;
  s.running_samples = 25001;
  s.final_state = "FAULT";
  s.safe_stop = SafeStop{"stale_sensor", 1.25};
  s.warnings = {"a warning"};
  s.realtime_setup.memory_locked = true;
  s.realtime_setup.warnings = {"no SCHED_FIFO"};
  s.timing.deadline_misses = s.timing.overruns_total = 3;
  s.timing.longest_consecutive = 2;
  s.timing.worst_overrun_ns = 1.5e5;
  s.timing.missed_periods = 1;
  s.timing.step_time_ns = {400.5, 900.25, 8e6, 450.125, 27001};
  s.timing.control_time_ns = {100, 200, 300, 150, 27001};
  s.timing.wake_latency_ns = DurationFigures{5e4, 9e4, 2e6, 6e4, 27000};
  for (int i = 0; i < 2; ++i) {
    s.dofs[i].valid = true;
    s.dofs[i].tracking_rms = 0.1 * (i + 1);
    s.dofs[i].tracking_nrmse_percent = 4.4 + i;
    s.dofs[i].phase_lag_deg = -1.3 * i + 0.6;
    s.dofs[i].displacement_to_force_phase_deg = 12 + i;
    s.dofs[i].dominant_frequency_hz = 2.11;
    s.dofs[i].displacement_amplitude = 0.01 + i;
  }
  s.tracking_against = "true_state";
  s.flutter.lco = true;
  s.flutter.h_amplitude_m = 0.0115;
  s.flutter.alpha_amplitude_rad = 0.094;
  s.flutter.frequency_hz = 2.11;
  s.flutter.amplitude_ratio = 1.01;
  s.flutter.cycles = 31;
  runtime::LogWriterSummary log;
  log.opened = true;
  log.path = "/tmp/run.csv";
  log.records_written = 27001;
  log.closed_cleanly = true;
  s.log = log;
  s.backend = BackendDiagnostics{"udp", {{"accepted", 27001}, {"lost", 0}}};
  return s;
}

TEST(RunSummary, WriterAndReaderRoundTripEveryField) {
  const Json j = RunSummaryToJson(SomeSummary());
  const RunSummary r = RunSummaryFromJson(j, "summary.json");
  EXPECT_EQ(RunSummaryToJson(r), j);  // every field the writer writes, the reader reads
  EXPECT_EQ(r.safe_stop->reason, "stale_sensor");
  EXPECT_EQ(r.timing.wake_latency_ns->count, 27000u);
  EXPECT_EQ(r.dofs[1].tracking_nrmse_percent, 5.4);
  EXPECT_EQ(r.flutter.cycles, 31);
  EXPECT_EQ(r.log->records_written, 27001u);
}

TEST(RunSummary, ASummaryWrittenBeforeTheLoopsCpuWasRecordedStillReads) {
  RunSummary s = SomeSummary();
  s.realtime_setup.cpu_pinned = true;
  s.realtime_setup.cpu = 1;
  Json j = RunSummaryToJson(s);
  j["realtime_setup"].erase("cpu");  // the /1 layout before issue 16
  const RunSummary r = RunSummaryFromJson(j, "summary.json");
  EXPECT_EQ(r.realtime_setup.cpu, -1);
  EXPECT_TRUE(r.realtime_setup.cpu_pinned);
  EXPECT_TRUE(r.realtime_setup.memory_locked);
}

TEST(RunSummary, WritesTheContractsKeys) {
  RunSummary s = SomeSummary();
  s.realtime = false;
  s.timing.wake_latency_ns.reset();
  s.safe_stop.reset();
  s.log.reset();
  s.backend.reset();
  const Json j = RunSummaryToJson(s);
  EXPECT_EQ(j["format"], "vsds.run-summary/1");
  for (const char* key : {"deadline_misses", "step_time_ns", "tracking_rms",
                          "tracking_nrmse_percent", "flutter", "phase_lag_deg", "safe_stop"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_TRUE(j["safe_stop"].is_null());
  EXPECT_TRUE(j["wake_latency_ns"].is_null());
  EXPECT_TRUE(j["log"].is_null());
  EXPECT_FALSE(j.contains("udp"));
  EXPECT_EQ(j["tracking_nrmse_percent"]["pitch"], 5.4);
  EXPECT_EQ(j["dofs"]["pitch"]["tracking_nrmse_percent"], 5.4);
  EXPECT_EQ(RunSummaryToJson(RunSummaryFromJson(j, "s.json")), j);
}

TEST(RunSummary, AMissingFieldIsAnErrorNamingTheKey) {
  Json j = RunSummaryToJson(SomeSummary());
  j["flutter"].erase("alpha_amplitude_rad");
  try {
    RunSummaryFromJson(j, "results.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("results.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("flutter.alpha_amplitude_rad"), std::string::npos)
        << e.what();
  }
  j = RunSummaryToJson(SomeSummary());
  j["periods"] = -1;
  EXPECT_THROW(RunSummaryFromJson(j, "s.json"), InputError);
  j = RunSummaryToJson(SomeSummary());
  j["format"] = "vsds.run-summary/2";
  EXPECT_THROW(RunSummaryFromJson(j, "s.json"), InputError);
}

TEST(RunSummary, ARefusedRunWritesOnlyWhatItKnows) {
  RunSummary s;
  EXPECT_EQ(s.final_state, "not run");  // the defaults say "not run"
  s.config_hash = "abc";
  s.expected_config_hash = "def";
  s.final_state = "FAULT";
  s.safe_stop = SafeStop{"config_hash_mismatch", 0.0};
  const Json j = RunSummaryToJson(s);
  EXPECT_EQ(j.size(), 6u);
  EXPECT_EQ(j["expected_config_hash"], "def");
  EXPECT_EQ(j["periods"], 0);
  const RunSummary r = RunSummaryFromJson(j, "s.json");
  EXPECT_FALSE(r.armed);
  EXPECT_EQ(RunSummaryToJson(r), j);
}

// The README's backend table is the registry's own text, so a backend added in one place shows in
// the README or this test fails.
TEST(RunBackends, TheRuntimeReadmeTableIsTheRegistrys) {
  std::ifstream f(vsds::testing::SourceDir() + "/src/runtime/README.md");
  std::stringstream readme;
  readme << f.rdbuf();
  EXPECT_NE(readme.str().find(RunBackends().MarkdownTable()), std::string::npos)
      << "src/runtime/README.md must contain:\n"
      << RunBackends().MarkdownTable();
}

TEST(RunBackends, TheOptionsCheckReadsTheRegistry) {
  RunOptions o;
  o.config_path = "c.json";
  o.scenario_path = "s.json";
  std::string error;
  for (const char* rig : {"sim", "ideal", "udp://127.0.0.1:5555", "comedi:c.json"}) {
    o.rig = rig;
    EXPECT_TRUE(o.IsValid(&error)) << rig << ": " << error;
  }
  o.rig = "tcp://x:1";
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_EQ(error, "--rig 'tcp://x:1': expected " + RunBackends().UsageList());
  // interfaces.md's --rig list, the UDP URI carrying the pair's key file (issue 20: both ends sign
  // every datagram, so a keyless URI is refused when the backend is built).
  EXPECT_EQ(RunBackends().UsageList(),
            "sim, ideal, udp://HOST:PORT?key=FILE or comedi:CONFIG.json");
}

TEST(ControllerKind, NamesAndParsingArePairs) {
  for (const std::string& name : control::ControllerKindNames()) {
    control::ControllerKind k;
    ASSERT_TRUE(control::StringToControllerKind(name, &k)) << name;
    EXPECT_EQ(control::ToString(k), name);
  }
  EXPECT_EQ(control::ControllerKindNames(), (std::vector<std::string>{"uie-lqg", "lqg"}));
  control::ControllerKind k = control::ControllerKind::kLqg;
  EXPECT_FALSE(control::StringToControllerKind("pid", &k));
  EXPECT_EQ(k, control::ControllerKind::kLqg);  // untouched
}

}  // namespace
}  // namespace vsds::bundle
