// Tests of the offline observer tooling: encoder model, test motions, metrics, the NLopt tuner and
// the `vsds meso` command.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <set>

#include "common/error.h"
#include "common/json_io.h"
#include "observer/filtered_derivative.h"
#include "observer/meso.h"
#include "observer/meso_file.h"
#include "observer_tuning/encoder.h"
#include "observer_tuning/evaluation.h"
#include "observer_tuning/motions.h"
#include "observer_tuning/tuner.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::observer_tuning {
namespace {

using observer::DiscreteMeso;
using observer::FilteredDerivative;
using observer::MesoParams;

TEST(Encoder, DefaultsAreTheRigAssumptionsAndQuantizeToTheNearestCount) {
  const EncoderOptions o;
  // 132 mm × 44/14 per motor revolution over 10 000 counts; 2π rad over 10 000 counts.
  EXPECT_NEAR(o.resolution()[0], 0.132 * 44.0 / 14.0 / 10000.0, 1e-18);
  EXPECT_NEAR(o.resolution()[0], 41.4857e-6, 1e-10);
  EXPECT_NEAR(o.resolution()[1], 2 * M_PI / 10000.0, 1e-18);
  EncoderModel enc(o, 1);
  const Eigen::Vector2d r = o.resolution();
  EXPECT_EQ(enc.Measure(Eigen::Vector2d(3.4 * r[0], -7.6 * r[1])),
            Eigen::Vector2d(3 * r[0], -8 * r[1]));
  std::string why;
  EncoderOptions bad;
  bad.counts_per_rev = -1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("counts_per_rev"), std::string::npos);
}

