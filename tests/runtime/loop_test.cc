// The runtime loop with test doubles (toy rig, difference estimator, inverse-gain controller):
// wiring checked against a closed form, fault injection, ramped stop, no allocation per period.
#include "runtime/loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "doubles.h"
#include "log_parse.h"
#include "testing/alloc_counter.h"
#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

using testing::FaultInjectingRig;
using testing::ToyRig;

constexpr double kRate = 10000;

struct Harness {
  ToyRig toy{ToyRig::Params()};
  std::unique_ptr<FaultInjectingRig> faulty;
  testing::DifferenceEstimator estimator{kRate};
  testing::InverseGainController c0{ToyRig::Params().drive_gain[0]};
  testing::InverseGainController c1{ToyRig::Params().drive_gain[1]};
  SafetyOptions safety_options;
  std::unique_ptr<SafetySupervisor> safety;
  LoopOptions loop_options;
  LogWriter log;
  std::string log_path;
  std::atomic<bool> stop{false};

  Harness() {
    safety_options.rate_hz = kRate;
    safety_options.expected_config_hash = "cfg";
    safety_options.ramp_up_s = 0;
    safety_options.ramp_down_s = 0.02;
    safety_options.dof[0].position_min = -0.05;
    safety_options.dof[0].position_max = 0.05;
    safety_options.dof[1].position_min = -0.5;
    safety_options.dof[1].position_max = 0.5;
    loop_options.rate_hz = kRate;
    loop_options.duration_s = 0.5;
    loop_options.post_fault_s = 0.002;
  }
  void Inject(FaultInjectingRig::Fault f, uint64_t from, uint64_t count = ~0ull) {
    faulty.reset(new FaultInjectingRig(&toy, f, from, count));
  }
  LoopComponents Components() {
    safety.reset(new SafetySupervisor(safety_options));
    LoopComponents c;
    c.rig = faulty ? static_cast<RigBackend*>(faulty.get()) : &toy;
    c.estimator = &estimator;
    c.controllers[0] = &c0;
    c.controllers[1] = &c1;
    c.laws[0] = VirtualLaw::FromCoefficients({50}, 14, "plunge");
    c.laws[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
    c.restrain[0] = VirtualLaw::FromCoefficients({200}, 20, "restrain plunge");
    c.restrain[1] = VirtualLaw::FromCoefficients({1.2}, 0.05, "restrain pitch");
    c.safety = safety.get();
    c.stop_request = &stop;
    return c;
  }
  LoopResult Run(const std::string& hash = "cfg") {
    LoopComponents c = Components();
    log_path = vsds::testing::MakeTempDir("loop") + "/run.csv";
    log.Open(log_path, {{"config_hash", hash}});
    c.log = &log;
    LoopResult r = RunLoop(loop_options, c, hash);
    const LogWriterSummary s = log.Close({{"safe_stop", FaultReasonName(r.fault)}});
    EXPECT_TRUE(s.closed_cleanly) << s.error;
    EXPECT_EQ(s.records_dropped, 0u);
    EXPECT_EQ(s.records_written, r.periods);
    return r;
  }
};

// Damped oscillator m q'' + c q' + k q = 0 from q(0) = q0, q'(0) = 0 (underdamped).
double DampedOscillator(double m, double c, double k, double q0, double t) {
  const double wn = std::sqrt(k / m), zeta = c / (2 * std::sqrt(k * m));
  const double wd = wn * std::sqrt(1 - zeta * zeta);
  return q0 * std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
}

TEST(RuntimeLoop, ToyAirfoilRidesTheVirtualSpringAsTheClosedFormSays) {
  Harness h;
  h.loop_options.duration_s = 1.0;
  h.loop_options.full_trace_samples = 10001;  // opt-in: this test checks every sample
  const LoopResult r = h.Run();
  ASSERT_TRUE(r.started) << r.start_error;
  EXPECT_EQ(r.final_state, SafetyState::kSafe);
  EXPECT_EQ(r.fault, FaultReason::kNone);
  EXPECT_GE(r.stop.request_s, 1.0 - 1e-9);
  EXPECT_EQ(r.stop.cause, StopCause::kDuration);
  EXPECT_STREQ(StopPathName(r.stop), "restrain");
  // No wind on the bench: RESTRAINED for one period, then the release.
  EXPECT_NEAR(r.stop.restrained_s - r.stop.request_s, 0.02, 2.0 / kRate);
  EXPECT_NEAR(r.stop.released_s - r.stop.wind_off_s, 0.02, 2.0 / kRate);
  EXPECT_LT(r.stop.brake_s, 0);
  ASSERT_EQ(r.trace.size(), 10000u);
  EXPECT_EQ(r.figures.samples(), 10000u);
  // The loop's only departures from the ideal spring are the one-sample actuation delay, the
  // encoder quantization and the estimator's 2 ms velocity filter: 2 % of the initial amplitude
  // covers them.
  constexpr double kTrackingTol = 0.02;
  const ToyRig::Params p;
  double worst = 0;
  for (size_t i = 0; i < r.trace.size(); i += 10) {
    const double t = r.trace.t_s[i];
    const double exact = DampedOscillator(p.mass[1], 0.042, 0.3, p.q0[1], t);
    worst = std::max(worst, std::abs(r.trace.q[1][i] - exact));
  }
  EXPECT_LT(worst, kTrackingTol * p.q0[1]);
  const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
  ASSERT_TRUE(log.readable) << log.problem;
  EXPECT_EQ(log.rows.size(), r.periods);
  EXPECT_EQ(log.meta.at("config_hash"), "cfg");
  EXPECT_EQ(log.meta.at("safe_stop"), "none");
  // The stop blends into the restrain law (weights summing to 1), then releases it.
  EXPECT_EQ(log.At(log.rows.size() - 1, "law_scale"), 0.0);
  EXPECT_EQ(log.At(log.rows.size() - 1, "restrain_scale"), 0.0);
  for (size_t i = 0; i < log.rows.size(); ++i) {
    const int state = int(log.At(i, "state"));
    if (state == int(SafetyState::kRunning) || state == int(SafetyState::kStopping)) {
      ASSERT_NEAR(log.At(i, "law_scale") + log.At(i, "restrain_scale"), 1.0, 1e-12) << i;
    }
  }
  EXPECT_NEAR(double(r.periods), (1.0 + 0.02 + 0.02) * kRate, 4);
}

// Index of the first log row in FAULT, checking it and every later row commands zero volts.
size_t CheckFaultRowsZero(const testing::ParsedRunLog& log) {
  size_t first = log.rows.size();
  for (size_t i = 0; i < log.rows.size(); ++i) {
    if (log.At(i, "state") == double(SafetyState::kFault)) {
      first = i;
      break;
    }
  }
  for (size_t i = first; i < log.rows.size(); ++i) {
    EXPECT_EQ(log.At(i, "u_plunge_v"), 0.0) << "row " << i;
    EXPECT_EQ(log.At(i, "u_pitch_v"), 0.0) << "row " << i;
  }
  return first;
}

struct FaultCase {
  FaultInjectingRig::Fault fault;
  FaultReason expected;
  uint64_t from;
  uint64_t expected_fault_period;
};

TEST(RuntimeLoop, InjectedFaultsEndInFaultWithTheRightReasonAndZeroCommand) {
  const FaultCase cases[] = {
      {FaultInjectingRig::Fault::kNanForce, FaultReason::kNonFiniteSensor, 300, 300},
      // Sensor freeze: no new sample; stale_sensor_periods = 20 -> the 21st stale period faults.
      {FaultInjectingRig::Fault::kFreeze, FaultReason::kStaleSensor, 300, 320},
      {FaultInjectingRig::Fault::kReadError, FaultReason::kBackendIo, 300, 300},
  };
  // The sub-count estimate changes what the observer is fed, never a safety path.
  for (EncoderInterpolation interpolation : kAllEncoderInterpolations)
    for (const FaultCase& fc : cases) {
      SCOPED_TRACE(ToString(interpolation));
      Harness h;
      h.loop_options.encoder_interpolation = interpolation;
      h.Inject(fc.fault, fc.from);
      const LoopResult r = h.Run();
      ASSERT_TRUE(r.started);
      EXPECT_EQ(r.final_state, SafetyState::kFault);
      EXPECT_EQ(r.fault, fc.expected) << FaultReasonName(r.fault);
      EXPECT_NEAR(r.fault_time_s, double(fc.expected_fault_period) / kRate, 1e-9);
      // The rig got zero volts and the brake in the fault period itself.
      EXPECT_EQ(h.faulty->last_.u_v[0], 0.0);
      EXPECT_TRUE(h.faulty->last_.brake);
      EXPECT_STREQ(StopPathName(r.stop), "zero_and_brake");
      const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
      ASSERT_TRUE(log.readable) << log.problem;
      ASSERT_EQ(log.rows.size(), r.periods);
      const size_t first = CheckFaultRowsZero(log);
      EXPECT_EQ(first, fc.expected_fault_period);
      EXPECT_EQ(log.At(first, "fault"), double(fc.expected));
      EXPECT_NE(log.At(first - 1, "u_pitch_v"), 0.0);  // it was driving up to the fault
    }
}

// A position-envelope fault leaves the sensors trustworthy: the loop restrains, never brakes.
TEST(RuntimeLoop, PositionEnvelopeFaultRestrainsInsteadOfReleasing) {
  Harness h;
  h.Inject(FaultInjectingRig::Fault::kPositionOffset, 300, 1);  // one glitch
  const LoopResult r = h.Run();
  ASSERT_TRUE(r.started);
  EXPECT_EQ(r.final_state, SafetyState::kSafe);
  EXPECT_EQ(r.fault, FaultReason::kPositionEnvelope);
  EXPECT_NEAR(r.fault_time_s, 300 / kRate, 1e-9);
  EXPECT_EQ(r.stop.cause, StopCause::kFault);
  EXPECT_STREQ(StopPathName(r.stop), "restrain");
  EXPECT_LT(r.stop.brake_s, 0);
  const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
  ASSERT_TRUE(log.readable) << log.problem;
  EXPECT_EQ(log.At(300, "state"), double(SafetyState::kStopping));
  EXPECT_NE(log.At(302, "u_pitch_v"), 0.0);  // still acting (301 is the slew through zero)
  for (size_t i = 0; i < log.rows.size(); ++i) ASSERT_EQ(log.At(i, "brake"), 0.0) << i;
}

TEST(RuntimeLoop, NanFromTheControllerFaultsInTheSamePeriod) {
  Harness h;
  h.c1.nan_after_ = 200;
  const LoopResult r = h.Run();
  EXPECT_EQ(r.fault, FaultReason::kNonFiniteCommand);
  EXPECT_NEAR(r.fault_time_s, 200 / kRate, 1e-9);
  const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
  ASSERT_TRUE(log.readable);
  EXPECT_EQ(CheckFaultRowsZero(log), 200u);
  EXPECT_TRUE(std::isnan(log.At(200, "u_raw_pitch_v")));  // the cause stays visible in the log
}

TEST(RuntimeLoop, WrongConfigHashNeverTouchesTheRig) {
  Harness h;
  const LoopResult r = h.Run("tampered");
  EXPECT_FALSE(r.started);
  EXPECT_EQ(r.fault, FaultReason::kConfigHashMismatch);
  EXPECT_NE(r.start_error.find("does not match"), std::string::npos);
  EXPECT_EQ(h.toy.writes(), 0u);  // arming is refused before the rig is started
  const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
  ASSERT_TRUE(log.readable);
  EXPECT_EQ(log.rows.size(), 0u);
  EXPECT_EQ(log.meta.at("safe_stop"), "config_hash_mismatch");
}

TEST(RuntimeLoop, LateCycleBurstExhaustsTheOverrunBudget) {
  Harness h;
  h.loop_options.realtime = true;
  h.loop_options.rate_hz = 1000;  // 1 ms periods: robust on a shared machine without RT kernel
  h.loop_options.duration_s = 0.3;
  h.loop_options.realtime_options.lock_memory = false;
  h.loop_options.realtime_options.fifo_priority = 0;
  h.safety_options.rate_hz = 1000;
  h.safety_options.overrun_consecutive_max = 5;
  h.safety_options.overrun_total_max = 1000000;
  h.Inject(FaultInjectingRig::Fault::kBurstDelay, 100, 8);  // 8 periods of 3 ms work
  const LoopResult r = h.Run();
  ASSERT_TRUE(r.started);
  EXPECT_EQ(r.fault, FaultReason::kOverrunConsecutive);
  EXPECT_GE(r.timing.overruns, 5u);
  EXPECT_GE(r.timing.longest_overrun_run, 5u);
  EXPECT_GE(r.timing.worst_overrun_ns, 1.5e6);
  EXPECT_GE(r.timing.wake_latency_ns.count(), 100u);
  // Overruns leave the sensors trustworthy: restrained, not released.
  EXPECT_EQ(r.final_state, SafetyState::kSafe);
  EXPECT_STREQ(StopPathName(r.stop), "restrain");
  const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
  ASSERT_TRUE(log.readable);
  size_t first = log.rows.size();
  for (size_t i = 0; i < log.rows.size() && first == log.rows.size(); ++i) {
    if (log.At(i, "fault") == double(FaultReason::kOverrunConsecutive)) first = i;
  }
  // The overrun of period k is known only after its write: the next period starts the stop.
  EXPECT_LE(first, 100u + 5u);
  EXPECT_GE(first, 100u + 1u);
  EXPECT_EQ(log.At(first, "state"), double(SafetyState::kStopping));
}

TEST(RuntimeLoop, StopRequestRampsDownToSafe) {
  Harness h;
  h.loop_options.duration_s = 5;
  LoopComponents c = h.Components();
  RuntimeLoop loop(h.loop_options, c);
  std::string e;
  ASSERT_TRUE(loop.Prepare("cfg", &e)) << e;
  for (int k = 0; k < 1000; ++k) loop.Step(0);
  h.stop = true;  // what the SIGINT/SIGTERM handler does
  int k = 0;
  while (!loop.Finished() && k < 10000) {
    loop.Step(0);
    ++k;
  }
  EXPECT_TRUE(loop.Finished());
  EXPECT_EQ(loop.safety().stop().cause, StopCause::kSignal);
  EXPECT_EQ(loop.safety().state(), SafetyState::kSafe);
  EXPECT_NEAR(k, 2 * 0.02 * kRate, 3);  // the blend into the restrain law, then its release
}

TEST(RuntimeLoop, LockStepNeverDropsLogRecordsEvenWithASlowWriter) {
  Harness h;
  h.loop_options.duration_s = 0.2;
  LoopComponents c = h.Components();
  LogWriterOptions lw;
  lw.ring_capacity = 16;
  lw.idle_sleep_us = 5000;  // the writer wakes every 5 ms: 50 periods of lock-step would overflow
  LogWriter log(lw);
  const std::string path = vsds::testing::MakeTempDir("loop_slow_log") + "/run.csv";
  log.Open(path, {});
  c.log = &log;
  const LoopResult r = RunLoop(h.loop_options, c, "cfg");
  const LogWriterSummary s = log.Close({});
  EXPECT_EQ(s.records_dropped, 0u);
  EXPECT_EQ(s.records_written, r.periods);
  EXPECT_EQ(testing::ParseRunLog(path).rows.size(), r.periods);
}

// The velocity gain correction's cutoff: 0 (off) up to a quarter of the loop rate.
TEST(RuntimeLoop, VelocityGainCorrectionCutoffIsChecked) {
  LoopOptions o;
  std::string e;
  for (double hz : {0.0, 20.0, o.rate_hz / 4}) {
    o.velocity_gain_correction_hz = hz;
    EXPECT_TRUE(o.IsValid(&e)) << hz << ": " << e;
  }
  for (double hz : {-1.0, o.rate_hz / 4 * 1.01, std::nan("")}) {
    o.velocity_gain_correction_hz = hz;
    EXPECT_FALSE(o.IsValid(&e)) << hz;
    EXPECT_NE(e.find("velocity_gain_correction_hz"), std::string::npos) << e;
  }
}

TEST(RuntimeLoop, StepAllocatesNothing) {
  for (EncoderInterpolation interpolation : kAllEncoderInterpolations) {
    SCOPED_TRACE(ToString(interpolation));
    Harness h;
    h.loop_options.encoder_interpolation = interpolation;
    // With the velocity gain correction on (common/velocity_gain_correction.h): its filter is
    // fixed-size state too.
    h.loop_options.velocity_gain_correction_hz = 20;
    h.loop_options.duration_s = 2;
    LoopComponents c = h.Components();
    LogWriter log;
    log.Open(vsds::testing::MakeTempDir("loop_alloc") + "/run.csv", {});
    c.log = &log;
    RuntimeLoop loop(h.loop_options, c);
    std::string e;
    ASSERT_TRUE(loop.Prepare("cfg", &e)) << e;
    loop.Step(0);  // first period outside the count (nothing lazy should happen, but be fair)
    uint64_t allocations = 0;
    {
      vsds::testing::AllocationCounter counter;
      for (int k = 0; k < 5000; ++k) loop.Step(0);
      allocations = counter.count();
    }
    EXPECT_EQ(allocations, 0u);
    log.Close({});
  }
}

// The observer gets the count's value without interpolation, and with "cell" a sub-count position
// inside the cell of the rig's own convention (the toy rig floors: [n, n + 1) counts).
// The difference estimator's q_hat is exactly what it was fed.
TEST(RuntimeLoop, CellInterpolationFeedsTheObserverInsideTheRigsOwnCells) {
  for (EncoderInterpolation interpolation : kAllEncoderInterpolations) {
    SCOPED_TRACE(ToString(interpolation));
    Harness h;
    h.loop_options.encoder_interpolation = interpolation;
    h.loop_options.duration_s = 0.3;
    const LoopResult r = h.Run();
    ASSERT_TRUE(r.started) << r.start_error;
    const testing::ParsedRunLog log = testing::ParseRunLog(h.log_path);
    ASSERT_TRUE(log.readable) << log.problem;
    const double res = ToyRig::Params().rad_per_count;
    size_t inside = 0;
    for (size_t i = 0; i < log.rows.size(); ++i) {
      const double counts = log.At(i, "alpha_hat_rad") / res - log.At(i, "enc_pitch");
      if (interpolation == EncoderInterpolation::kNone) {
        ASSERT_NEAR(counts, 0.0, 1e-9) << i;
      } else {
        ASSERT_GE(counts, -1e-9) << i;
        ASSERT_LE(counts, 1.0 + 1e-9) << i;
        if (counts > 0.05 && counts < 0.95) ++inside;
      }
    }
    // The pitch swings through ~4000 counts: most periods sit between the cell's centre and edges.
    if (interpolation == EncoderInterpolation::kCell) {
      EXPECT_GT(inside, log.rows.size() / 2);
    }
  }
}

// Issue 19: a 24 h run holds a bounded footprint. Prepared for the documented maximum duration,
// the loop keeps no full trace and a tail of 30 s + 2 samples for the summary's figures, and the
// tail wrapping around (past 300002 RUNNING periods) allocates nothing.
TEST(RuntimeLoop, ADayLongRunKeepsABoundedTailAndAllocatesNothingWhenItWraps) {
  Harness h;
  h.loop_options.duration_s = 86400;
  LoopComponents c = h.Components();
  RuntimeLoop loop(h.loop_options, c);  // no log: the loop's own memory only
  std::string e;
  ASSERT_TRUE(loop.Prepare("cfg", &e)) << e;
  EXPECT_EQ(loop.result().trace.t_s.capacity(), 0u);
  const size_t tail = loop.result().figures.tail_capacity();
  EXPECT_EQ(tail, size_t(30 * kRate) + 2);
  for (size_t k = 0; k < tail - 10; ++k) loop.Step(0);
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 100; ++k) loop.Step(0);  // across the wrap
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(loop.result().figures.tail_capacity(), tail);
  EXPECT_EQ(loop.result().figures.samples(), tail + 90);
  EXPECT_EQ(loop.result().figures.tail_size(), tail);
  // The full trace stays opt-in and capped.
  h.loop_options.full_trace_samples = kMaxFullTraceSamples + 1;
  RuntimeLoop refused(h.loop_options, h.Components());
  EXPECT_FALSE(refused.Prepare("cfg", &e));
  EXPECT_NE(e.find("full in-memory trace"), std::string::npos) << e;
}

