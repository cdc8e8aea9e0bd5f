#include "sim/rig.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>

#include "common/error.h"
#include "common/linear_systems.h"
#include "sim/chirp.h"
#include "sim_fixtures.h"
#include "testing/alloc_counter.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::sim {
namespace {

using fixtures::Case;

RigParameters Noiseless() { return fixtures::NoiselessRig(); }

TEST(RigParameters, DefaultLoadsWithTheSourceDriveModelsAndEncoders) {
  const RigParameters r = DefaultRigParameters();
  EXPECT_EQ(r.name, "default");
  EXPECT_EQ(r.io_delay_samples, 1);
  EXPECT_DOUBLE_EQ(r.plunge.drive.A(1, 0), -273.8);
  EXPECT_DOUBLE_EQ(r.pitch.drive.B(1, 0), 7501);
  EXPECT_NEAR(r.plunge.q_per_count(), 0.132 * 44.0 / 14.0 / 10000.0, 1e-15);
  EXPECT_NEAR(r.pitch.q_per_count(), 2 * M_PI / 10000.0, 1e-15);
  EXPECT_TRUE(r.Validate().empty());
}

TEST(RigParameters, BadFileNamesFileAndKey) {
  std::string text = testing::ReadTextFile(DefaultRigParametersPath());
  const std::string from = "\"coulomb\": {\"value\": 0.8,";
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "\"coulomb\": {\"value\": -0.8,");
  const std::string path = testing::MakeTempDir("rig") + "/bad.json";
  testing::WriteTextFile(path, text);
  try {
    LoadRigParameters(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("plunge.friction.coulomb"), std::string::npos) << e.what();
  }
}

// The restrained rig is the drive model plus the I/O delay: its transducer output must equal the
// ZOH simulation of the drive model to roundoff (the RK4 stage values of the drive are exact ZOH).
constexpr double kExactTol = 1e-9;

TEST(SimulatedRig, RestrainedTransducerReadsTheDriveModel) {
  const RigParameters rig = Noiseless();
  // 10 kHz: one integration step per period; 1 kHz: ten substeps, which must compose exactly.
  for (double rate_hz : {1e4, 1e3}) {
    RigOptions o;
    o.restrained = true;
    o.rate_hz = rate_hz;
    SimulatedRig sim(rig, RestrainedScenario(), o);
    EXPECT_EQ(sim.substeps(), rate_hz == 1e4 ? 1 : 10);
    std::vector<double> u, y;
    for (int k = 0; k < 3000; ++k) {
      const double t = k / rate_hz;
      const double uk = std::sin(2 * M_PI * 7.0 * t) + 0.3 * std::sin(2 * M_PI * 61.0 * t);
      y.push_back(sim.measurement().force_n);
      u.push_back(uk);
      sim.Step(uk, 0.0);
      EXPECT_EQ(sim.truth().h_m, 0.0);
    }
    const std::vector<double> ref = SimulateModelOnInput(rig.plunge.drive, u, rate_hz, 1);
    double worst = 0.0, scale = 0.0;
    for (size_t k = 0; k < y.size(); ++k) {
      worst = std::max(worst, std::abs(y[k] - ref[k]));
      scale = std::max(scale, std::abs(ref[k]));
    }
    EXPECT_LT(worst, kExactTol * scale) << rate_hz;
    EXPECT_GT(scale, 1.0);
  }
}

TEST(SimulatedRig, VoltageActsOnePeriodLaterAndSaturates) {
  RigOptions o;
  o.restrained = true;
  SimulatedRig sim(Noiseless(), RestrainedScenario(), o);
  sim.Step(0.0, 100.0);
  EXPECT_EQ(sim.truth().drive_torque_nm, 0.0);  // the commanded 100 V has not acted yet
  sim.Step(0.0, 100.0);
  EXPECT_DOUBLE_EQ(sim.truth().applied_voltage_v[1], 10.0);  // saturated at the ±10 V limit
  EXPECT_GT(sim.truth().drive_torque_nm, 0.0);
  EXPECT_EQ(sim.measurement().sequence, 2u);
  EXPECT_NEAR(sim.measurement().time_s, 2e-4, 1e-15);
}

