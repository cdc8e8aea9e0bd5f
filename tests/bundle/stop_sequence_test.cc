// Issue 20: with the wind above the flutter speed, no start, stop or fault of a run on the
// simulated rig lets the airfoil touch an end stop, except the faults in which the loop cannot act,
// and those drive the brake output in the period they are detected. Both scenarios at 1.1 and 1.3
// times their linear flutter onset (found here by analysis::FindFlutterBoundary, independently of
// the runtime).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "analysis/flutter.h"
#include "bundle/run.h"
#include "common/error.h"
#include "common/json_io.h"
#include "runtime/doubles.h"
#include "runtime/log_parse.h"
#include "sim/scenario.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::bundle {
namespace {

using runtime::SafetyState;
namespace rt = runtime::testing;

// "At rest within 2 s" (issue 20): |h| <= 1 mm and |alpha| <= 0.5 deg (LoopOptions::rest_tolerance)
// from at most 2 s after the stop request on.
constexpr double kRestWithinS = 2.0;

struct Case {
  std::string name;  // case1_x1.1, ...
  std::string scenario;
};

class StopSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = vsds::testing::MakeTempDir("stop_sequence");
    // The demo's design (reports/demo: the models identified from the simulated rig's chirps, the
    // tuned MESO, data/designs/tuned.json's weights): its UIE-LQG lets flutter develop as on ideal
    // springs, so the stops below restrain a real limit cycle.
    config_ = Synthesize(DemoDesign(), "controller");
    // The same with a pitch envelope of +-0.05 rad (2.9 deg): above the onset the growing limit
    // cycle leaves it, a real envelope fault with the airfoil in motion.
    Json tight = DemoDesign();
    tight["dofs"]["pitch"]["limits"]["position_min"] = -0.05;
    tight["dofs"]["pitch"]["limits"]["position_max"] = 0.05;
    tight_config_ = Synthesize(tight, "tight_controller");
    cases_.clear();
    for (const char* c : {"case1", "case2"}) {
      const std::string src = vsds::testing::SourceDir() + "/data/scenarios/" + c + ".json";
      const analysis::FlutterResult f =
          analysis::FindFlutterBoundary(sim::LoadScenario(src), analysis::FlutterOptions());
      ASSERT_TRUE(f.found);
      for (double factor : {1.1, 1.3}) {
        Json s = ReadJsonFile(src);
        s["airspeed_mps"] = factor * f.flutter_speed_mps;
        const std::string name = std::string(c) + (factor < 1.2 ? "_x1.1" : "_x1.3");
        s["name"] = name;
        const std::string path = dir_ + "/" + name + ".json";
        vsds::testing::WriteTextFile(path, s.dump());
        cases_.push_back({name, path});
      }
    }
    // The same rig with a tunnel that spins down 10x faster, for the real-time runs (the hold
    // until wind off is wall-clock time there).
    Json rig = ReadJsonFile(vsds::testing::SourceDir() + "/data/rig/default.json");
    rig["tunnel"]["wind_down_mps_per_s"] = 20.0;
    fast_tunnel_rig_ = dir_ + "/fast_tunnel_rig.json";
    vsds::testing::WriteTextFile(fast_tunnel_rig_, rig.dump());
  }
  // reports/demo/design.json with its relative paths made absolute.
  static Json DemoDesign() {
    const std::string demo = vsds::testing::SourceDir() + "/reports/demo/";
    Json d = ReadJsonFile(demo + "design.json");
    for (const char* dof : {"plunge", "pitch"}) {
      d["dofs"][dof]["model"] = demo + d["dofs"][dof]["model"].get<std::string>();
    }
    d["meso"]["file"] = demo + d["meso"]["file"].get<std::string>();
    d["restrain"]["airfoil"] = demo + d["restrain"]["airfoil"].get<std::string>();
    return d;
  }
  static std::string Synthesize(const Json& design, const std::string& name) {
    const std::string path = dir_ + "/" + name + "_design.json", out = dir_ + "/" + name + ".json";
    vsds::testing::WriteTextFile(path, design.dump());
    const auto r = vsds::testing::RunVsds({"synthesize", "--design", path, "--out", out});
    EXPECT_EQ(r.exit_status, 0) << r.err;
    return out;
  }
  RunOptions Options(const Case& c, const std::string& tag, double duration_s) {
    RunOptions o;
    o.config_path = config_;
    o.scenario_path = c.scenario;
    o.duration_s = duration_s;
    const std::string d = vsds::testing::MakeTempDir(c.name + "_" + tag);
    o.log_path = d + "/run.csv";
    o.summary_path = d + "/summary.json";
    return o;
  }
  static std::string dir_, config_, tight_config_, fast_tunnel_rig_;
  static std::vector<Case> cases_;
};
std::string StopSequence::dir_, StopSequence::config_, StopSequence::tight_config_,
    StopSequence::fast_tunnel_rig_;