// A live change is taken in the period after it is published, ramps in linearly over its length
// (exactly the target at the end), is recorded with its loop time and shows in the log's column.
// The harness's loop with a live-change slot and a log, prepared.
struct LiveLoop {
  Harness h;
  ParamSlot slot;
  LogWriter log;
  std::string path;
  LoopComponents c;
  std::unique_ptr<RuntimeLoop> loop;
  LiveLoop(double duration_s, const std::string& tag,
           const std::vector<ScheduledChange>* schedule = nullptr) {
    h.loop_options.duration_s = duration_s;
    c = h.Components();
    c.live_changes = &slot;
    c.scheduled_changes = schedule;
    path = vsds::testing::MakeTempDir(tag) + "/run.csv";
    log.Open(path, {});
    c.log = &log;
    loop = std::make_unique<RuntimeLoop>(h.loop_options, c);
    std::string e;
    EXPECT_TRUE(loop->Prepare("cfg", &e)) << e;
  }
};

TEST(RuntimeLoop, LiveChangeRampsInAndIsRecorded) {
  LiveLoop live(0.3, "loop_live");
  RuntimeLoop& loop = *live.loop;
  ParamSlot& slot = live.slot;
  const LoopComponents& c = live.c;
  LogWriter& log = live.log;
  const std::string& path = live.path;
  for (int k = 0; k < 1000; ++k) loop.Step(0);
  LawChange change;
  change.id = 1;
  change.target[0] = VirtualLaw::FromCoefficients({50}, 28, "plunge");
  change.target[1] = c.laws[1];
  change.ramp_s = 0.01;  // 100 periods
  ASSERT_TRUE(slot.TryPublish(change));
  for (int k = 1; k <= 100; ++k) {
    loop.Step(0);
    EXPECT_NEAR(loop.law(0).damping, 14 + 14 * k / 100.0, 1e-12) << k;
    EXPECT_EQ(loop.law(1), c.laws[1]);
  }
  EXPECT_EQ(loop.law(0), change.target[0]);  // exactly, from the ramp's last period on
  EXPECT_FALSE(slot.Pending());
  while (!loop.Finished()) loop.Step(0);
  const LoopResult& r = loop.result();
  ASSERT_EQ(r.live_changes.size(), 1u);
  EXPECT_EQ(r.live_changes[0].id, 1u);
  EXPECT_NEAR(r.live_changes[0].t_s, 1000 / kRate, 1e-12);
  EXPECT_EQ(r.live_changes[0].from[0], c.laws[0]);
  EXPECT_EQ(r.live_changes[0].to[0], change.target[0]);
  log.Close({});
  const testing::ParsedRunLog parsed = testing::ParseRunLog(path);
  ASSERT_TRUE(parsed.readable) << parsed.problem;
  EXPECT_EQ(parsed.At(999, "live_change"), 0.0);
  EXPECT_EQ(parsed.At(1000, "live_change"), 1.0);
  EXPECT_EQ(parsed.At(parsed.rows.size() - 1, "live_change"), 1.0);
}