TEST(Motions, VelocitiesAreTheDerivativesOfThePositions) {
  const double rate = 10000;
  std::set<std::string> tuning, validation;
  for (const TestMotion& m : BuiltinMotions(rate)) {
    (m.tuning ? tuning : validation).insert(m.name);
    // Central difference: error h²/6 |q'''| ≤ (1e-4)²/6 · (2π·8)³ · 0.004 ≈ 9e-7 m/s for the
    // fastest tone; 1e-5 of the velocity scale leaves margin for the chirp's growing frequency.
    const double scale = m.v.cwiseAbs().maxCoeff();
    double worst = 0;
    for (int j = 1; j + 1 < m.samples(); ++j) {
      const Eigen::Vector2d fd = (m.q.col(j + 1) - m.q.col(j - 1)) * (rate / 2);
      worst = std::max(worst, (fd - m.v.col(j)).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-5 * scale) << m.name;
    EXPECT_GT(scale, 0.0) << m.name;
  }
  EXPECT_EQ(tuning, (std::set<std::string>{"multisine-a", "lco-a", "slow-a"}));
  EXPECT_EQ(validation, (std::set<std::string>{"multisine-b", "lco-b", "chirp", "slow-b"}));
}

TEST(Metrics, FitPhasorRecoversAmplitudeAndPhase) {
  const double rate = 10000, f = 2.5;
  Eigen::VectorXd x(30000);
  for (int j = 0; j < x.size(); ++j) x[j] = 0.3 + 1.7 * std::cos(2 * M_PI * f * j / rate - 0.4);
  const std::complex<double> a = FitPhasor(x, f, rate, 5000);
  EXPECT_NEAR(std::abs(a), 1.7, 1e-12);
  EXPECT_NEAR(std::arg(a), -0.4, 1e-12);
}

// The simulated phase lag and gain (sine through the discrete observer, phasor fit) agree with the
// analytic response of the discrete observer, and that with the continuous transfer function
// G(s) = (p2 s + p3) / (s³ + p1 s² + p2 s + p3) (velocity estimate over true velocity), which the
// first-order-hold discretization matches to O((ωT)²).
TEST(Metrics, SimulatedFrequencyResponseMatchesAnalyticDiscreteAndContinuous) {
  EvaluationOptions o;
  o.encoder.counts_per_rev = 1e13;  // no quantization to speak of
  const EvaluationSet set(o);
  const MesoParams p = HandTunedMesoGains();
  DiscreteMeso meso(p, o.rate_hz);
  const ObserverScore s = set.Score(meso, "meso", "");
  FilteredDerivative fd(0.004, o.rate_hz);
  const ObserverScore sfd = set.Score(fd, "fd", "");
  ASSERT_EQ(s.frequencies.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const double f = s.frequencies[i].frequency_hz;
    const std::complex<double> g = MesoVelocityResponse(p, o.rate_hz, f);
    const std::complex<double> jw(0, 2 * M_PI * f);
    const std::complex<double> gc =
        (p.p2 * jw + p.p3) / (jw * jw * jw + p.p1 * jw * jw + p.p2 * jw + p.p3);
    // The phasor fit after 1 s leaves the −4 rad/s mode at exp(−4) of its start: ~1e-3 deg.
    constexpr double kSimulationToleranceDeg = 5e-3;
    EXPECT_NEAR(s.frequencies[i].phase_lag_deg[0], -std::arg(g) * 180 / M_PI,
                kSimulationToleranceDeg);
    EXPECT_NEAR(s.frequencies[i].phase_lag_deg[1], -std::arg(g) * 180 / M_PI,
                kSimulationToleranceDeg);
    EXPECT_NEAR(s.frequencies[i].gain_error_percent[0], 100 * (std::abs(g) - 1), 5e-2);
    // Discrete vs continuous: (ωT)² ≈ 4e-6 rad relative.
    EXPECT_NEAR(std::arg(g), std::arg(gc), 1e-4);
    EXPECT_NEAR(std::abs(g), std::abs(gc), 1e-4);
    // Filtered derivative: analytic vs simulated, and vs the continuous 1/(jωτ + 1).
    const std::complex<double> gf = FilteredDerivativeResponse(0.004, o.rate_hz, f);
    EXPECT_NEAR(sfd.frequencies[i].phase_lag_deg[0], -std::arg(gf) * 180 / M_PI, 1e-3);
    EXPECT_NEAR(-std::arg(gf), std::atan(2 * M_PI * f * 0.004), 1e-3);
  }
  // Hand-tuned: 2.88° at 2 Hz (the value the README's table reports).
  EXPECT_NEAR(s.frequencies[0].phase_lag_deg[0], 2.877, 0.01);
}

// Encoder quantization hurts the filtered derivative far more than the MESO at low speed: on the
// slow-b motion (0.6 Hz, 1.5 mm: peak 136 counts/s, one count every ~70 samples at 10 kHz).
TEST(Metrics, QuantizationMakesTheFilteredDerivativeWorseThanMesoAtLowSpeed) {
  const double tau_s = 0.009;  // the best filtered derivative on the tuning motions (README)
  auto slow_b = [](const EvaluationSet& set) -> const PreparedMotion& {
    for (const PreparedMotion& m : set.motions()) {
      if (m.motion.name == "slow-b") return m;
    }
    throw std::runtime_error("slow-b missing");
  };
  EvaluationOptions coarse;  // the rig's default encoder
  EvaluationOptions fine;
  fine.encoder.counts_per_rev = 1e9;
  const EvaluationSet set_coarse(coarse), set_fine(fine);
  auto relative = [](observer::VelocityObserver& obs, const PreparedMotion& m) {
    DofErrors e[2];
    ScoreMotion(obs, m, e);
    return Eigen::Vector2d(e[0].relative_rms_percent(), e[1].relative_rms_percent());
  };
  FilteredDerivative fd(tau_s, 10000);
  DiscreteMeso meso(HandTunedMesoGains(), 10000);
  const Eigen::Vector2d fd_coarse = relative(fd, slow_b(set_coarse));
  const Eigen::Vector2d fd_fine = relative(fd, slow_b(set_fine));
  const Eigen::Vector2d meso_coarse = relative(meso, slow_b(set_coarse));
  // Measured: FD 32.1 % / 47.8 %, MESO 17.3 % / 38.3 % (plunge / pitch); FD without quantization
  // 3.4 % (its lag atan(ωτ) = 1.9° at 0.6 Hz).
  EXPECT_GT(fd_coarse[0], 1.6 * meso_coarse[0]);
  EXPECT_GT(fd_coarse[1], 1.15 * meso_coarse[1]);
  EXPECT_GT(fd_coarse[0], 25.0);
  EXPECT_LT(meso_coarse[0], 20.0);
  EXPECT_LT(fd_fine[0], 4.0);  // without quantization the filtered derivative is fine here
  EXPECT_GT(fd_coarse[0], 7.0 * fd_fine[0]);
}

// Position noise before quantization acts as dither: it raises the error of a fast filtered
// derivative (τ = 1 ms: noise passes almost undiminished), but lowers the MESO's error at low
// speed, where pure quantization gives a staircase that noise turns into an averageable signal
// (measured: hand-tuned MESO on slow-b 17.3 % → 9.3 % plunge with 0.5 counts of noise). Same seed →
// same readings.
TEST(Metrics, PositionNoiseIsDitherForMesoAndNoiseForTheFilteredDerivative) {
  EvaluationOptions clean, noisy;
  noisy.encoder.position_noise_counts = 0.5;
  const EvaluationSet a(clean), b(noisy), b2(noisy);
  auto motion = [](const EvaluationSet& set, const std::string& name) -> const PreparedMotion& {
    for (const PreparedMotion& m : set.motions()) {
      if (m.motion.name == name) return m;
    }
    throw std::runtime_error(name);
  };
  DiscreteMeso meso(HandTunedMesoGains(), 10000);
  FilteredDerivative fd(0.001, 10000);
  EXPECT_LT(ScoreDof(meso, motion(b, "slow-b"), 0).relative_rms_percent(),
            0.7 * ScoreDof(meso, motion(a, "slow-b"), 0).relative_rms_percent());
  EXPECT_GT(ScoreDof(fd, motion(b, "lco-a"), 0).rms_velocity_error,
            1.5 * ScoreDof(fd, motion(a, "lco-a"), 0).rms_velocity_error);
  EXPECT_EQ(b.TuningObjective(meso), b2.TuningObjective(meso));
}

// A lean budget (the full one is in the benchmark and the CLI): ~260 evaluations per run, about
// the fewest that find the velocity-gain bound's feasible region (at the box's p1 edge) for every
// seed tried.
MesoTuneOptions LeanOptions(uint64_t seed) {
  MesoTuneOptions o;
  o.global_evaluations = 200;
  o.local_evaluations = 60;
  o.seed = seed;
  return o;
}

TEST(Tuner, ReturnsAStableFeasibleObserverFromSeveralSeeds) {
  const EvaluationSet set{EvaluationOptions{}};
  DiscreteMeso hand(HandTunedMesoGains(), 10000);
  const double hand_objective = set.TuningObjective(hand);
  const MesoCandidateScore hand_score =
      ScoreMesoCandidate(HandTunedMesoGains(), LeanOptions(1), set);
  std::vector<double> objectives;
  for (uint64_t seed : {1u, 7u, 42u}) {
    const MesoTuneOptions o = LeanOptions(seed);
    const MesoTuneSummary s = TuneMeso(o, set);
    ASSERT_TRUE(s.run);
    EXPECT_TRUE(s.params.IsValid(nullptr)) << "seed " << seed;
    EXPECT_TRUE(s.score.feasible);
    // Stable with margin: every discrete pole inside |z| = exp(−min_decay T).
    const double radius = observer::DiscreteLinearizedPoles(s.params, 10000).cwiseAbs().maxCoeff();
    EXPECT_LT(radius, std::exp(-o.min_decay_rate_rad_s / 10000) + 1e-12) << "seed " << seed;
    EXPECT_LE(s.score.phase_lag_deg, o.max_phase_lag_deg);
    EXPECT_LE(s.score.standstill_noise_counts_per_s, o.max_standstill_noise_counts_per_s);
    // The reported objective is the set's objective of the returned gains.
    DiscreteMeso tuned(s.params, 10000);
    EXPECT_NEAR(set.TuningObjective(tuned), s.score.objective_percent, 1e-9);
    EXPECT_LE(s.score.gain_error_percent, o.max_gain_error_percent);
    // The hand-tuned gains meet neither band bound (2.9° lag at 2 Hz; tuner.h): the tuned ones
    // buy the band accuracy with more broadband error on the tuning motions (the mean objective
    // is ~30 % against the hand-tuned 14 %), which the virtual law's fidelity does not see
    // (data/designs/README.md measures it end to end).
    EXPECT_GT(hand_score.phase_lag_deg, o.max_phase_lag_deg);
    EXPECT_FALSE(hand_score.feasible);
    EXPECT_LT(s.score.objective_percent, 2.5 * hand_objective) << "seed " << seed;
    objectives.push_back(s.score.objective_percent);
  }
  // Different seeds land on the same optimum to within 10 % of the objective even with this
  // small budget (the full budget agrees to 0.1 %).
  const auto [lo, hi] = std::minmax_element(objectives.begin(), objectives.end());
  EXPECT_LT(*hi, 1.1 * *lo);
}

TEST(Tuner, IsDeterministicForASeedAndSupportsDirect) {
  const EvaluationSet set{EvaluationOptions{}};
  MesoTuneOptions o = LeanOptions(3);
  o.global_evaluations = 60;
  o.local_evaluations = 10;
  const MesoTuneSummary a = TuneMeso(o, set), b = TuneMeso(o, set);
  EXPECT_EQ(a.params.p1, b.params.p1);
  EXPECT_EQ(a.params.p2, b.params.p2);
  EXPECT_EQ(a.params.p3, b.params.p3);
  // The metrics the MESO file (and so the controller config and its content hash) carries.
  EXPECT_EQ(a.MetricsJson(o), b.MetricsJson(o));
  o.global_algorithm = GlobalAlgorithm::kDirect;
  // DIRECT's deterministic trisection does not land in the 0.5 % velocity-gain bound's narrow
  // feasible band (between the gain and the standstill-noise bounds) even with 400 evaluations;
  // CRS2 (the default) does with ~160. Checked here with a 2 % bound.
  o.max_gain_error_percent = 2.0;
  const MesoTuneSummary d = TuneMeso(o, set);
  EXPECT_EQ(d.global_algorithm, "DIRECT-L");
  EXPECT_TRUE(d.score.feasible);
  EXPECT_NE(d.FullReport().find("COBYLA"), std::string::npos);
  EXPECT_EQ(MesoTuneSummary{}.BriefReport(), "MESO tuning: not run");
}

// The conservative mode (README): no tuning motion worse than the hand-tuned gains. The result
// must satisfy it on every tuning motion and DOF, and beat the hand-tuned gains on the mean.
TEST(Tuner, NoWorseThanReferenceHoldsOnEveryTuningMotion) {
  const EvaluationSet set{EvaluationOptions{}};
  MesoTuneOptions o = LeanOptions(1);
  o.global_evaluations = 250;
  o.no_worse_than_reference = true;
  o.max_phase_lag_deg = 4.5;
  // The conservative mode gives up the band bounds: with the 0.5 % velocity-gain bound it is as
  // infeasible as with a 1° lag bound (below).
  o.max_gain_error_percent = 50;
  o.min_decay_rate_rad_s = 1.0;
  const MesoTuneSummary s = TuneMeso(o, set);
  DiscreteMeso tuned(s.params, 10000), hand(HandTunedMesoGains(), 10000);
  const std::vector<double> et = set.TuningErrors(tuned), eh = set.TuningErrors(hand);
  ASSERT_EQ(et.size(), 6u);
  for (size_t i = 0; i < et.size(); ++i) EXPECT_LE(et[i], eh[i] * (1 + 1e-12)) << i;
  EXPECT_LE(s.score.reference_ratio_max, 1.0);
  EXPECT_LT(s.score.objective_percent, set.TuningObjective(hand));
  // The same bounds without the reference constraint are infeasible at a 1° lag bound: the
  // documented trade-off (message names the constraint).
  o.max_phase_lag_deg = 1.0;
  o.global_evaluations = 60;
  o.local_evaluations = 10;
  try {
    TuneMeso(o, set);
    ADD_FAILURE() << "expected infeasible";
  } catch (const ComputationError& e) {
    EXPECT_NE(std::string(e.what()).find("no tuning motion worse than the reference"),
              std::string::npos);
  }
}

// The velocity gain bound (tuner.h): the tuned gains meet it, the score's gain error is the
// linearized observer's closed form |(p2 s + p3) / (s³ + p1 s² + p2 s + p3)| − 1 (continuous; the
// exact discretization at 10 kHz differs from it by O((ωT)²) ~ 1e-6 relative at 3 Hz, far below
// the 1e-3 percentage points allowed), and the default tuning's gains without the bound (the
// demo's earlier ones, 1.3 % high at 2 Hz) score as infeasible.
TEST(Tuner, VelocityGainErrorBoundHoldsAndMatchesTheClosedForm) {
  const EvaluationSet set{EvaluationOptions{}};
  MesoTuneOptions o = LeanOptions(1);
  const MesoTuneSummary s = TuneMeso(o, set);
  EXPECT_LE(s.score.gain_error_percent, o.max_gain_error_percent * (1 + 1e-9));
  auto closed_form = [](const MesoParams& p) {
    double worst = 0;
    for (double f : {2.0, 2.5, 3.0}) {
      const std::complex<double> jw(0, 2 * M_PI * f);
      const std::complex<double> h =
          (p.p2 * jw + p.p3) / (jw * jw * jw + p.p1 * jw * jw + p.p2 * jw + p.p3);
      worst = std::max(worst, 100 * std::abs(std::abs(h) - 1));
    }
    return worst;
  };
  EXPECT_NEAR(s.score.gain_error_percent, closed_form(s.params), 1e-3);
  const MesoParams unbounded{10000, 431926.3, 1.18538e8};
  const MesoCandidateScore u = ScoreMesoCandidate(unbounded, o, set);
  EXPECT_NEAR(u.gain_error_percent, closed_form(unbounded), 1e-3);
  EXPECT_GT(u.gain_error_percent, 2.5);  // 1 + p1 ω² / p3 at 3 Hz: +3.0 %
  EXPECT_FALSE(u.feasible);
  o.max_gain_error_percent = 0;
  EXPECT_THROW(TuneMeso(o, set), InputError);
}

TEST(Tuner, ReportsInfeasibleBoundsAndInvalidOptions) {
  const EvaluationSet set{EvaluationOptions{}};
  MesoTuneOptions o = LeanOptions(1);
  o.global_evaluations = 30;
  o.local_evaluations = 10;
  o.max_standstill_noise_counts_per_s = 0.01;  // below any observer's toggling response
  try {
    TuneMeso(o, set);
    FAIL() << "accepted infeasible bounds";
  } catch (const ComputationError& e) {
    EXPECT_NE(std::string(e.what()).find("standstill noise <= 0.01"), std::string::npos)
        << e.what();
  }
  o = LeanOptions(1);
  o.max_phase_lag_deg = -1;
  EXPECT_THROW(TuneMeso(o, set), InputError);
}

// ---- the CLI ----
TEST(MesoCli, TuneWritesAFileThatEvaluateAndLoadMesoFileAccept) {
  const std::string dir = testing::MakeTempDir("meso_cli");
  const std::string out = dir + "/meso.json";
  // The default budget (~1000 evaluations, ~3 s): smaller ones do not find the velocity-gain
  // bound's feasible region for every seed (seed 2 needs more than 260).
  const testing::CliResult t = testing::RunVsds({"meso", "tune", "--seed", "2", "--out", out});
  ASSERT_EQ(t.exit_status, 0) << t.err;
  EXPECT_NE(t.out.find("MESO tuning: p1="), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("filtered deriv."), std::string::npos);
  const observer::MesoFile f = observer::ReadMesoFile(out);
  EXPECT_TRUE(f.params.IsValid(nullptr));
  EXPECT_EQ(f.rate_hz, 10000);
  EXPECT_TRUE(f.metrics.contains("tuning_objective_percent"));
  EXPECT_TRUE(f.metrics.contains("comparison"));
  EXPECT_EQ(f.metrics["optimizer"]["seed"], 2);

  const testing::CliResult e = testing::RunVsds({"meso", "evaluate", "--meso", out, "--json"});
  ASSERT_EQ(e.exit_status, 0) << e.err;
  const Json j = ParseJson(e.out, "stdout");
  ASSERT_EQ(j["observers"].size(), 4u);
  EXPECT_EQ(j["observers"][1]["observer"], "MESO hand-tuned");
  EXPECT_EQ(j["observers"][0]["motions"].size(), 7u);
}

TEST(MesoCli, BadUsageAndInputExitWithStatus2) {
  const std::string dir = testing::MakeTempDir("meso_cli_bad");
  auto expect2 = [](const std::vector<std::string>& args, const std::string& fragment) {
    const testing::CliResult r = testing::RunVsds(args);
    EXPECT_EQ(r.exit_status, 2) << r.out << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
  };
  expect2({"meso", "evaluate"}, "give --meso FILE or --p1 --p2 --p3");
  expect2({"meso", "evaluate", "--p1", "90"}, "requires");
  expect2({"meso", "evaluate", "--meso", dir + "/missing.json"}, "missing.json");
  expect2({"meso", "evaluate", "--p1", "1", "--p2", "1", "--p3", "5"}, "p1·p2 must exceed p3");
  expect2(
      {"meso", "evaluate", "--p1", "90", "--p2", "2e4", "--p3", "8e4", "--counts-per-rev", "-5"},
      "counts_per_rev");
  expect2({"meso", "tune"}, "--out");
  testing::WriteTextFile(dir + "/log.csv",
                         "# a log\nt,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s\n"
                         "0,0,0,0,0\n0.0001,0,0,0,0\n0.0003,0,0,0,0\n");
  expect2(
      {"meso", "evaluate", "--p1", "90", "--p2", "2e4", "--p3", "8e4", "--log", dir + "/log.csv"},
      "log.csv: line 5: sampling is not uniform");
  testing::WriteTextFile(dir + "/log2.csv", "t,h_m,alpha_rad\n0,0,0\n");
  expect2(
      {"meso", "evaluate", "--p1", "90", "--p2", "2e4", "--p3", "8e4", "--log", dir + "/log2.csv"},
      "log2.csv: line 1: header lacks the required column 'h_dot_m_s'");
}

TEST(MesoCli, EvaluatesALogWithTrueVelocity) {
  const std::string dir = testing::MakeTempDir("meso_cli_log");
  std::ofstream csv(dir + "/lco.csv");
  csv << "# rate: 10000\nt,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s,extra\n";
  csv.precision(12);
  for (int j = 0; j < 20000; ++j) {
    const double t = j / 1e4, w = 2 * M_PI * 2.6;
    csv << t << "," << 0.015 * std::sin(w * t) << "," << 0.1 * std::cos(w * t) << ","
        << 0.015 * w * std::cos(w * t) << "," << -0.1 * w * std::sin(w * t) << ",7\n";
  }
  csv.close();
  const testing::CliResult r =
      testing::RunVsds({"meso", "evaluate", "--p1", "90", "--p2", "2e4", "--p3", "8e4", "--log",
                        dir + "/lco.csv", "--json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json j = ParseJson(r.out, "stdout");
  const Json& motions = j["observers"][0]["motions"];
  ASSERT_EQ(motions.size(), 8u);
  EXPECT_EQ(motions[7]["motion"], "log");
  // A 2.6 Hz sine: the hand-tuned MESO's relative RMS error is its gain/phase error there (~7 %).
  EXPECT_LT(motions[7]["plunge"]["relative_rms_percent"].get<double>(), 12.0);
  EXPECT_GT(motions[7]["plunge"]["relative_rms_percent"].get<double>(), 2.0);
}

}  // namespace
}  // namespace vsds::observer_tuning