std::vector<Case> StopSequence::cases_;

// The airfoil came to rest on the restrain law, held until the wind was off, and never touched an
// end stop.
void ExpectRestrainedToRest(const RunReport& r, const std::string& what) {
  SCOPED_TRACE(what);
  const StopSummary& s = r.summary.stop;
  EXPECT_EQ(r.final_state, "SAFE");
  EXPECT_EQ(s.path, "restrain");
  ASSERT_TRUE(s.request_s && s.restrained_s && s.wind_off_s && s.released_s);
  EXPECT_FALSE(s.brake_s);
  ASSERT_TRUE(s.at_rest_after_s) << "not at rest when the run ended";
  EXPECT_LE(*s.at_rest_after_s, kRestWithinS);
  // The wind went off before the release (the simulated tunnel's airspeed signal).
  EXPECT_GT(*s.wind_off_s, *s.restrained_s);
  EXPECT_GT(s.held_s, 0.0);
  ASSERT_TRUE(r.summary.end_stops);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.summary.end_stops->impacts[i], 0u) << i;
}

TEST_F(StopSequence, AShortRunStartsRestrainedAndEndsAtRest) {
  for (const Case& c : cases_) {
    const RunReport r = ExecuteRun(Options(c, "start", 0.05));
    ExpectRestrainedToRest(r, c.name);
    EXPECT_EQ(r.summary.stop.cause, "duration");
    EXPECT_EQ(r.fault, "none");
  }
}

TEST_F(StopSequence, TheEndOfTheDurationRestrainsTheLimitCycle) {
  for (const Case& c : cases_) {
    const RunReport r = ExecuteRun(Options(c, "duration", 15.0));
    ExpectRestrainedToRest(r, c.name);
    EXPECT_EQ(r.fault, "none");
    // Not a trivial stop: flutter had grown (> 1 deg) when the stop began.
    EXPECT_GT(r.summary.stop.peak_alpha_rad, 1.0 * M_PI / 180) << c.name;
    std::printf("%s: peak |alpha| after the stop %.4f rad, at rest after %.3f s\n", c.name.c_str(),
                r.summary.stop.peak_alpha_rad, *r.summary.stop.at_rest_after_s);
  }
}

// What the SIGINT/SIGTERM handler does, from inside the run: the flag is set after 2 s of writes.
class SignalAfter : public rt::FaultInjectingRig {
 public:
  SignalAfter(runtime::RigBackend* inner, std::atomic<bool>* flag, uint64_t periods)
      : FaultInjectingRig(inner, Fault::kNone, 0), flag_(flag), periods_(periods) {}
  runtime::WriteStatus Write(const runtime::DriveCommand& c) noexcept override {
    if (writes_ + 1 >= periods_) flag_->store(true);
    return FaultInjectingRig::Write(c);
  }

 private:
  std::atomic<bool>* flag_;
  uint64_t periods_;
};

TEST_F(StopSequence, ASignalRestrainsTheAirfoil) {
  for (const Case& c : cases_) {
    std::atomic<bool> stop{false};
    RunOptions o = Options(c, "signal", 60.0);
    o.stop_request = &stop;
    std::unique_ptr<SignalAfter> wrap;
    o.decorate_rig = [&](runtime::RigBackend* b) {
      wrap = std::make_unique<SignalAfter>(b, &stop, 20000);
      return wrap.get();
    };
    const RunReport r = ExecuteRun(o);
    ExpectRestrainedToRest(r, c.name);
    EXPECT_EQ(r.summary.stop.cause, "signal");
    EXPECT_NEAR(*r.summary.stop.request_s, 2.0, 1e-3);
  }
}

TEST_F(StopSequence, APositionEnvelopeFaultRestrainsTheAirfoil) {
  for (const Case& c : cases_) {
    RunOptions o = Options(c, "envelope", 30.0);
    o.config_path = tight_config_;
    const RunReport r = ExecuteRun(o);
    EXPECT_LT(r.fault_time_s, 30.0) << c.name;  // the limit cycle left the envelope
    ExpectRestrainedToRest(r, c.name);
    EXPECT_EQ(r.fault, "position_envelope");
    EXPECT_EQ(r.summary.stop.cause, "fault");
  }
}

// Real time: 3 ms stalls in the read for 20 periods break the overrun budget (10 consecutive).
TEST_F(StopSequence, AnOverrunFaultRestrainsTheAirfoil) {
  for (const Case& c : cases_) {
    if (c.name.find("x1.3") == std::string::npos) continue;  // real time: keep the suite lean
    RunOptions o = Options(c, "overrun", 1.0);
    o.realtime = true;
    o.rig_params_path = fast_tunnel_rig_;
    std::unique_ptr<rt::FaultInjectingRig> wrap;
    o.decorate_rig = [&](runtime::RigBackend* b) {
      wrap = std::make_unique<rt::FaultInjectingRig>(b, rt::FaultInjectingRig::Fault::kBurstDelay,
                                                     5000, 20);
      return wrap.get();
    };
    const RunReport r = ExecuteRun(o);
    ExpectRestrainedToRest(r, c.name);
    EXPECT_EQ(r.fault, "overrun_consecutive");
  }
}

