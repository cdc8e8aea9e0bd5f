// The linearized VSDS closed loop (synthesis/vsds_loop.h), checked independently:
//  (a) its ideal force loop against the ideal springs of `vsds flutter` (analysis/flutter.h's
//      continuous eigenvalue analysis), converging at first order in the sample time as a
//      zero-order hold must;
//  (b) its realized loop against the time response of the simulated rig (sim/rig.h: RK4 on the
//      nonlinear airfoil, the true drive chains, the discrete MESO and DofController as the
//      runtime steps them), fitted by the project's free-decay modal fit (campaign/modal_fit.h);
//  (c) the velocity gain correction the runtime applies to the MESO's velocity, against the
//      linear ESO's closed-form in-band gain, and its effect on the loop's onset.
#include "synthesis/vsds_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "analysis/flutter.h"
#include "campaign/modal_fit.h"
#include "common/error.h"
#include "common/velocity_gain_correction.h"
#include "config/controller_config.h"
#include "control/dof_controller.h"
#include "observer/meso.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

std::string Src(const std::string& p) { return vsds::testing::SourceDir() + "/" + p; }
const char* const kCases[2] = {"data/scenarios/case1.json", "data/scenarios/case2.json"};
// The demo's fidelity controller (committed with the demo report).
const char* const kFidelityConfig = "reports/demo/controller_fidelity.json";

// The ideal-spring mode of the continuous 4x4 analysis nearest the loop's flutter mode.
std::complex<double> IdealFlutterPole(const sim::Scenario& s, double u) {
  const Eigen::Vector4cd p =
      Eigen::EigenSolver<Eigen::Matrix4d>(sim::LinearizeAboutEquilibrium(s, u).A, false)
          .eigenvalues();
  int best = 0;
  for (int i = 1; i < 4; ++i) {
    if (p[i].imag() > p[best].imag()) best = i;
  }
  return p[best];
}

struct IdealErrors {
  double onset = 0, damping = 0, frequency = 0;  // relative, absolute, relative
};

IdealErrors IdealLoopErrors(const sim::Scenario& s, double rate_hz) {
  VsdsLoop loop;
  loop.airfoil = s;
  loop.dof[0].law = s.plunge;
  loop.dof[1].law = s.pitch;
  loop.rate_hz = rate_hz;
  loop.force_loop = ForceLoop::kIdeal;
  const analysis::FlutterResult f = analysis::FindFlutterBoundary(s, {});
  const VsdsOnset o = FindVsdsOnset(loop, 0.5, 30, 60);
  EXPECT_TRUE(f.found && o.found && o.aeroelastic);
  IdealErrors e;
  e.onset = std::abs(o.speed_mps / f.flutter_speed_mps - 1);
  for (double x : {0.8, 0.9}) {
    const double u = x * f.flutter_speed_mps;
    const VsdsLoopPoint p = AnalyzeVsdsLoop(loop, u);
    EXPECT_GE(p.flutter_mode, 0);
    const VsdsMode& m = p.modes.at(p.flutter_mode);
    const std::complex<double> ideal = IdealFlutterPole(s, u);
    e.damping = std::max(e.damping, std::abs(m.damping_ratio + ideal.real() / std::abs(ideal)));
    e.frequency = std::max(e.frequency, std::abs(m.frequency_hz * 2 * M_PI / ideal.imag() - 1));
  }
  return e;
}

// (a) The held law F_s[k] = k q[k] + c q̇[k] lags the continuous one by half a period, so the
// loop's onset and modal damping differ from the ideal springs' by O(T): at 10 kHz the onset
// within 1e-3 (measured 2e-4 / 4e-4 for case 1 / 2), damping within 1e-3 absolute, frequency within
// 1e-3; and at 100 kHz each error at most a fifth of the 10 kHz one (first order: a tenth, with
// room for the bisection and eigenvalue rounding).
TEST(VsdsLoop, TheIdealForceLoopTendsToTheIdealSpringsAtFirstOrder) {
  for (const char* c : kCases) {
    const sim::Scenario s = sim::LoadScenario(Src(c));
    const IdealErrors e10 = IdealLoopErrors(s, 1e4), e100 = IdealLoopErrors(s, 1e5);
    EXPECT_LT(e10.onset, 1e-3) << c;
    EXPECT_LT(e10.damping, 1e-3) << c;
    EXPECT_LT(e10.frequency, 1e-3) << c;
    EXPECT_LT(e100.onset, 0.2 * e10.onset) << c;
    EXPECT_LT(e100.damping, 0.2 * e10.damping) << c;
    EXPECT_LT(e100.frequency, 0.2 * e10.frequency) << c;
  }
}

