// Issue 15: `vsds meso tune|evaluate` score the velocity the runtime loop really uses, the MESO's
// through the loop's gain correction (common/velocity_gain_correction.h), when asked to
// (EvaluationOptions::velocity_gain_correction_hz, --velocity-gain-correction-hz); off, the
// scores and the tuning are the old ones bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <filesystem>

#include "common/error.h"
#include "common/json_io.h"
#include "common/velocity_gain_correction.h"
#include "observer/meso.h"
#include "observer/meso_file.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/tuner.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::observer_tuning {
namespace {

using observer::DiscreteMeso;
using observer::MesoParams;
using C = std::complex<double>;

constexpr double kCutoffHz = 20.0;  // the fidelity design's velocity_gain_correction_hz
// A plain bandwidth MESO, all poles at −250 rad/s: well inside the band bounds' interesting range
// (raw gain error 0.75 % at 2 Hz, 1.66 % at 3 Hz), fast enough that 1 s of warm-up leaves no
// transient (e^{−250}).
const MesoParams kBandwidth250{750, 1.875e5, 1.5625e7};

// The closed form of the corrected velocity over the true one, derived independently of the
// discrete code: with the MESO's position and velocity responses H = (p1 s² + p2 s + p3)/D and
// G = (p2 s + p3)/D (D = s³ + p1 s² + p2 s + p3) the correction v_c[k] = v̂[k] + LP(dq̂/dt − v̂)
// gives G_c = G + LP e^{−sT/2} (H − G), LP the continuous 2nd-order Butterworth at the cutoff:
// both differences of the correction are centred at k − ½, so its term is half a sample late
// (at 3 Hz that alone is 5e-5 of the velocity for the tuned gains, whose |H − G| is 5 %).
C ClosedFormCorrected(const MesoParams& p, double f_hz, double cutoff_hz, double rate_hz) {
  const C s(0, 2 * M_PI * f_hz);
  const double wc = 2 * M_PI * cutoff_hz;
  const C d = s * s * s + p.p1 * s * s + p.p2 * s + p.p3;
  const C g = (p.p2 * s + p.p3) / d, h = (p.p1 * s * s + p.p2 * s + p.p3) / d;
  const C lp = wc * wc / (s * s + std::sqrt(2.0) * wc * s + wc * wc);
  return g + lp * std::exp(-0.5 * s / rate_hz) * (h - g);
}

C ContinuousLowPass(double f_hz, double cutoff_hz) {
  const C s(0, 2 * M_PI * f_hz);
  const double wc = 2 * M_PI * cutoff_hz;
  return wc * wc / (s * s + std::sqrt(2.0) * wc * s + wc * wc);
}

EvaluationOptions Corrected(EvaluationOptions o = {}) {
  o.velocity_gain_correction_hz = kCutoffHz;
  return o;
}

// The tuner on `set` with a lean budget (the CLI's default one is in the benchmark): about the
// fewest evaluations that find the corrected optimum's basin (the CLI test below uses the same).
MesoTuneOptions LeanOptions(const EvaluationSet& set) {
  MesoTuneOptions o;
  o.evaluation = set.options();
  o.global_evaluations = 200;
  o.local_evaluations = 60;
  return o;
}

// Off is the old behaviour: the committed demo's MESO (tuned with the correction off unless its
// metrics say otherwise) is re-tuned from the settings its metrics record, and its comparison
// table reproduces the committed results.json's, both exactly (the tuner is deterministic for a
// seed; the JSON keeps every double's 17 digits).
TEST(CorrectedScoring, TheCommittedDemoTuningAndComparisonAreReproducedExactly) {
  const std::string dir = testing::SourceDir() + "/reports/demo";
  if (!std::filesystem::exists(dir + "/meso.json")) GTEST_SKIP() << "no committed demo";
  const observer::MesoFile file = observer::ReadMesoFile(dir + "/meso.json");
  const Json& m = file.metrics;
  MesoTuneOptions o;
  o.evaluation.rate_hz = file.rate_hz;
  o.evaluation.encoder.counts_per_rev = m["encoder"]["counts_per_rev"];
  o.evaluation.encoder.plunge_m_per_motor_rev = m["encoder"]["plunge_m_per_motor_rev"];
  o.evaluation.encoder.pitch_rad_per_motor_rev = m["encoder"]["pitch_rad_per_motor_rev"];
  o.evaluation.encoder.position_noise_counts = m["encoder"]["position_noise_counts"];
  o.evaluation.velocity_gain_correction_hz = m.value("velocity_gain_correction_hz", 0.0);
  // The encoder-noise seed is not in the metrics: the demo keeps the default (1).
  o.seed = m["optimizer"]["seed"];
  o.max_phase_lag_deg = m["constraints"]["max_phase_lag_deg"];
  o.max_gain_error_percent = m["constraints"]["max_gain_error_percent"];
  o.max_standstill_noise_counts_per_s = m["constraints"]["max_standstill_noise_counts_per_s"];
  o.min_decay_rate_rad_s = m["constraints"]["min_decay_rate_rad_s"];
  o.min_damping_ratio = m["constraints"].value("min_damping_ratio", 0.0);
  o.no_worse_than_reference = m["constraints"]["no_worse_than_reference"];
  // The evaluations the tuning used (the local stage stopped on xtol within its budget).
  o.global_evaluations = m["optimizer"]["global_evaluations"];
  o.local_evaluations = m["optimizer"]["local_evaluations"];
  const EvaluationSet set(o.evaluation);
  const MesoTuneSummary s = TuneMeso(o, set);
  EXPECT_EQ(s.params.p1, file.params.p1);
  EXPECT_EQ(s.params.p2, file.params.p2);
  EXPECT_EQ(s.params.p3, file.params.p3);
  Json metrics = s.MetricsJson(o);
  EXPECT_EQ(metrics.contains("velocity_gain_correction_hz"),
            m.contains("velocity_gain_correction_hz"));
  EXPECT_EQ(metrics["tuning_objective_percent"], m["tuning_objective_percent"]);
  const Json results = ReadJsonFile(dir + "/results.json");
  EXPECT_EQ(CompareWithBaselines(file.params, set).ToJson(), results["meso"]["comparison"]);
}

// The corrected velocity's response measured by the evaluation (sines through the discrete MESO
// and the correction, phasor fit) equals the closed form G + LP (H − G) and the discrete analytic
// response the tuner's band bounds use; its complex error is the header's leading-order
// (p1 ω²/p3) |1 − LP(jω)| up to the terms that form neglects; and the correction divides the raw
// gain error at 2 Hz by more than ten.
TEST(CorrectedScoring, MeasuredGainAndPhaseEqualTheClosedForm) {
  EvaluationOptions o = Corrected();
  o.encoder.counts_per_rev = 1e13;  // no quantization to speak of
  o.frequencies_hz = {2.0, 2.5, 3.0};
  const EvaluationSet set(o);
  DiscreteMeso meso(kBandwidth250, o.rate_hz);
  const ObserverScore s = set.Score(meso, "meso", "");
  const EvaluationSet raw_set([&] {
    EvaluationOptions r = o;
    r.velocity_gain_correction_hz = 0;
    return r;
  }());
  const ObserverScore raw = raw_set.Score(meso, "meso", "");
  ASSERT_EQ(s.frequencies.size(), 3u);
  const MesoParams& p = kBandwidth250;
  for (size_t i = 0; i < 3; ++i) {
    const double f = s.frequencies[i].frequency_hz, w = 2 * M_PI * f;
    const C gc = ClosedFormCorrected(p, f, kCutoffHz, o.rate_hz);
    const C gd = CorrectedMesoVelocityResponse(p, o.rate_hz, f, kCutoffHz);
    // Discrete vs the closed form: the exact MESO discretization, the differences and the
    // prewarped bilinear low-pass differ from it by O((ωT)²) ≈ 4e-6 relative at 3 Hz (measured:
    // at most 1.2e-5 percentage points, 7e-6 deg); the phasor fit of a transient-free sine is
    // exact to rounding. 1e-4 leaves a factor 8 and is 15 times below the half-sample delay the
    // closed form accounts for.
    constexpr double kTolerancePercent = 1e-4, kToleranceDeg = 1e-4;
    for (int d = 0; d < 2; ++d) {
      EXPECT_NEAR(s.frequencies[i].gain_error_percent[d], 100 * (std::abs(gc) - 1),
                  kTolerancePercent)
          << f << " Hz";
      EXPECT_NEAR(s.frequencies[i].phase_lag_deg[d], -std::arg(gc) * 180 / M_PI, kToleranceDeg)
          << f << " Hz";
    }
    EXPECT_NEAR(100 * std::abs(gd - gc), 0.0, kTolerancePercent) << f << " Hz";
    // Leading order: G − 1 ≈ p1 ω²/p3 and H ≈ 1 make the error (G − 1)(1 − LP). The neglected
    // terms, jω³/p3 in both G − 1 and H − 1, are ω / (p1 |1 − LP|) of it (0.17 at 3 Hz for this
    // observer): the measured |G_c − 1| agrees with it to twice that.
    const double lp_residual = std::abs(1.0 - ContinuousLowPass(f, kCutoffHz));
    const double leading = p.p1 * w * w / p.p3 * lp_residual;
    EXPECT_NEAR(std::abs(gc - 1.0) / leading, 1.0, 2 * w / (p.p1 * lp_residual)) << f << " Hz";
    // The error is mostly a phase lead, so the gain error is below the complex error.
    EXPECT_LT(std::abs(s.frequencies[i].gain_error_percent[0]), 100 * std::abs(gc - 1.0));
  }
  EXPECT_GT(raw.frequencies[0].gain_error_percent[0],
            10 * std::abs(s.frequencies[0].gain_error_percent[0]));
}

// The set feeds the correction the MESO's position and velocity each sample as the runtime loop
// does (runtime/loop.cc: Step, Estimate, Correct per DOF), here re-done by hand on a tuning motion
// with the common VelocityGainCorrection; the set's error is that one to rounding, and differs
// from the raw one.
TEST(CorrectedScoring, TheSetScoresTheVelocityTheLoopComputes) {
  const EvaluationSet set(Corrected());
  const EvaluationSet raw_set{EvaluationOptions{}};
  const PreparedMotion& m = set.motions()[0];
  ASSERT_TRUE(m.motion.tuning);
  DiscreteMeso meso(kBandwidth250, 10000);
  VelocityGainCorrection correction[2];
  for (VelocityGainCorrection& c : correction) c.Configure(kCutoffHz, 10000);
  meso.Reset(m.measured.col(0));
  double se[2] = {0, 0}, sv[2] = {0, 0};
  for (int j = 0; j < m.motion.samples(); ++j) {
    meso.Step(m.measured.col(j));
    for (int d = 0; d < 2; ++d) {
      const double v = correction[d].Correct(meso.position()[d], meso.velocity()[d]);
      if (j < m.first_scored_sample) continue;
      se[d] += std::pow(v - m.motion.v(d, j), 2);
      sv[d] += std::pow(m.motion.v(d, j), 2);
    }
  }
  const std::vector<double> errors = set.TuningErrors(meso), raw = raw_set.TuningErrors(meso);
  for (int d = 0; d < 2; ++d) {
    EXPECT_NEAR(errors[d], 100 * std::sqrt(se[d] / sv[d]), 1e-9 * errors[d]);
    EXPECT_GT(std::abs(errors[d] - raw[d]), 1e-3 * raw[d]);
  }
}

// Tuned for the corrected velocity, the gains meet every bound on it: the band bounds by the
// closed form (not the tuner's own discrete response), the standstill noise by the set's score;
// the metrics say which velocity was scored, a raw tuning's do not; an options/set mismatch is
// refused.
TEST(CorrectedTuning, MeetsTheBoundsOnTheCorrectedVelocityAndNamesIt) {
  const EvaluationSet set(Corrected());
  MesoTuneOptions o = LeanOptions(set);
  const MesoTuneSummary s = TuneMeso(o, set);
  ASSERT_TRUE(s.score.feasible);
  double gain = 0, lag = -INFINITY;
  for (double f : {2.0, 2.5, 3.0}) {
    const C g = ClosedFormCorrected(s.params, f, kCutoffHz, 10000);
    gain = std::max(gain, 100 * std::abs(std::abs(g) - 1));
    lag = std::max(lag, -std::arg(g) * 180 / M_PI);
  }
  // Discrete vs the closed form, O((ωT)²) (above): 1e-4 points / deg.
  constexpr double kTolerance = 1e-4;
  EXPECT_NEAR(s.score.gain_error_percent, gain, kTolerance);
  EXPECT_NEAR(s.score.phase_lag_deg, lag, kTolerance);
  EXPECT_LE(gain, o.max_gain_error_percent + kTolerance);
  EXPECT_LE(lag, o.max_phase_lag_deg + kTolerance);
  DiscreteMeso tuned(s.params, 10000);
  const double noise = set.StandstillNoiseCountsPerS(tuned).maxCoeff();
  EXPECT_EQ(noise, s.score.standstill_noise_counts_per_s);
  EXPECT_LE(noise, o.max_standstill_noise_counts_per_s);
  EXPECT_DOUBLE_EQ(set.TuningObjective(tuned), s.score.objective_percent);

  const Json metrics = s.MetricsJson(o);
  EXPECT_EQ(metrics["velocity_gain_correction_hz"], kCutoffHz);
  EXPECT_NE(metrics["scored_velocity"].get<std::string>().find("20 Hz gain correction"),
            std::string::npos);
  EXPECT_NE(s.BriefReport().find("20 Hz gain correction"), std::string::npos);
  MesoTuneOptions raw = o;
  raw.evaluation.velocity_gain_correction_hz = 0;
  EXPECT_FALSE(s.MetricsJson(raw).contains("velocity_gain_correction_hz"));
  EXPECT_FALSE(s.MetricsJson(raw).contains("scored_velocity"));
  EXPECT_THROW(TuneMeso(raw, set), InputError);
  EvaluationOptions bad = Corrected();
  bad.velocity_gain_correction_hz = 3000;  // above rate / 4, the runtime loop's bound
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("velocity_gain_correction_hz"), std::string::npos);
}