TEST(SimulatedRig, NonFiniteVoltageIsZeroAndCounted) {
  RigOptions o;
  o.restrained = true;
  SimulatedRig sim(Noiseless(), RestrainedScenario(), o);
  for (int k = 0; k < 5; ++k) sim.Step(std::nan(""), INFINITY);
  EXPECT_EQ(sim.nonfinite_inputs(), 10u);
  EXPECT_EQ(sim.truth().drive_force_n, 0.0);
  EXPECT_TRUE(std::isfinite(sim.measurement().force_n));
}

TEST(SimulatedRig, SameSeedSameRunOtherSeedOtherNoise) {
  const RigParameters rig = DefaultRigParameters();
  const Scenario s = Case(1);
  auto run = [&](uint64_t seed) {
    RigOptions o;
    o.seed = seed;
    SimulatedRig sim(rig, s, o);
    std::vector<double> out;
    for (int k = 0; k < 500; ++k) {
      sim.Step(0.5 * std::sin(k * 0.01), -0.05);
      out.push_back(sim.measurement().force_n);
      out.push_back(sim.measurement().torque_nm);
    }
    sim.Reset();
    out.push_back(sim.measurement().time_s);
    return out;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

// Seeds are independent streams, not one stream at different offsets: with the state seeded as
// seed x gamma (splitmix64's own step), seed s + 2 replayed seed s's Gaussians one pair later, so
// seeds 1 and 3 gave the same noise one draw apart. The force noise of two seeds, at every lag up
// to a few periods' draws, is uncorrelated (|r| < 0.1; for independent white samples of this
// length the standard error of r is 1/sqrt(4000) = 0.016).
TEST(SimulatedRig, NeighbouringSeedsAreIndependentStreams) {
  RigParameters rig = DefaultRigParameters();
  const Scenario s = Case(1);
  RigOptions o;
  o.restrained = true;  // held at rest: the measured force is the transducer noise
  auto noise = [&](uint64_t seed) {
    o.seed = seed;
    SimulatedRig sim(rig, s, o);
    std::vector<double> out;
    double last = 0.0;
    for (int k = 0; k < 4001; ++k) {
      sim.Step(0.0, 0.0);
      // Successive differences: the transducer's white noise, without the slow drive-noise part
      // whose few effective samples would correlate two independent runs by chance.
      if (k > 0) out.push_back(sim.measurement().force_n - last);
      last = sim.measurement().force_n;
    }
    return out;
  };
  const std::vector<double> a = noise(1);
  for (uint64_t other : {2u, 3u, 5u}) {
    const std::vector<double> b = noise(other);
    for (int lag = -4; lag <= 4; ++lag) {
      double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
      int n = 0;
      for (int k = 8; k + 8 < int(a.size()); ++k, ++n) {
        const double x = a[size_t(k)], y = b[size_t(k + lag)];
        sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y;
      }
      const double cov = sab / n - sa / n * sb / n;
      const double r = cov / std::sqrt((saa / n - sa / n * sa / n) * (sbb / n - sb / n * sb / n));
      EXPECT_LT(std::abs(r), 0.1) << "seed 1 and " << other << " at lag " << lag;
    }
  }
}

// The transducer measures the internal force: the airfoil's own equation of motion, with F_s the
// noiseless transducer force and q̈ from central differences of the true velocities (error
// O(T² q⁗) ≈ 1e-7 relative at 10 kHz), must balance. 1e-4 of the force scale is far below what a
// missing inertia or friction term (~10 % of the force) would leave. Samples within 20 smoothing
// widths of a velocity reversal are skipped: there the smoothed Coulomb term changes q̈ within a
// few samples and the central difference is not accurate.
constexpr double kNewtonTol = 1e-4;

TEST(SimulatedRig, TransducerForceIsTheForceTheAirfoilFeels) {
  const Scenario s = Case(1);
  // Open loop the free airfoil reaches the default rig's end stops within the 0.4 s; their force
  // jump at contact would defeat the central difference, so this balance runs without them.
  RigParameters no_stops = Noiseless();
  no_stops.plunge.end_stops.enabled = no_stops.pitch.end_stops.enabled = false;
  SimulatedRig sim(no_stops, s, RigOptions{});
  std::vector<RigTruth> tr;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * 1e-4;
    sim.Step(2.0 * std::sin(2 * M_PI * 3.0 * t), 0.1 * std::sin(2 * M_PI * 2.0 * t + 1.0));
    tr.push_back(sim.truth());
  }
  double worst = 0.0, scale = 0.0;
  const RigParameters rig = Noiseless();
  int checked = 0;
  for (size_t k = 1; k + 1 < tr.size(); k += 7) {
    if (std::abs(tr[k].h_dot_m_s) < 20 * rig.plunge.friction.smoothing_velocity ||
        std::abs(tr[k].alpha_dot_rad_s) < 20 * rig.pitch.friction.smoothing_velocity) {
      continue;
    }
    ++checked;
    const double T = 1e-4;
    const Eigen::Vector2d qdd((tr[k + 1].h_dot_m_s - tr[k - 1].h_dot_m_s) / (2 * T),
                              (tr[k + 1].alpha_dot_rad_s - tr[k - 1].alpha_dot_rad_s) / (2 * T));
    AirfoilState x;
    x << tr[k].h_m, tr[k].alpha_rad, tr[k].h_dot_m_s, tr[k].alpha_dot_rad_s;
    const Eigen::Vector2d fs(tr[k].force_n, tr[k].torque_nm);
    const Eigen::Vector2d residual = MassMatrix(s.airfoil, x(1)) * qdd +
                                     CentripetalForce(s.airfoil, x) + fs -
                                     AeroForce(s.airfoil, s.airspeed_mps, x);
    worst = std::max(worst, residual.cwiseAbs().maxCoeff() / 1.0);
    scale = std::max(scale, std::abs(fs(0)));
  }
  EXPECT_GT(scale, 1.0);
  EXPECT_GT(checked, 400);
  EXPECT_LT(worst, kNewtonTol * scale);
  // ... and the drive force alone does not balance it: the rig's inertia and friction are felt.
  const RigTruth& last = tr.back();
  EXPECT_GT(std::abs(last.force_n - last.drive_force_n), 1e-3);
}

TEST(SimulatedRig, EncoderCountsQuantizeThePosition) {
  RigParameters rig = Noiseless();
  Scenario s = Case(1);
  s.airspeed_mps = 0.0;
  s.initial = {0.0123, -0.0457, 0.0, 0.0};
  SimulatedRig sim(rig, s, RigOptions{});
  const SensorFrame& m = sim.measurement();
  EXPECT_EQ(m.encoder_counts[0],
            static_cast<int64_t>(std::floor(0.0123 / rig.plunge.q_per_count())));
  EXPECT_EQ(m.encoder_counts[1],
            static_cast<int64_t>(std::floor(-0.0457 / rig.pitch.q_per_count())));
  EXPECT_NEAR(m.encoder_counts[0] * sim.plunge_m_per_count(), 0.0123, sim.plunge_m_per_count());
}

// The chain's "quantization" (common/encoder_quantization.h): the committed rig floors, a chain
// that rounds reports round(q / res), and an unknown convention is refused naming file and key.
TEST(SimulatedRig, EncoderQuantizationComesFromTheRigFile) {
  const RigParameters def = DefaultRigParameters();
  EXPECT_EQ(def.plunge.encoder_quantization, EncoderQuantization::kFloor);
  EXPECT_EQ(def.pitch.encoder_quantization, EncoderQuantization::kFloor);
  RigParameters rig = Noiseless();
  rig.pitch.encoder_quantization = EncoderQuantization::kRound;
  Scenario s = Case(1);
  s.airspeed_mps = 0.0;
  const double res = rig.pitch.q_per_count();
  s.initial = {0.0, 7.75 * res, 0.0, 0.0};  // floor 7, round 8
  SimulatedRig sim(rig, s, RigOptions{});
  EXPECT_EQ(sim.measurement().encoder_counts[1], 8);
  EXPECT_EQ(sim.encoder_quantization(1), EncoderQuantization::kRound);
  EXPECT_EQ(sim.encoder_quantization(0), EncoderQuantization::kFloor);

  std::string text = testing::ReadTextFile(DefaultRigParametersPath());
  const std::string from = "\"quantization\": {\"value\": \"floor\"";
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "\"quantization\": {\"value\": \"ceil\"");
  const std::string path = testing::MakeTempDir("rig_quant") + "/bad.json";
  testing::WriteTextFile(path, text);
  try {
    LoadRigParameters(path);
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("plunge.encoder.quantization"), std::string::npos) << what;
  }
}