// The simulated rig with the nonlinear parts the linear model leaves out switched off: no
// Coulomb/Stribeck friction (the viscous part stays), no noise, no transducer quantization, an
// encoder of 1e9 counts per revolution (quantization negligible), and the virtual laws' linear
// parts only (the hardening terms would change the stiffness with amplitude).
struct Decay {
  campaign::ModalFit fit;
  double alpha_peak = 0;
};

Decay SimulatedFreeDecay(const config::ControllerConfig& cfg, sim::Scenario s, double u,
                         double duration_s) {
  sim::RigParameters rig = sim::DefaultRigParameters();
  for (sim::DriveChainParameters* c : {&rig.plunge, &rig.pitch}) {
    c->friction.coulomb = c->friction.breakaway = 0;
    c->input_noise_v = c->transducer_noise = c->transducer_resolution = c->transducer_bias = 0;
    c->encoder_counts_per_rev = 1e9;
  }
  s.plunge = VirtualLaw::FromCoefficients({s.plunge.LinearStiffness()}, s.plunge.damping, "h");
  s.pitch = VirtualLaw::FromCoefficients({s.pitch.LinearStiffness()}, s.pitch.damping, "a");
  s.airspeed_mps = u;
  const double rate = cfg.rate_hz;
  sim::RigOptions ro;
  ro.rate_hz = rate;
  sim::SimulatedRig r(rig, s, ro);
  r.Reset();
  observer::DiscreteMeso meso(cfg.meso, rate);
  control::DofController ctl[2] = {control::DofController(cfg.dofs.at("plunge"), true),
                                   control::DofController(cfg.dofs.at("pitch"), true)};
  const VirtualLaw* laws[2] = {&s.plunge, &s.pitch};
  // The runtime's velocity gain correction when the config sets it (runtime/loop.cc; off at 0),
  // which the realized loop models.
  VelocityGainCorrection corr[2];
  for (VelocityGainCorrection& c : corr) c.Configure(cfg.velocity_gain_correction_hz, rate);
  std::vector<double> t, h, a;
  const int n = static_cast<int>(duration_s * rate);
  Decay d;
  for (int k = 0; k < n; ++k) {
    const SensorFrame& f = r.measurement();
    const Eigen::Vector2d q(double(f.encoder_counts[0]) * r.plunge_m_per_count(),
                            double(f.encoder_counts[1]) * r.pitch_rad_per_count());
    if (k == 0) meso.Reset(q);
    meso.Step(q);
    const double y[2] = {f.force_n, f.torque_nm};
    double u_v[2];
    for (int i = 0; i < 2; ++i) {
      const double v = corr[i].Correct(meso.position()[i], meso.velocity()[i]);
      u_v[i] = ctl[i].Step(laws[i]->Force(meso.position()[i], v), y[i]);
    }
    t.push_back(f.time_s);
    h.push_back(f.truth_h_m);
    a.push_back(f.truth_alpha_rad);
    d.alpha_peak = std::max(d.alpha_peak, std::abs(f.truth_alpha_rad));
    r.Step(u_v[0], u_v[1]);
  }
  d.fit = campaign::FitFreeDecay(t, h, a, rate, 0.0, campaign::ModalFitOptions{});
  return d;
}

