#include "runtime/safety.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

#include "testing/test_paths.h"

namespace vsds::runtime {
namespace {

constexpr double kRate = 1000;

SafetyOptions Options() {
  SafetyOptions o;
  o.rate_hz = kRate;
  o.ramp_up_s = 0.1;
  o.ramp_down_s = 0.05;
  o.expected_config_hash = "hash-1";
  o.stale_sensor_periods = 3;
  o.max_sequence_gap = 2;
  o.overrun_consecutive_max = 3;
  o.overrun_total_max = 5;
  for (auto& d : o.dof) {
    d.voltage_max_v = 5;
    d.slew_v_per_s = 1000;  // 1 V per 1 ms period
    d.position_min = -0.1;
    d.position_max = 0.1;
    d.force_max = 50;
  }
  return o;
}

struct Fixture {
  SafetySupervisor s{Options()};
  SensorFrame f;
  double q[2] = {0, 0};
  uint64_t seq = 0;
  double t = 0;
  void Arm() {
    std::string e;
    ASSERT_TRUE(s.Arm("hash-1", &e)) << e;
    s.Start(0);
  }
  bool Period(ReadStatus st = ReadStatus::kNewSample) {
    if (st == ReadStatus::kNewSample) f.sequence = ++seq;
    t += 1 / kRate;
    return s.CheckSensors(st, f, q, t);
  }
  DriveCommand cmd;
  void Limit(double a, double b, double out[2]) {
    const double u[2] = {a, b};
    s.LimitCommand(u, &cmd, t);
    out[0] = cmd.u_v[0];
    out[1] = cmd.u_v[1];
  }
};

TEST(Safety, StartsSafeAndArmsOnlyWithTheExpectedHash) {
  SafetySupervisor s(Options());
  EXPECT_EQ(s.state(), SafetyState::kSafe);
  std::string e;
  EXPECT_FALSE(s.Arm("other", &e));
  EXPECT_NE(e.find("does not match"), std::string::npos);
  EXPECT_EQ(s.state(), SafetyState::kFault);
  EXPECT_EQ(s.fault(), FaultReason::kConfigHashMismatch);
  EXPECT_STREQ(FaultReasonName(s.fault()), "config_hash_mismatch");
  // Latched: arming again is refused until the explicit reset.
  EXPECT_FALSE(s.Arm("hash-1", &e));
  EXPECT_TRUE(s.ResetFault());
  EXPECT_TRUE(s.Arm("hash-1", &e)) << e;
  EXPECT_EQ(s.state(), SafetyState::kArmed);
  s.Start(0);
  EXPECT_EQ(s.state(), SafetyState::kRunning);
}

TEST(Safety, EmptyExpectedHashRefusesEverything) {
  SafetyOptions o = Options();
  o.expected_config_hash = "";
  SafetySupervisor s(o);
  std::string e;
  EXPECT_FALSE(s.Arm("", &e));
}

// The restrain law holds from the first period and blends into the virtual law; a stop blends back
// into it, holds it until the wind is off, then releases it. The weights sum to 1 throughout.
TEST(Safety, StartBlendsFromTheRestrainLawAndStopHoldsItUntilWindOff) {
  Fixture x;
  x.Arm();
  EXPECT_EQ(x.s.virtual_weight(), 0.0);
  EXPECT_EQ(x.s.restrain_weight(), 1.0);
  double u[2];
  double prev = -1;
  int periods_to_full = 0;
  while (x.s.virtual_weight() < 1 && periods_to_full < 1000) {
    ASSERT_TRUE(x.Period());
    x.Limit(0, 0, u);
    EXPECT_GE(x.s.virtual_weight(), prev);  // monotone
    EXPECT_DOUBLE_EQ(x.s.virtual_weight() + x.s.restrain_weight(), 1.0);
    prev = x.s.virtual_weight();
    ++periods_to_full;
  }
  EXPECT_NEAR(periods_to_full, 0.1 * kRate, 1);  // ramp_up_s
  x.s.RequestStop(x.t, StopCause::kSignal);
  EXPECT_EQ(x.s.state(), SafetyState::kStopping);
  EXPECT_EQ(x.s.stop().cause, StopCause::kSignal);
  int periods_to_restrained = 0;
  while (x.s.state() == SafetyState::kStopping && periods_to_restrained < 1000) {
    x.Period();
    x.s.UpdateWind(15.0, false, x.t);  // wind on: no effect yet
    x.Limit(1, 1, u);
    EXPECT_TRUE(x.cmd.tunnel_stop);  // the interlock is asked from the stop request on
    EXPECT_FALSE(x.cmd.brake);
    EXPECT_DOUBLE_EQ(x.s.virtual_weight() + x.s.restrain_weight(), 1.0);
    ++periods_to_restrained;
  }
  EXPECT_NEAR(periods_to_restrained, 0.05 * kRate, 1);
  EXPECT_EQ(x.s.state(), SafetyState::kRestrained);
  // Held as long as the wind may be on: no signal (NaN) or an airspeed above wind_off_mps.
  for (double airspeed : {std::nan(""), 14.8, 0.51}) {
    for (int k = 0; k < 100; ++k) {
      x.Period();
      x.s.UpdateWind(airspeed, false, x.t);
      x.Limit(1, 1, u);
    }
    EXPECT_EQ(x.s.state(), SafetyState::kRestrained) << airspeed;
    EXPECT_EQ(x.s.restrain_weight(), 1.0);
    EXPECT_NE(u[0], 0.0);  // still driving the restrain law
  }
  x.Period();
  x.s.UpdateWind(0.4, false, x.t);
  EXPECT_EQ(x.s.state(), SafetyState::kReleasing);
  int periods_to_safe = 0;
  while (x.s.state() == SafetyState::kReleasing && periods_to_safe < 1000) {
    x.Limit(1, 1, u);
    x.Period();
    ++periods_to_safe;
  }
  EXPECT_NEAR(periods_to_safe, 0.05 * kRate, 1);
  EXPECT_EQ(x.s.state(), SafetyState::kSafe);
  EXPECT_TRUE(x.s.stopped());
  EXPECT_EQ(x.s.restrain_weight(), 0.0);
  EXPECT_STREQ(StopPathName(x.s.stop()), "restrain");
}

TEST(Safety, TheOperatorCanConfirmWindOffWithoutAnAirspeedSignal) {
  Fixture x;
  x.Arm();
  double u[2];
  x.s.RequestStop(x.t, StopCause::kDuration);
  for (int k = 0; k < 60; ++k) {
    x.Period();
    x.Limit(0, 0, u);
  }
  ASSERT_EQ(x.s.state(), SafetyState::kRestrained);
  x.s.UpdateWind(std::nan(""), true, x.t);
  EXPECT_EQ(x.s.state(), SafetyState::kReleasing);
}

// Each fault code has one reaction; the README's safety table prints this mapping.
TEST(Safety, FaultClassesSayWhetherTheLoopCanAct) {
  EXPECT_EQ(ReactionTo(FaultReason::kConfigHashMismatch), FaultReaction::kRefuseToArm);
  for (FaultReason r : {FaultReason::kPositionEnvelope, FaultReason::kForceEnvelope,
                        FaultReason::kOverrunConsecutive, FaultReason::kOverrunTotal}) {
    EXPECT_TRUE(LoopCanAct(r)) << FaultReasonName(r);
  }
  for (FaultReason r :
       {FaultReason::kNonFiniteSensor, FaultReason::kNonFiniteEstimate,
        FaultReason::kNonFiniteCommand, FaultReason::kStaleSensor, FaultReason::kSequenceGap,
        FaultReason::kFrozenSensor, FaultReason::kBackendIo}) {
    EXPECT_EQ(ReactionTo(r), FaultReaction::kZeroAndBrake) << FaultReasonName(r);
  }
  for (int i = 1; i < kFaultReasonCount; ++i) {
    EXPECT_NE(ReactionTo(FaultReason(i)), FaultReaction::kNone) << i;
  }
}

// A restrain-class fault keeps the loop acting: it blends into the restrain law like a stop and
// latches its reason; a zero-and-brake fault during the hold still brakes in the same period.
TEST(Safety, EnvelopeFaultRestrainsAndALaterSensorLossBrakes) {
  Fixture x;
  x.Arm();
  double u[2];
  ASSERT_TRUE(x.Period());
  x.Limit(1, 1, u);
  x.q[1] = 0.2;             // outside the pitch envelope
  EXPECT_TRUE(x.Period());  // the loop can still act
  EXPECT_EQ(x.s.fault(), FaultReason::kPositionEnvelope);
  EXPECT_EQ(x.s.state(), SafetyState::kStopping);
  EXPECT_EQ(x.s.stop().cause, StopCause::kFault);
  x.Limit(1, 1, u);
  EXPECT_NE(u[0], 0.0);
  EXPECT_FALSE(x.cmd.brake);
  for (int k = 0; k < 4; ++k) x.Period(ReadStatus::kNoNewSample);  // 4 > 3 stale periods
  EXPECT_EQ(x.s.state(), SafetyState::kFault);
  EXPECT_EQ(x.s.fault(), FaultReason::kPositionEnvelope);  // the first reason stays
  x.Limit(1, 1, u);
  EXPECT_TRUE(x.cmd.brake);
  EXPECT_TRUE(x.cmd.tunnel_stop);
  EXPECT_EQ(u[0], 0.0);
  EXPECT_STREQ(StopPathName(x.s.stop()), "zero_and_brake");
}

TEST(Safety, SaturatesAndSlewLimits) {
  Fixture x;
  x.Arm();
  double u[2];
  x.Period();
  x.Limit(100, -100, u);
  EXPECT_DOUBLE_EQ(u[0], 1.0);  // slew: 1 V per period from 0
  EXPECT_DOUBLE_EQ(u[1], -1.0);
  for (int i = 0; i < 10; ++i) {
    x.Period();
    x.Limit(100, -100, u);
  }
  EXPECT_DOUBLE_EQ(u[0], 5.0);  // saturation
  EXPECT_DOUBLE_EQ(u[1], -5.0);
  x.Period();
  x.Limit(4.5, -4.8, u);
  EXPECT_DOUBLE_EQ(u[0], 4.5);
  EXPECT_DOUBLE_EQ(u[1], -4.8);
}

TEST(Safety, NanCommandIsNeverLimitedIntoANumber) {
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    Fixture x;
    x.Arm();
    double u[2];
    x.Period();
    x.Limit(0.5, 0.5, u);
    x.Period();
    x.Limit(bad, 0.2, u);
    EXPECT_EQ(x.s.state(), SafetyState::kFault);
    // +-Inf must not saturate into a plausible 5 V.
    EXPECT_EQ(x.s.fault(), FaultReason::kNonFiniteCommand);
    EXPECT_EQ(u[0], 0.0);  // zero command in the same period
    EXPECT_EQ(u[1], 0.0);
    EXPECT_TRUE(x.cmd.brake);  // and the brake
  }
}

TEST(Safety, StaleSensorFaultsAfterTheConfiguredPeriods) {
  Fixture x;
  x.Arm();
  ASSERT_TRUE(x.Period());
  EXPECT_TRUE(x.Period(ReadStatus::kNoNewSample));
  EXPECT_TRUE(x.Period(ReadStatus::kNoNewSample));
  EXPECT_TRUE(x.Period(ReadStatus::kNoNewSample));
  EXPECT_FALSE(x.Period(ReadStatus::kNoNewSample));  // 4th stale period > 3
  EXPECT_EQ(x.s.fault(), FaultReason::kStaleSensor);
  double u[2];
  x.Limit(1, 1, u);
  EXPECT_EQ(u[0], 0.0);
  EXPECT_TRUE(x.cmd.brake);
}

TEST(Safety, RepeatedSequenceCountsAsStale) {
  Fixture x;
  x.Arm();
  ASSERT_TRUE(x.Period());
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(x.s.CheckSensors(ReadStatus::kNewSample, x.f, x.q, 0));
  EXPECT_FALSE(x.s.CheckSensors(ReadStatus::kNewSample, x.f, x.q, 0));
  EXPECT_EQ(x.s.fault(), FaultReason::kStaleSensor);
}

TEST(Safety, SequenceGapBeyondTheLimitFaults) {
  Fixture x;
  x.Arm();
  ASSERT_TRUE(x.Period());
  x.seq += 1;  // one lost sample: gap 2, accepted
  ASSERT_TRUE(x.Period());
  x.seq += 2;  // gap 3 > 2
  EXPECT_FALSE(x.Period());
  EXPECT_EQ(x.s.fault(), FaultReason::kSequenceGap);
}

// Samples the backend received and superseded (a drained burst) are not lost: only the rest of
// the jump counts against the budget.
TEST(Safety, SupersededSamplesAreNotAGap) {
  Fixture x;
  x.Arm();
  ASSERT_TRUE(x.Period());
  x.seq += 11;  // jump 12: eleven of them received and superseded, none lost
  x.f.superseded = 11;
  ASSERT_TRUE(x.Period());
  x.seq += 11;  // jump 12, ten superseded: one lost, gap 2, accepted
  x.f.superseded = 10;
  ASSERT_TRUE(x.Period());
  x.seq += 11;  // jump 12, nine superseded: two lost, gap 3 > 2
  x.f.superseded = 9;
  EXPECT_FALSE(x.Period());
  EXPECT_EQ(x.s.fault(), FaultReason::kSequenceGap);
}

// Unless set, the gap budget is the stale budget: stale_sensor_periods lost samples in a row are
// tolerated, one more is a fault.
TEST(Safety, SequenceGapBudgetFollowsTheStaleBudget) {
  SafetyOptions o = Options();
  o.max_sequence_gap = 0;
  o.stale_sensor_periods = 7;
  ASSERT_EQ(SafetyOptions().max_sequence_gap, 0);  // the default follows the stale budget
  std::string e;
  ASSERT_TRUE(o.IsValid(&e)) << e;
  SafetySupervisor s(o);
  ASSERT_TRUE(s.Arm("hash-1", &e));
  s.Start(0);
  SensorFrame f;
  const double q[2] = {0, 0};
  f.sequence = 1;
  ASSERT_TRUE(s.CheckSensors(ReadStatus::kNewSample, f, q, 0));
  f.sequence += 7;  // 6 lost: jump 7 = the budget
  ASSERT_TRUE(s.CheckSensors(ReadStatus::kNewSample, f, q, 0.001));
  f.sequence += 8;  // 7 lost: jump 8
  EXPECT_FALSE(s.CheckSensors(ReadStatus::kNewSample, f, q, 0.002));
  EXPECT_EQ(s.fault(), FaultReason::kSequenceGap);
  o.max_sequence_gap = -1;
  EXPECT_FALSE(o.IsValid(&e));
}

TEST(Safety, NonFiniteSensorFaults) {
  Fixture x;
  x.Arm();
  x.f.torque_nm = std::nan("");
  EXPECT_FALSE(x.Period());
  EXPECT_EQ(x.s.fault(), FaultReason::kNonFiniteSensor);
}

TEST(Safety, PositionAndForceEnvelopes) {
  {
    Fixture x;
    x.Arm();
    x.q[1] = 0.1000001;
    EXPECT_TRUE(x.Period());  // restrain class: the loop still acts
    EXPECT_EQ(x.s.fault(), FaultReason::kPositionEnvelope);
    EXPECT_EQ(x.s.state(), SafetyState::kStopping);
  }
  {
    Fixture x;
    x.Arm();
    x.f.force_n = -50.5;
    EXPECT_TRUE(x.Period());
    EXPECT_EQ(x.s.fault(), FaultReason::kForceEnvelope);
    EXPECT_EQ(x.s.state(), SafetyState::kStopping);
  }
}

TEST(Safety, FrozenSensorDetectionWhenEnabled) {
  SafetyOptions o = Options();
  o.frozen_sensor_periods = 5;
  SafetySupervisor s(o);
  std::string e;
  ASSERT_TRUE(s.Arm("hash-1", &e));
  s.Start(0);
  SensorFrame f;
  f.force_n = 1.5;
  f.torque_nm = 0.25;
  double q[2] = {0, 0};
  bool ok = true;
  int periods = 0;
  for (uint64_t k = 1; ok && k < 100; ++k) {
    f.sequence = k;
    ok = s.CheckSensors(ReadStatus::kNewSample, f, q, 0);
    ++periods;
  }
  EXPECT_EQ(periods, 6);  // first sample + 5 identical repeats
  EXPECT_EQ(s.fault(), FaultReason::kFrozenSensor);
}

TEST(Safety, OverrunBudgets) {
  {
    Fixture x;
    x.Arm();
    x.s.ReportOverrun(true, 0);
    x.s.ReportOverrun(true, 0);
    x.s.ReportOverrun(false, 0);  // breaks the run
    x.s.ReportOverrun(true, 0);
    x.s.ReportOverrun(true, 0);
    EXPECT_EQ(x.s.state(), SafetyState::kRunning);
    x.s.ReportOverrun(true, 0);  // 3 consecutive
    EXPECT_EQ(x.s.fault(), FaultReason::kOverrunConsecutive);
    EXPECT_EQ(x.s.state(), SafetyState::kStopping);  // restrained, not released
  }
  {
    Fixture x;
    x.Arm();
    for (int i = 0; i < 4; ++i) {
      x.s.ReportOverrun(true, 0);
      x.s.ReportOverrun(false, 0);
    }
    EXPECT_EQ(x.s.state(), SafetyState::kRunning);
    x.s.ReportOverrun(true, 0);  // 5th in total
    EXPECT_EQ(x.s.fault(), FaultReason::kOverrunTotal);
  }
}

TEST(Safety, FirstFaultReasonIsLatched) {
  Fixture x;
  x.Arm();
  x.s.Fault(FaultReason::kStaleSensor, 1.0);
  x.s.Fault(FaultReason::kForceEnvelope, 2.0);
  EXPECT_EQ(x.s.fault(), FaultReason::kStaleSensor);
  EXPECT_EQ(x.s.fault_time_s(), 1.0);
}

// The README's fault-class table is the code's, row for row.
TEST(Safety, ReadmeFaultTableMatchesTheCode) {
  std::ifstream in(vsds::testing::SourceDir() + "/src/runtime/README.md");
  ASSERT_TRUE(in.good());
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  const std::regex row(R"(\n\| (\d+) \| `([a-z_]+)` \| ([a-z_]+) \|)");
  int rows = 0;
  for (auto it = std::sregex_iterator(s.begin(), s.end(), row); it != std::sregex_iterator();
       ++it) {
    const FaultReason r = FaultReason(std::stoi((*it)[1]));
    EXPECT_EQ((*it)[2].str(), FaultReasonName(r));
    EXPECT_EQ((*it)[3].str(), FaultReactionName(ReactionTo(r))) << FaultReasonName(r);
    ++rows;
  }
  EXPECT_EQ(rows, kFaultReasonCount - 1);
}

TEST(Safety, OptionsValidation) {
  std::string e;
  EXPECT_TRUE(Options().IsValid(&e)) << e;
  SafetyOptions o = Options();
  o.dof[1].position_min = 0.2;
  EXPECT_FALSE(o.IsValid(&e));
  EXPECT_NE(e.find("pitch"), std::string::npos);
  o = Options();
  o.dof[0].voltage_max_v = std::nan("");
  EXPECT_FALSE(o.IsValid(&e));
}

}  // namespace
}  // namespace vsds::runtime