TEST(SimulatedRig, TransducerNoiseBiasAndResolutionAsConfigured) {
  RigParameters rig = DefaultRigParameters();
  rig.plunge.input_noise_v = 0.0;
  RigOptions o;
  o.restrained = true;
  SimulatedRig sim(rig, RestrainedScenario(), o);
  double sum = 0.0, sum2 = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    sim.Step(0.0, 0.0);
    const double r = sim.measurement().force_n;
    EXPECT_NEAR(std::remainder(r, rig.plunge.transducer_resolution), 0.0, 1e-12);
    sum += r;
    sum2 += r * r;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // 5 standard errors of the mean; the RMS includes the quantization (res²/12).
  const double expected_sd =
      std::hypot(rig.plunge.transducer_noise, rig.plunge.transducer_resolution / std::sqrt(12.0));
  EXPECT_NEAR(mean, rig.plunge.transducer_bias, 5 * expected_sd / std::sqrt(n));
  EXPECT_NEAR(sd, expected_sd, 0.05 * expected_sd);
}

TEST(SimulatedRig, StepDoesNotAllocate) {
  SimulatedRig sim(DefaultRigParameters(), Case(2), RigOptions{});
  // In contact with the end stops too: released from a fast swing, the airfoil hits them.
  Scenario s = Case(2);
  s.initial = {0.1, 0.6, 2.0, 20.0};
  SimulatedRig released(DefaultRigParameters(), s, RigOptions{});
  double acc = 0.0;
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 2000; ++k) {
      sim.Step(0.1 * std::sin(k * 0.003), 0.01);
      acc += sim.measurement().force_n + sim.truth().torque_nm;
      released.Step(0.0, 0.0);
    }
    sim.Reset();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(acc));
  EXPECT_GT(released.end_stop_stats().total_impacts(), 0u);
}