// The loop cannot act without samples: zero volts, brake and tunnel stop in the detecting period.
TEST_F(StopSequence, ASensorLossBrakesInThePeriodItIsDetected) {
  for (const Case& c : cases_) {
    RunOptions o = Options(c, "sensor_lost", 10.0);
    std::unique_ptr<rt::FaultInjectingRig> wrap;
    o.decorate_rig = [&](runtime::RigBackend* b) {
      wrap =
          std::make_unique<rt::FaultInjectingRig>(b, rt::FaultInjectingRig::Fault::kFreeze, 10000);
      return wrap.get();
    };
    const RunReport r = ExecuteRun(o);
    SCOPED_TRACE(c.name);
    EXPECT_EQ(r.final_state, "FAULT");
    EXPECT_EQ(r.fault, "stale_sensor");
    EXPECT_EQ(r.summary.stop.path, "zero_and_brake");
    ASSERT_TRUE(r.summary.stop.brake_s);
    EXPECT_DOUBLE_EQ(*r.summary.stop.brake_s, r.fault_time_s);
    // A log that could not be written (a full disk) says why, not just that it is missing.
    ASSERT_TRUE(r.summary.log && r.summary.log->closed_cleanly)
        << (r.summary.log ? r.summary.log->error : "no log summary");
    const rt::ParsedRunLog log = rt::ParseRunLog(o.log_path);
    ASSERT_TRUE(log.readable) << log.problem;
    size_t first = log.rows.size();
    for (size_t i = 0; i < log.rows.size() && first == log.rows.size(); ++i) {
      if (log.At(i, "state") == double(SafetyState::kFault)) first = i;
    }
    ASSERT_LT(first, log.rows.size());
    EXPECT_DOUBLE_EQ(log.At(first, "t"), r.fault_time_s);  // the detecting period
    for (size_t i = first; i < log.rows.size(); ++i) {
      ASSERT_EQ(log.At(i, "brake"), 1.0) << i;
      ASSERT_EQ(log.At(i, "tunnel_stop"), 1.0) << i;
      ASSERT_EQ(log.At(i, "u_plunge_v"), 0.0) << i;
      ASSERT_EQ(log.At(i, "u_pitch_v"), 0.0) << i;
    }
    EXPECT_TRUE(wrap->last_.brake);  // the last command the rig saw keeps the brake on
  }
}

// Zero volts from t = 1 s whatever the loop commands (a released airfoil): above the onset the
// airfoil flutters into its end stops, and the summary counts the impacts.
class ReleasedOnPurpose : public rt::FaultInjectingRig {
 public:
  explicit ReleasedOnPurpose(runtime::RigBackend* inner)
      : FaultInjectingRig(inner, Fault::kNone, 0) {}
  runtime::WriteStatus Write(const runtime::DriveCommand& c) noexcept override {
    runtime::DriveCommand zero = c;
    if (writes_ >= 10000) zero.u_v[0] = zero.u_v[1] = 0;
    return FaultInjectingRig::Write(zero);
  }
};

TEST_F(StopSequence, AnAirfoilReleasedOnPurposeHitsTheEndStops) {
  const Case& c = cases_.back();  // case2 at 1.3x the onset
  RunOptions o = Options(c, "released", 6.0);
  std::unique_ptr<ReleasedOnPurpose> wrap;
  o.decorate_rig = [&](runtime::RigBackend* b) {
    wrap = std::make_unique<ReleasedOnPurpose>(b);
    return wrap.get();
  };
  const RunReport r = ExecuteRun(o);
  ASSERT_TRUE(r.summary.end_stops);
  EXPECT_GT(r.summary.end_stops->impacts[0] + r.summary.end_stops->impacts[1], 0u);
  EXPECT_GT(std::max(r.summary.end_stops->peak_force[0], r.summary.end_stops->peak_force[1]), 0.0);
}

// The restrain law was checked for a campaign up to 21 m/s (the demo's design, like
// data/designs/tuned.json): a faster scenario is refused.
TEST_F(StopSequence, AScenarioFasterThanTheRestrainCheckIsRefused) {
  Json s = ReadJsonFile(cases_.front().scenario);
  s["airspeed_mps"] = 30.0;
  const std::string path = dir_ + "/too_fast.json";
  vsds::testing::WriteTextFile(path, s.dump());
  Case fast{"too_fast", path};
  try {
    ExecuteRun(Options(fast, "too_fast", 0.05));
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("airspeed_mps"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("restrain"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vsds::bundle