// (b) The realized loop's flutter mode against the simulated rig's free decay at 0.8 and 0.9 of
// the linear onset, both scenarios, the demo's fidelity controller. The rig differs from the
// model only by what linearization drops: the airfoil's geometric terms (cos α, α̇² sin α: 5e-5
// relative at the 0.01 rad tap), the MESO's normalization (n = 1 − 5e-5), RK4 at 1e-4 s. The
// tolerance is 3 standard deviations of the modal fit plus 0.1 % of the damping ratio and 0.02 %
// of the frequency (a few times those dropped terms; measured: 0.03 % and 0.005 %), tight enough
// that the ideal springs' damping (0.2-0.3 % away at 0.8x, in the other direction) would fail.
TEST(VsdsLoop, TheRealizedLoopMatchesTheSimulatedRigsFreeDecay) {
  if (!std::filesystem::exists(Src(kFidelityConfig))) GTEST_SKIP() << kFidelityConfig;
  const config::ControllerConfig cfg = config::LoadControllerConfig(Src(kFidelityConfig));
  const sim::RigParameters rig = sim::DefaultRigParameters();
  for (const char* c : kCases) {
    const sim::Scenario s = sim::LoadScenario(Src(c));
    const VirtualLaw laws[2] = {s.plunge, s.pitch};
    const VsdsLoop loop = VsdsLoopOnRig(cfg, rig, s, laws, true);
    const VsdsOnset o = FindVsdsOnset(loop, 0.5, 30, 60);
    ASSERT_TRUE(o.found && o.aeroelastic) << c;
    for (double x : {0.8, 0.9}) {
      const double u = x * o.speed_mps;
      const VsdsLoopPoint p = AnalyzeVsdsLoop(loop, u);
      const VsdsMode& m = p.modes.at(p.flutter_mode);
      const Decay d = SimulatedFreeDecay(cfg, s, u, 12.0);
      ASSERT_TRUE(d.fit.ok) << c << " " << d.fit.failure;
      const int j = campaign::NearestOscillatoryMode(d.fit.modes, m.frequency_hz);
      ASSERT_GE(j, 0) << c;
      const campaign::ModeEstimate& e = d.fit.modes[j];
      EXPECT_NEAR(e.damping_ratio, m.damping_ratio, 3 * e.damping_std + 1e-3 * m.damping_ratio)
          << c << " at " << x << " of the onset";
      EXPECT_NEAR(e.frequency_hz, m.frequency_hz, 3 * e.frequency_std_hz + 2e-4 * m.frequency_hz)
          << c << " at " << x << " of the onset";
      // The model is much nearer the rig than the ideal springs are.
      const std::complex<double> ideal = IdealFlutterPole(s, u);
      EXPECT_GT(std::abs(-ideal.real() / std::abs(ideal) - e.damping_ratio),
                3 * std::abs(m.damping_ratio - e.damping_ratio))
          << c << " at " << x;
      RecordProperty(std::string(c) + "_" + std::to_string(x),
                     "model " + std::to_string(m.damping_ratio) + " / " +
                         std::to_string(m.frequency_hz) + " Hz, rig " +
                         std::to_string(e.damping_ratio) + " / " + std::to_string(e.frequency_hz));
    }
  }
}