TEST(RuntimeLoop, OperatorStopAndWindOffEndTheRun) {
  Harness h;
  h.loop_options.duration_s = 5;
  std::atomic<bool> stop{false}, wind_off{false};
  LoopComponents c = h.Components();
  c.operator_stop = &stop;
  c.operator_wind_off = &wind_off;
  RuntimeLoop loop(h.loop_options, c);
  std::string e;
  ASSERT_TRUE(loop.Prepare("cfg", &e)) << e;
  for (int k = 0; k < 500; ++k) loop.Step(0);
  stop = true;
  for (int k = 0; k < 10000 && !loop.Finished(); ++k) loop.Step(0);
  EXPECT_TRUE(loop.Finished());
  EXPECT_EQ(loop.safety().stop().cause, StopCause::kOperator);
  EXPECT_NEAR(loop.safety().stop().request_s, 500 / kRate, 1e-12);
  EXPECT_EQ(loop.safety().state(), SafetyState::kSafe);
}

TEST(RuntimeLoop, StepAllocatesNothingWhileTakingAndRampingALiveChange) {
  LiveLoop live(2, "loop_live_alloc");
  RuntimeLoop& loop = *live.loop;
  loop.Step(0);
  LawChange change;
  change.id = 1;
  change.target[0] = VirtualLaw::FromCoefficients({60, 0, 300}, 20, "plunge");
  change.target[1] = VirtualLaw::FromCoefficients({0.35}, 0.05, "pitch");
  change.ramp_s = 0.05;
  ASSERT_TRUE(live.slot.TryPublish(change));  // pending when the counted periods begin
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 2000; ++k) loop.Step(0);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(loop.result().live_changes.size(), 1u);
  EXPECT_EQ(loop.law(0), change.target[0]);
  live.log.Close({});
}