// End-to-end consistency of the rig model: a plain force loop (feedforward through the drive's DC
// gain + PI on the transducer error, on the true state so that no observer is involved) that
// tracks F_s to a few % lets the airfoil flutter into nearly the ideal-spring limit cycle, while
// the same loop with the feedback off (F_d ≈ law, nothing compensates m_r q̈ + F_f) suppresses it.
// Gains: kp = 3, ki = 1000 /s are stable with the one-sample delay and the 50-70 Hz drive poles.
// Ideal-spring LCO amplitudes (lco_test.cc): case1 0.0876 rad, case2 0.0818 rad.
double AlphaAmplitudeWithPiLoop(int scenario, double kp, double ki, double* nrmse_plunge) {
  const Scenario s = Case(scenario);
  const RigParameters rp = DefaultRigParameters();
  SimulatedRig rig(rp, s, RigOptions{});
  const double dc_gain[2] = {DcGain(rp.plunge.drive)(0, 0), DcGain(rp.pitch.drive)(0, 0)};
  double integral[2] = {0, 0}, e2 = 0, r2 = 0, a_min = 1e9, a_max = -1e9;
  const int n = 400000;  // 40 s at 10 kHz
  for (int k = 0; k < n; ++k) {
    const SensorFrame& m = rig.measurement();
    const RigTruth& tr = rig.truth();
    const AirfoilState x(tr.h_m, tr.alpha_rad, tr.h_dot_m_s, tr.alpha_dot_rad_s);
    const Eigen::Vector2d ref = VirtualForce(s, x);
    const double measured[2] = {m.force_n, m.torque_nm};
    double u[2];
    for (int i = 0; i < 2; ++i) {
      const double e = ref(i) - measured[i];
      integral[i] += e * rig.period_s();
      u[i] = (ref(i) + kp * e + ki * integral[i]) / dc_gain[i];
    }
    if (k >= 3 * n / 4) {
      e2 += (tr.force_n - ref(0)) * (tr.force_n - ref(0));
      r2 += ref(0) * ref(0);
      a_min = std::min(a_min, tr.alpha_rad);
      a_max = std::max(a_max, tr.alpha_rad);
    }
    rig.Step(u[0], u[1]);
  }
  *nrmse_plunge = std::sqrt(e2 / r2);
  return 0.5 * (a_max - a_min);
}