// With the correction the default bounds leave the observer's pole pair lightly damped (the
// band bounds no longer hold it); the damping bound keeps every pole at or above it, checked on
// the roots of s³ + p1 s² + p2 s + p3 (verified as roots), and is named in the metrics only when
// set.
TEST(CorrectedTuning, ADampingBoundKeepsEveryPoleDampedAndIsRecorded) {
  const EvaluationSet set(Corrected());
  MesoTuneOptions o = LeanOptions(set);
  constexpr double kZeta = 0.7;
  auto min_damping = [](const MesoParams& p) {
    double zeta = 1.0;
    for (const C& l : observer::LinearizedPoles(p)) {
      const C d = l * l * l + p.p1 * l * l + p.p2 * l + p.p3;
      // Rounding: relative to the terms' size, 1e-12 leaves a factor ~1000 over double's.
      const double r = std::abs(l);
      EXPECT_LT(std::abs(d), 1e-12 * (r * r * r + p.p1 * r * r + p.p2 * r + p.p3)) << "not a root";
      zeta = std::min(zeta, -l.real() / std::abs(l));
    }
    return zeta;
  };
  const MesoTuneSummary free = TuneMeso(o, set);
  EXPECT_LT(min_damping(free.params), kZeta);  // the bound below is active
  EXPECT_FALSE(free.MetricsJson(o)["constraints"].contains("min_damping_ratio"));
  o.min_damping_ratio = kZeta;
  const MesoTuneSummary damped = TuneMeso(o, set);
  ASSERT_TRUE(damped.score.feasible);
  // COBYLA meets its constraints to rounding; the score's ratio is the roots' one.
  EXPECT_GE(min_damping(damped.params), kZeta - 1e-9);
  EXPECT_NEAR(damped.score.damping_ratio, min_damping(damped.params), 1e-12);
  EXPECT_LE(damped.score.gain_error_percent, o.max_gain_error_percent);
  const Json metrics = damped.MetricsJson(o);
  EXPECT_EQ(metrics["constraints"]["min_damping_ratio"], kZeta);
  EXPECT_EQ(metrics["min_pole_damping_ratio"], damped.score.damping_ratio);
  o.min_damping_ratio = 1.0;
  EXPECT_THROW(TuneMeso(o, set), InputError);
}