// The velocity gain correction (common/velocity_gain_correction.h, issue 15) on the discrete MESO
// of the demo's fidelity controller, fed an exact sinusoid q = A sin ωt at 10 kHz and projected
// on e^{jωt} over whole periods after a second of settling. Independent check of the cause: the
// linear ESO's expansion says the MESO's velocity gain in the band is 1 + p1 ω² / p3 (real); the
// discrete MESO matches it within 5 % of the excess (its exact step adds only O(ωT) phase). The
// corrected velocity keeps a residual of the excess times |1 − LP(jω)| (0.14 at 2 Hz with the
// 20 Hz cutoff, 0.18 at 2.5 Hz, mostly in phase quadrature): within a fifth of the excess as a
// complex ratio, and its magnitude within a twentieth (the part that realizes extra damping).
TEST(VelocityGainCorrection, RemovesTheMesosInBandVelocityGainExcess) {
  if (!std::filesystem::exists(Src(kFidelityConfig))) GTEST_SKIP() << kFidelityConfig;
  const config::ControllerConfig cfg = config::LoadControllerConfig(Src(kFidelityConfig));
  const double rate = cfg.rate_hz, a = 0.01;
  for (double f : {2.0, 2.5}) {
    const double w = 2 * M_PI * f;
    observer::DiscreteMeso meso(cfg.meso, rate);
    VelocityGainCorrection corr;
    corr.Configure(20.0, rate);
    meso.Reset(Eigen::Vector2d::Zero());
    const int settle = int(rate), n = 2 * int(std::lround(rate / f));
    std::complex<double> raw = 0, corrected = 0;
    for (int k = 1; k <= settle + n; ++k) {
      const double t = k / rate;
      meso.Step(Eigen::Vector2d(a * std::sin(w * t), 0));
      const double v = meso.velocity()(0);
      const double vc = corr.Correct(meso.position()(0), v);
      if (k <= settle) continue;
      const std::complex<double> e = std::exp(std::complex<double>(0, -w * t));
      raw += v * e;
      corrected += vc * e;
    }
    // v = A ω cos ωt projects to A ω n / 2.
    raw /= a * w * n / 2;
    corrected /= a * w * n / 2;
    const double excess = cfg.meso.p1 * w * w / cfg.meso.p3;
    EXPECT_NEAR(std::abs(raw) - 1, excess, 0.05 * excess) << f << " Hz";
    EXPECT_LT(std::abs(corrected - 1.0), 0.2 * excess) << f << " Hz";
    EXPECT_LT(std::abs(std::abs(corrected) - 1), 0.05 * excess) << f << " Hz";
    RecordProperty("gain_" + std::to_string(f), "MESO " + std::to_string(std::abs(raw)) +
                                                    ", corrected " +
                                                    std::to_string(std::abs(corrected)));
  }
}

// The linearized loop (with the correction modelled as the runtime runs it) of the demo's
// fidelity controller: the MESO's in-band excess velocity gain realizes extra damping and puts
// the VSDS onset above the ideal springs' (+0.15 % / +0.17 % for case 1 / 2 without the
// correction); with it the onset lies within 0.1 % of the ideal springs' (measured -0.01 % /
// -0.06 %; 0.1 % is half the sweep's bisection bracket, what a sweep could resolve).
TEST(VsdsLoop, TheVelocityGainCorrectionPutsTheOnsetOnTheIdealSprings) {
  if (!std::filesystem::exists(Src(kFidelityConfig))) GTEST_SKIP() << kFidelityConfig;
  config::ControllerConfig cfg = config::LoadControllerConfig(Src(kFidelityConfig));
  const sim::RigParameters rig = sim::DefaultRigParameters();
  for (const char* c : kCases) {
    const sim::Scenario s = sim::LoadScenario(Src(c));
    const VirtualLaw laws[2] = {s.plunge, s.pitch};
    const analysis::FlutterResult f = analysis::FindFlutterBoundary(s, {});
    ASSERT_TRUE(f.found) << c;
    double onset[2] = {0, 0};
    for (int on = 0; on < 2; ++on) {
      cfg.velocity_gain_correction_hz = on ? 20.0 : 0.0;
      const VsdsOnset o = FindVsdsOnset(VsdsLoopOnRig(cfg, rig, s, laws, true), 0.5, 30, 60);
      ASSERT_TRUE(o.found && o.aeroelastic) << c;
      onset[on] = o.speed_mps / f.flutter_speed_mps - 1;
    }
    EXPECT_GT(onset[0], 1e-3) << c << ": the MESO's excess gain (what the correction removes)";
    EXPECT_LT(std::abs(onset[1]), 1e-3) << c << " with the correction";
    RecordProperty(c, "onset vs ideal " + std::to_string(onset[0]) + " without, " +
                          std::to_string(onset[1]) + " with the correction");
  }
}

TEST(VsdsLoop, BadInputIsRefused) {
  VsdsLoop loop;
  loop.airfoil = sim::LoadScenario(Src(kCases[0]));
  loop.rate_hz = 0;
  EXPECT_THROW(AnalyzeVsdsLoop(loop, 10), InputError);
  loop.rate_hz = 1e4;
  EXPECT_THROW(FindVsdsOnset(loop, 5, 1), InputError);
  // The realized loop needs SISO continuous drive models.
  loop.force_loop = ForceLoop::kRealized;
  EXPECT_THROW(AnalyzeVsdsLoop(loop, 10), InputError);
}

}  // namespace
}  // namespace vsds::synthesis
