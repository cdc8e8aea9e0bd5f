#include "analysis/lco.h"

#include <gtest/gtest.h>

#include <cmath>

#include "analysis/flutter.h"
#include "sim/rig.h"
#include "testing/test_paths.h"

namespace vsds::analysis {
namespace {

std::string CasePath(int n) {
  return testing::SourceDir() + "/data/scenarios/case" + std::to_string(n) + ".json";
}

TEST(MeasureLco, SinusoidGivesItsAmplitudeAndFrequency) {
  std::vector<double> t, h, a;
  for (int k = 0; k <= 40000; ++k) {
    const double tk = k * 1e-3;
    t.push_back(tk);
    h.push_back(0.01 * std::sin(2 * M_PI * 2.3 * tk + 0.4));
    a.push_back(0.002 + 0.08 * std::sin(2 * M_PI * 2.3 * tk));
  }
  const LcoMetrics m = MeasureLco(t, h, a);
  EXPECT_TRUE(m.lco);
  // Sampling at 1 kHz misses the peak by at most 1 - cos(π·2.3/1000) ≈ 3e-5 relative.
  EXPECT_NEAR(m.h_amplitude_m, 0.01, 1e-6);
  EXPECT_NEAR(m.alpha_amplitude_rad, 0.08, 1e-5);
  EXPECT_NEAR(m.frequency_hz, 2.3, 1e-4);
  EXPECT_EQ(m.cycles, 22);
}

TEST(MeasureLco, DecayingOrTinyMotionIsNoLimitCycle) {
  std::vector<double> t, h, a, tiny;
  for (int k = 0; k <= 40000; ++k) {
    const double tk = k * 1e-3;
    t.push_back(tk);
    h.push_back(0.0);
    a.push_back(0.05 * std::exp(-0.1 * tk) * std::sin(2 * M_PI * 2 * tk));
    tiny.push_back(1e-4 * std::sin(2 * M_PI * 2 * tk));
  }
  EXPECT_FALSE(MeasureLco(t, h, a).lco);
  EXPECT_FALSE(MeasureLco(t, h, tiny).lco);
}

TEST(IdealSprings, BothScenariosFlutterIntoALimitCycle) {
  // Calibration target (b): on ideal springs flutter starts from α0 = 0.01 rad and is held by the
  // hardening springs. Expected values (README): case1 α ≈ 0.088 rad at 2.10 Hz, case2 α ≈ 0.082
  // rad at 2.72 Hz; checked here to 5 % so a model change that moves them is noticed.
  struct Expect {
    int c;
    double alpha_rad, h_m, f_hz;
  };
  for (const Expect& e : {Expect{1, 0.08757, 0.0108, 2.10}, Expect{2, 0.08181, 0.0085, 2.719}}) {
    const sim::Scenario s = sim::LoadScenario(CasePath(e.c));
    const sim::Trajectory tr = sim::SimulateIdealSprings(s, 40.0, 1000.0);
    const LcoMetrics m = MeasureLco(tr.t, tr.h, tr.alpha);
    EXPECT_TRUE(m.lco) << m.BriefReport();
    EXPECT_NEAR(m.alpha_amplitude_rad, e.alpha_rad, 0.05 * e.alpha_rad) << m.BriefReport();
    EXPECT_NEAR(m.h_amplitude_m, e.h_m, 0.05 * e.h_m) << m.BriefReport();
    EXPECT_NEAR(m.frequency_hz, e.f_hz, 0.05 * e.f_hz) << m.BriefReport();
    // The motion grew from the initial 0.01 rad: it is flutter, not the initial condition.
    EXPECT_GT(m.alpha_amplitude_rad, 5 * s.initial.alpha_rad);
  }
}

TEST(IdealSprings, BelowTheBoundaryTheMotionDecays) {
  sim::Scenario s = sim::LoadScenario(CasePath(1));
  s.airspeed_mps = 0.9 * FindFlutterBoundary(s, FlutterOptions{}).flutter_speed_mps;
  const sim::Trajectory tr = sim::SimulateIdealSprings(s, 40.0, 1000.0);
  const LcoMetrics m = MeasureLco(tr.t, tr.h, tr.alpha);
  EXPECT_FALSE(m.lco);
  EXPECT_LT(m.alpha_amplitude_rad, 0.1 * s.initial.alpha_rad);
}

// Calibration target (c): without compensation of the rig's inertia and friction the force the
// airfoil feels differs from the virtual law by much more than a VSDS may (the source's UIE-LQG
// tracking deviations were "barely visible", a few %), and flutter no longer starts. Measured
// (reports/bench/rig_calibration.inertia.md, tests/bench/rig_calibration.py): well above 100 % in
// plunge (the carriage outweighs the airfoil) and about 10 % in pitch (rig inertia plus bearing
// friction); the bounds leave margin below those.
constexpr double kMinUncompensatedErrorPercent[2] = {50.0, 5.0};

TEST(UncompensatedRig, ForceFeltDiffersAndFlutterIsSuppressed) {
  const sim::RigParameters rig = sim::DefaultRigParameters();
  for (int c : {1, 2}) {
    const sim::Scenario s = sim::LoadScenario(CasePath(c));
    // Along the ideal-spring LCO: the extra force m_r q̈ + F_f(q̇) an uncompensated rig adds.
    const sim::Trajectory ideal = sim::SimulateIdealSprings(s, 40.0, 1000.0);
    double e2[2] = {0, 0}, f2[2] = {0, 0};
    for (size_t k = ideal.t.size() * 3 / 4; k < ideal.t.size(); ++k) {
      sim::AirfoilState x;
      x << ideal.h[k], ideal.alpha[k], ideal.h_dot[k], ideal.alpha_dot[k];
      const Eigen::Vector2d f = sim::VirtualForce(s, x);
      const Eigen::Vector2d qdd = sim::AirfoilDerivative(s.airfoil, s.airspeed_mps, x, f).tail<2>();
      const Eigen::Vector2d extra(
          rig.plunge.moving_inertia * qdd(0) + rig.plunge.friction.Force(x(2)),
          rig.pitch.moving_inertia * qdd(1) + rig.pitch.friction.Force(x(3)));
      for (int i = 0; i < 2; ++i) {
        e2[i] += extra(i) * extra(i);
        f2[i] += f(i) * f(i);
      }
    }
    for (int i = 0; i < 2; ++i) {
      EXPECT_GT(100.0 * std::sqrt(e2[i] / f2[i]), kMinUncompensatedErrorPercent[i])
          << "case " << c << " dof " << i;
    }
    const sim::Trajectory un = sim::SimulateUncompensatedRig(s, rig, 40.0, 1000.0);
    const LcoMetrics m = MeasureLco(un.t, un.h, un.alpha);
    EXPECT_FALSE(m.lco) << m.BriefReport();
    EXPECT_LT(m.alpha_amplitude_rad, s.initial.alpha_rad);
  }
}

}  // namespace
}  // namespace vsds::analysis