TEST(CorrectedCli, TheFlagReachesTheFileTheJsonAndBadValuesExitWith2) {
  const std::string dir = testing::MakeTempDir("meso_corrected_cli");
  const std::string out = dir + "/meso.json";
  const testing::CliResult t =
      testing::RunVsds({"meso", "tune", "--velocity-gain-correction-hz", "20",
                        "--global-evaluations", "200", "--local-evaluations", "60", "--out", out});
  ASSERT_EQ(t.exit_status, 0) << t.err;
  EXPECT_NE(t.out.find("Scored: the MESO velocity through the loop's 20 Hz gain correction"),
            std::string::npos)
      << t.out;
  const observer::MesoFile f = observer::ReadMesoFile(out);
  EXPECT_EQ(f.metrics["velocity_gain_correction_hz"], 20.0);
  const testing::CliResult e = testing::RunVsds(
      {"meso", "evaluate", "--meso", out, "--velocity-gain-correction-hz", "20", "--json"});
  ASSERT_EQ(e.exit_status, 0) << e.err;
  const Json j = ParseJson(e.out, "stdout");
  EXPECT_EQ(j["velocity_gain_correction_hz"], 20.0);
  // The evaluation of the tuned file reproduces the tuning's figures.
  EXPECT_DOUBLE_EQ(j["observers"][0]["tuning_objective_percent"].get<double>(),
                   f.metrics["tuning_objective_percent"].get<double>());
  const testing::CliResult raw = testing::RunVsds({"meso", "evaluate", "--meso", out, "--json"});
  ASSERT_EQ(raw.exit_status, 0) << raw.err;
  EXPECT_FALSE(ParseJson(raw.out, "stdout").contains("velocity_gain_correction_hz"));
  const testing::CliResult bad =
      testing::RunVsds({"meso", "evaluate", "--meso", out, "--velocity-gain-correction-hz", "-1"});
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("velocity_gain_correction_hz must be in [0, rate_hz / 4]"),
            std::string::npos)
      << bad.err;
}

}  // namespace
}  // namespace vsds::observer_tuning