TEST(SimulatedRig, GoodForceTrackingReproducesTheIdealLimitCycle) {
  const double ideal[3] = {0, 0.0876, 0.0818};
  for (int c : {1, 2}) {
    double nrmse = 0.0;
    const double tracked = AlphaAmplitudeWithPiLoop(c, 3.0, 1000.0, &nrmse);
    EXPECT_NEAR(tracked, ideal[c], 0.15 * ideal[c]) << "case " << c;  // within 15 %
    EXPECT_LT(nrmse, 0.10) << "case " << c;
    const double open = AlphaAmplitudeWithPiLoop(c, 0.0, 0.0, &nrmse);
    EXPECT_LT(open, 0.1 * ideal[c]) << "case " << c;  // no flutter without compensation
  }
}

// With aerodynamics, friction and drive forces off, the airfoil and the rig parts moving with it
// keep their kinetic energy ½ q̇ᵀ(M(α) + diag(m_r))q̇; RK4 at 10 kHz holds it to roundoff-level
// drift over 10 s (1e-9 relative would flag any inconsistency between the added mass in the
// dynamics and in the transducer relation).
constexpr double kRigEnergyTol = 1e-9;

TEST(SimulatedRig, ConservesKineticEnergyWithEverythingDissipativeOff) {
  RigParameters rig = Noiseless();
  for (DriveChainParameters* c : {&rig.plunge, &rig.pitch}) {
    c->friction.viscous = c->friction.coulomb = c->friction.breakaway = 0.0;
    c->end_stops.enabled = false;  // the free pitch rotates through full turns, past any stop
  }
  Scenario s = Case(1);
  s.airspeed_mps = 0.0;
  s.initial = {0.0, 0.1, 0.3, 2.0};
  SimulatedRig sim(rig, s, RigOptions{});
  const Eigen::Vector2d added(rig.plunge.moving_inertia, rig.pitch.moving_inertia);
  auto energy = [&]() {
    const RigTruth& t = sim.truth();
    const Eigen::Vector2d qd(t.h_dot_m_s, t.alpha_dot_rad_s);
    return 0.5 * qd.dot(MassMatrix(s.airfoil, t.alpha_rad, added) * qd);
  };
  const double e0 = energy();
  double worst = 0.0;
  for (int k = 0; k < 100000; ++k) {
    sim.Step(0.0, 0.0);
    worst = std::max(worst, std::abs(energy() - e0));
  }
  EXPECT_LT(worst / e0, kRigEnergyTol);
  EXPECT_GT(std::abs(sim.truth().alpha_rad - 0.1), 1.0);  // it really rotated (free pitch)
}

TEST(SimulatedRig, RejectsBadOptions) {
  RigOptions o;
  o.rate_hz = 0.0;
  EXPECT_THROW(SimulatedRig(DefaultRigParameters(), Case(1), o), InputError);
}

}  // namespace
}  // namespace vsds::sim
