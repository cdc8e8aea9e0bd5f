#include "sim/end_stops.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "sim/rig.h"
#include "sim_fixtures.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::sim {
namespace {

using fixtures::Case;

RigParameters Noiseless() { return fixtures::NoiselessRig(); }

// Linear flutter speed of the scenario's ideal-spring airfoil (bisection on the largest real part
// of the linearization's eigenvalues; 1e-4 m/s is far finer than the 1.1x / 1.3x factors used).
double FlutterSpeed(const Scenario& s) {
  auto growth = [&](double u) {
    return LinearizeAboutEquilibrium(s, u).A.eigenvalues().real().maxCoeff();
  };
  double lo = 1.0, hi = 60.0;
  EXPECT_LT(growth(lo), 0.0);
  EXPECT_GT(growth(hi), 0.0);
  while (hi - lo > 1e-4) {
    const double mid = 0.5 * (lo + hi);
    (growth(mid) > 0.0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(EndStops, DefaultRigHasStopsOutsideTheDefaultPositionEnvelope) {
  const RigParameters r = DefaultRigParameters();
  ASSERT_TRUE(r.plunge.end_stops.enabled);
  ASSERT_TRUE(r.pitch.end_stops.enabled);
  // data/designs/README.md: position envelope ±0.1 m, ±0.6 rad; the hard stops lie outside it.
  EXPECT_GT(r.plunge.end_stops.travel_max, 0.1);
  EXPECT_LT(r.plunge.end_stops.travel_min, -0.1);
  EXPECT_GT(r.pitch.end_stops.travel_max, 0.6);
  EXPECT_LT(r.pitch.end_stops.travel_min, -0.6);
}

TEST(EndStops, ClosedFormRoundTrips) {
  for (double e : {0.05, 0.3, 0.5, 0.9, 0.999}) {
    EXPECT_NEAR(ContactRestitution(ContactDampingRatio(e)), e, 1e-14) << e;
  }
  EXPECT_DOUBLE_EQ(ContactRestitution(0.0), 1.0);  // no damping: elastic
  // ζ = 1/√2 gives e = exp(−π) exactly.
  EXPECT_NEAR(ContactRestitution(1.0 / std::sqrt(2.0)), std::exp(-M_PI), 1e-15);
}

// A point mass hitting one stop of the model, integrated by RK4 with 20 000 steps per contact; the
// RK4 error is then ~1e-15, and what remains is locating contact entry and exit, where the
// Kelvin-Voigt force jumps by c·v: to within one step h that leaves a rebound-speed error of up to
// c v h / m = 2 ζ ω h · v per edge, so the tolerance is 2 · 2 ζ ω h (1.5e-4 .. 0.6e-4 here), and
// one step of the duration (5e-5 of t_c) for t_c. Checks restitution and duration against the
// closed forms.
TEST(EndStops, RestitutionAndDurationMatchTheClosedFormOfTheLinearSpringDashpot) {
  for (double e : {0.2, 0.5, 0.8}) {
    EndStopParameters p[2];
    p[0].enabled = true;
    p[0].travel_min = -0.1;
    p[0].travel_max = 0.1;
    p[0].stiffness = 2e5;
    p[0].restitution = e;
    const double m[2] = {1.76, 1.0};
    EndStops stops;
    stops.Configure(p, m);
    const double t_c = ContactDuration(p[0].stiffness, m[0], e);
    const double h = t_c / 20000.0;
    const double v_in = 1.3;
    // State [q, v] of the mass; start just before the stop.
    double q = 0.1 - 0.5 * h * v_in, v = v_in, t = 0.0, t_enter = -1.0;
    auto accel = [&](double qq, double vv) {
      Eigen::Vector4d x(qq, 0.0, vv, 0.0);
      return -stops.Force(x)(0) / m[0];
    };
    while (t < 3.0 * t_c) {
      const double k1q = v, k1v = accel(q, v);
      const double k2q = v + 0.5 * h * k1v, k2v = accel(q + 0.5 * h * k1q, v + 0.5 * h * k1v);
      const double k3q = v + 0.5 * h * k2v, k3v = accel(q + 0.5 * h * k2q, v + 0.5 * h * k2v);
      const double k4q = v + h * k3v, k4v = accel(q + h * k3q, v + h * k3v);
      q += h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q);
      v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
      t += h;
      stops.Observe(Eigen::Vector4d(q, 0.0, v, 0.0));
      if (t_enter < 0.0 && q > 0.1) t_enter = t;
      if (t_enter >= 0.0 && q <= 0.1) break;  // left the stop
    }
    const double zeta = ContactDampingRatio(e), omega = std::sqrt(p[0].stiffness / m[0]);
    EXPECT_NEAR(-v / v_in, e, 4.0 * zeta * omega * h) << "restitution e = " << e;
    EXPECT_NEAR((t - t_enter) / t_c, 1.0, 1e-4) << e;  // entry/exit located to one step of 5e-5
    EXPECT_EQ(stops.stats().impacts[0], 1u);
    EXPECT_EQ(stops.stats().impacts[1], 0u);
    EXPECT_GT(stops.stats().peak_force[0], p[0].stiffness * 0.1 * v_in / std::sqrt(2e5 / m[0]));
  }
}

// The same on the full simulated rig: zero airspeed, zero volts, the carriage thrown at the stop at
// 1 m/s. The rebound differs from the closed form by what the single-inertia model leaves out:
// friction during the contact (Coulomb 0.8 N + viscous 3 N·s/m·1 m/s over 9.5 ms: an impulse of
// 1.4 % of the momentum change), the α-dependence of the coupled mass matrix as the pitch swings,
// and contact entry/exit located to one 1e-4 s step (1 % of t_c). 4 % covers them; a wrong
// damping formula (say c = ζ √(k m)) would give e = 0.71, a missing apparent-inertia correction
// e = 0.47.
constexpr double kRigRestitutionTol = 0.04;

TEST(EndStops, RigReboundMatchesTheConfiguredRestitution) {
  const RigParameters rig = Noiseless();
  for (int dof = 0; dof < 2; ++dof) {
    Scenario s = Case(1);
    s.airspeed_mps = 0.0;
    const EndStopParameters& p = dof == 0 ? rig.plunge.end_stops : rig.pitch.end_stops;
    const double v_in = dof == 0 ? 1.0 : 10.0;
    s.initial = {0.0, 0.0, 0.0, 0.0};
    (dof == 0 ? s.initial.h_m : s.initial.alpha_rad) = p.travel_max - 0.02 * v_in;
    (dof == 0 ? s.initial.h_dot_m_s : s.initial.alpha_dot_rad_s) = v_in;
    SimulatedRig sim(rig, s, RigOptions{});
    double v_before = 0.0;
    bool was_in = false;
    double v_after = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double v = dof == 0 ? sim.truth().h_dot_m_s : sim.truth().alpha_dot_rad_s;
      sim.Step(0.0, 0.0);
      const bool in = sim.end_stop_stats().in_contact[dof];
      if (in && !was_in) v_before = v;
      if (!in && was_in) {
        v_after = dof == 0 ? sim.truth().h_dot_m_s : sim.truth().alpha_dot_rad_s;
        break;
      }
      was_in = in;
    }
    ASSERT_GT(v_before, 0.0) << dof;
    EXPECT_NEAR(-v_after / v_before, p.restitution, kRigRestitutionTol) << "dof " << dof;
    EXPECT_EQ(sim.end_stop_stats().impacts[dof], 1u);
    EXPECT_GT(sim.end_stop_stats().peak_force[dof], 0.0);
  }
}

// Released above flutter: the airfoil is on its ideal-spring limit cycle (the state after 20 s on
// perfect springs, as a VSDS would hold it) when the drives drop to zero volts, as in the issue's
// ramped stop at the end of the demo run. The rig's airfoil is then thrown into its stops, as on
// hardware; the simulated rig counts the impacts and stays within the travel plus the bumper's
// compression. Both scenarios at 1.1 and 1.3 times their linear flutter speed.
TEST(EndStops, ReleasedAirfoilAboveFlutterHitsTheStopsAndStaysWithinTravel) {
  const RigParameters rig = Noiseless();
  for (int n : {1, 2}) {
    for (double factor : {1.1, 1.3}) {
      Scenario s = Case(n);
      s.airspeed_mps = factor * FlutterSpeed(s);
      const Trajectory lco = SimulateIdealSprings(s, 20.0, 1e4);
      double lco_h = 0.0, lco_a = 0.0;
      for (size_t k = lco.t.size() / 2; k < lco.t.size(); ++k) {
        lco_h = std::max(lco_h, std::abs(lco.h[k]));
        lco_a = std::max(lco_a, std::abs(lco.alpha[k]));
      }
      s.initial = {lco.h.back(), lco.alpha.back(), lco.h_dot.back(), lco.alpha_dot.back()};
      SimulatedRig sim(rig, s, RigOptions{});
      double h_max = 0.0, a_max = 0.0;
      for (int k = 0; k < 30000; ++k) {  // 3 s released
        sim.Step(0.0, 0.0);
        h_max = std::max(h_max, std::abs(sim.truth().h_m));
        a_max = std::max(a_max, std::abs(sim.truth().alpha_rad));
      }
      const EndStopStats& st = sim.end_stop_stats();
      std::printf(
          "case %d x%.1f (%.2f m/s): LCO h %.4f m alpha %.4f rad; released: impacts plunge %llu "
          "pitch %llu, peak %.1f N %.3f N m, max |h| %.4f m |alpha| %.4f rad\n",
          n, factor, s.airspeed_mps, lco_h, lco_a, (unsigned long long)st.impacts[0],
          (unsigned long long)st.impacts[1], st.peak_force[0], st.peak_force[1], h_max, a_max);
      EXPECT_GT(st.total_impacts(), 0u) << "case " << n << " x" << factor;
      // Compression bound: the bumper stops the apparent inertia within v/ω; 20 mm and 0.1 rad
      // are ~8x the compression at the design impact speeds (1 m/s, 10 rad/s).
      EXPECT_LT(h_max, rig.plunge.end_stops.travel_max + 0.02) << n << " x" << factor;
      EXPECT_LT(a_max, rig.pitch.end_stops.travel_max + 0.1) << n << " x" << factor;
    }
  }
}

// Within the travel the stops exert exactly nothing: the rig with and without them is the same run
// bit for bit (so every result below the stops, the demo's included, is unchanged).
TEST(EndStops, WithinTheTravelTheRunIsBitIdenticalToARigWithoutStops) {
  const RigParameters with = DefaultRigParameters();
  RigParameters without = with;
  without.plunge.end_stops.enabled = false;
  without.pitch.end_stops.enabled = false;
  // Below the flutter speed, so the open-loop voltages keep the airfoil well within its travel.
  Scenario s = Case(2);
  s.airspeed_mps = 0.5 * FlutterSpeed(s);
  SimulatedRig a(with, s, RigOptions{}), b(without, s, RigOptions{});
  for (int k = 0; k < 20000; ++k) {
    const double t = k * 1e-4;
    // Open loop there is no spring in plunge: 0.3 V at 3 Hz moves the carriage ~2 mm, far from
    // its stops (2 V would drift it into them within 0.4 s); in pitch only the aerodynamic
    // stiffness holds the shaft (0.06 N·m/rad here), so 5 mV (4 mN·m) moves it ~0.07 rad.
    const double u0 = 0.3 * std::sin(2 * M_PI * 3.0 * t), u1 = 0.005 * std::sin(2 * M_PI * 2.0 * t);
    a.Step(u0, u1);
    b.Step(u0, u1);
    ASSERT_EQ(a.end_stop_stats().total_impacts(), 0u) << k;
    ASSERT_EQ(a.truth().h_m, b.truth().h_m) << k;
    ASSERT_EQ(a.truth().alpha_rad, b.truth().alpha_rad) << k;
    ASSERT_EQ(a.measurement().force_n, b.measurement().force_n) << k;
    ASSERT_EQ(a.measurement().torque_nm, b.measurement().torque_nm) << k;
  }
  EXPECT_EQ(a.end_stop_stats().total_impacts(), 0u);
  EXPECT_EQ(a.end_stop_stats().peak_force[0], 0.0);
  EXPECT_GT(std::abs(a.truth().h_m) + std::abs(a.truth().alpha_rad), 1e-3);  // it did move
}

TEST(EndStops, BadParametersNameFileAndKey) {
  const std::string text = testing::ReadTextFile(DefaultRigParametersPath());
  const std::string from = "\"travel_min\": {\"value\": -0.12,";
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  std::string bad = text;
  bad.replace(at, from.size(), "\"travel_min\": {\"value\": 0.01,");
  const std::string path = testing::MakeTempDir("end_stops") + "/bad.json";
  testing::WriteTextFile(path, bad);
  try {
    LoadRigParameters(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("plunge.end_stops"), std::string::npos) << e.what();
  }
  // A stiffness whose contact is shorter than 20 integration steps is refused by the rig.
  RigParameters r = DefaultRigParameters();
  r.plunge.end_stops.stiffness = 1e9;
  EXPECT_THROW(SimulatedRig(r, Case(1), RigOptions{}), InputError);
  // An initial state beyond the stops is refused.
  Scenario s = Case(1);
  s.initial.alpha_rad = 0.8;
  EXPECT_THROW(SimulatedRig(DefaultRigParameters(), s, RigOptions{}), InputError);
}

}  // namespace
}  // namespace vsds::sim