// A replay: scheduled changes are taken exactly at their periods, in order.
TEST(RuntimeLoop, ScheduledChangesAreTakenAtTheirPeriods) {
  std::vector<ScheduledChange> schedule(2);
  schedule[0].period = 500;
  schedule[0].change.id = 1;
  schedule[0].change.target[0] = VirtualLaw::FromCoefficients({50}, 20, "plunge");
  schedule[0].change.target[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
  schedule[1] = schedule[0];
  schedule[1].period = 900;
  schedule[1].change.id = 2;
  schedule[1].change.target[0].damping = 10;
  LiveLoop live(0.2, "loop_scheduled", &schedule);
  RuntimeLoop& loop = *live.loop;
  for (int k = 0; k < 500; ++k) loop.Step(0);
  EXPECT_EQ(loop.law(0).damping, 14.0);
  loop.Step(0);  // period 500, ramp_s 0: in effect at once
  EXPECT_EQ(loop.law(0).damping, 20.0);
  while (!loop.Finished()) loop.Step(0);
  EXPECT_EQ(loop.law(0).damping, 10.0);
  ASSERT_EQ(loop.result().live_changes.size(), 2u);
  EXPECT_DOUBLE_EQ(loop.result().live_changes[0].t_s, 500 / kRate);
  EXPECT_DOUBLE_EQ(loop.result().live_changes[1].t_s, 900 / kRate);
  EXPECT_EQ(loop.result().live_changes[1].from[0].damping, 20.0);
  live.log.Close({});
}

}  // namespace
}  // namespace vsds::runtime
