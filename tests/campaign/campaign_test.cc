// The campaign tools checked against something independent: the modal fit and the onset against
// the linear eigenvalues of `vsds flutter` (ideal springs), `vsds fidelity` against laws known
// exactly (the ideal rig) and a deliberately mis-scaled law, and the thread pool against itself.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "analysis/flutter.h"
#include "campaign/fidelity.h"
#include "campaign/parallel.h"
#include "campaign/sweep.h"
#include "common/error.h"
#include "common/json_io.h"
#include "sim/scenario.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::campaign {
namespace {

std::string Scenario(const char* name) {
  return vsds::testing::SourceDir() + "/data/scenarios/" + name + ".json";
}

class Campaign : public ::testing::Test {
 protected:
  // The demo's fidelity design (reports/demo: models identified from the simulated rig's chirps,
  // the tuned MESO, data/designs/fidelity.json's weights and requirement; its paths are relative
  // to the design file), synthesized by this build.
  static void SetUpTestSuite() {
    dir_ = vsds::testing::MakeTempDir("campaign");
    config_ = dir_ + "/controller.json";
    const auto r = vsds::testing::RunVsds(
        {"synthesize", "--design",
         vsds::testing::SourceDir() + "/reports/demo/design_fidelity.json", "--out", config_});
    ASSERT_EQ(r.exit_status, 0) << r.err;
  }
  static SweepOptions Options(const std::string& tag) {
    SweepOptions o;
    o.config_path = config_;
    o.scenario_path = Scenario("case1");
    o.out_dir = vsds::testing::MakeTempDir(tag);
    o.jobs = 2;
    return o;
  }
  // A scenario file: case 1 at `airspeed` with its laws scaled (stiffness k, damping c).
  static std::string ScaledScenario(const std::string& name, double airspeed, double k, double c) {
    Json s = ReadJsonFile(Scenario("case1"));
    s["airspeed_mps"] = airspeed;
    for (const char* dof : {"plunge", "pitch"}) {
      Json& law = s["virtual"][dof];
      for (Json& ki : law["stiffness_poly"]) ki = ki.get<double>() * k;
      law["damping"] = law["damping"].get<double>() * c;
    }
    const std::string path = dir_ + "/" + name + ".json";
    vsds::testing::WriteTextFile(path, s.dump());
    return path;
  }
  // The run's log; its summary is beside it as NAME.summary.json.
  static std::string Run(const std::string& scenario, const std::string& rig, double duration_s,
                         const std::string& name) {
    const std::string log = dir_ + "/" + name + ".csv";
    const auto r =
        vsds::testing::RunVsds({"run", "--config", config_, "--scenario", scenario, "--rig", rig,
                                "--duration", std::to_string(duration_s), "--log", log, "--summary",
                                dir_ + "/" + name + ".summary.json"});
    EXPECT_EQ(r.exit_status, 0) << r.err;
    return log;
  }
  static std::string dir_, config_;
};
std::string Campaign::dir_, Campaign::config_;

TEST(ParseAirspeeds, RangesListsAndRefusals) {
  const std::vector<double> r = ParseAirspeeds("12:0.5:14", "--airspeeds");
  ASSERT_EQ(r.size(), 5u);
  EXPECT_DOUBLE_EQ(r.back(), 14.0);
  EXPECT_EQ(ParseAirspeeds("15,13,14.5", "--airspeeds"), (std::vector<double>{13, 14.5, 15}));
  for (const char* bad : {"", "12:0:14", "14:0.5:12", "12:x:14", "13,13", "-1,2", "1:2", "a"}) {
    EXPECT_THROW(ParseAirspeeds(bad, "--airspeeds"), InputError) << bad;
  }
}

TEST(RunParallel, SlotsIndependentOfWorkersAndLowestErrorRethrown) {
  for (int jobs : {1, 2, 5}) {
    std::vector<int> out(37, -1);
    RunParallel(out.size(), jobs, [&](size_t i) { out[i] = static_cast<int>(i * i); });
    for (size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i], static_cast<int>(i * i));
    try {
      RunParallel(10, jobs, [](size_t i) {
        if (i == 3 || i == 7) throw InputError("task " + std::to_string(i));
      });
      ADD_FAILURE() << "no exception";
    } catch (const InputError& e) {
      EXPECT_STREQ(e.what(), "task 3");
    }
  }
}

TEST(TapSeed, TheFirstTapIsTheSweepSeedAndTheOthersAreDistinct) {
  EXPECT_EQ(TapSeed(7, 0), 7u);
  std::vector<uint64_t> seeds;
  for (uint64_t base : {1ull, 2ull}) {
    for (int k = 0; k < kMaxTaps; ++k) seeds.push_back(TapSeed(base, k));
  }
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::adjacent_find(seeds.begin(), seeds.end()), seeds.end());
  EXPECT_EQ(TapSeed(1, 5), TapSeed(1, 5));
}

// The ratio's standard error is the first-order propagation of the two means' (by hand:
// 1.0/2.0 = 0.5, u = 0.5 sqrt((0.03/1)^2 + (0.08/2)^2) = 0.5 * 0.05).
TEST(RatioOfEnsembles, PropagatesBothStandardErrors) {
  EnsembleFigures a, b;
  a.frequency_hz = 1.0;
  a.frequency_standard_error_hz = 0.03;
  b.frequency_hz = 2.0;
  b.frequency_standard_error_hz = 0.08;
  a.damping_ratio = 0.1;
  a.damping_standard_error = 0.002;
  b.damping_ratio = 0.1;  // the ideal springs': standard error 0
  const EnsembleRatio r = RatioOfEnsembles(a, b);
  EXPECT_DOUBLE_EQ(r.frequency, 0.5);
  EXPECT_NEAR(r.frequency_standard_error, 0.025, 1e-15);
  EXPECT_DOUBLE_EQ(r.damping, 1.0);
  EXPECT_NEAR(r.damping_standard_error, 0.02, 1e-15);
}

// Ideal springs below and above flutter: the free-decay fit of the flutter mode against the
// linearized airfoil's eigenvalue at the same airspeed, and the bisected onset against
// `vsds flutter`'s linear boundary.
TEST_F(Campaign, IdealRigModalFitAndOnsetMatchTheFlutterEigenvalues) {
  SweepOptions o = Options("sweep_ideal");
  o.rig = "ideal";
  o.airspeeds = {12.0, 13.5, 14.5};
  const SweepResult r = RunSweep(o, nullptr);
  const analysis::FlutterResult f =
      analysis::FindFlutterBoundary(sim::LoadScenario(Scenario("case1")), {});
  ASSERT_TRUE(f.found);
  EXPECT_NEAR(r.linear_flutter_speed_mps, f.flutter_speed_mps, 1e-9);
  int fitted = 0;
  for (const SweepPoint& p : r.points) {
    if (p.bisection || p.airspeed_mps > 14) continue;
    ASSERT_TRUE(p.fit.ok) << p.airspeed_mps << ": " << p.fit.failure;
    ASSERT_GE(p.fit_flutter_mode, 0);
    const ModeEstimate& m = p.fit.modes[p.fit_flutter_mode];
    const ModeEstimate& l = p.linear.modes[p.linear.flutter_mode];
    // The tap (32 pitch counts, α0 = 0.020 rad: SweepOptions::tap_counts) meets the cubic pitch
    // law k(α) = 0.3 + 30 α²: 3/4 · 30 α0² / 0.3 = 3 % stiffer at the tap, less as it decays,
    // so the nonlinear decay runs a few tenths of a % faster in frequency and a few % off in
    // damping than the linearization. Measured: +0.08 / +0.19 % and +0.1 / +1.4 % at 12 / 13.5
    // m/s (the scenario's 16-count tap: +0.02 / +0.05 % and +0.03 / +0.4 %).
    EXPECT_NEAR(m.frequency_hz / l.frequency_hz, 1.0, 3e-3) << p.airspeed_mps;
    EXPECT_NEAR(m.damping_ratio / l.damping_ratio, 1.0, 0.03) << p.airspeed_mps;
    // The covariance is that of a noise-free record: tiny, but there.
    EXPECT_TRUE(p.fit.covariance_ok);
    EXPECT_LT(m.damping_std, 1e-3);
    // The ideal springs ignore the seed: the ensemble is the grid run's tap, standard error 0,
    // so the linear prediction is met within the tap's nonlinearity bounds above alone. (Its
    // refit over the 30 s tap record is the same fit: the noise-free decay reaches the window's
    // relative floor well inside it.)
    ASSERT_TRUE(p.figures.ensemble);
    const EnsembleFigures& e = *p.figures.ensemble;
    EXPECT_TRUE(e.deterministic);
    EXPECT_EQ(e.taps, o.taps);
    EXPECT_EQ(e.fitted, o.taps);
    EXPECT_EQ(p.taps.size(), 1u);
    EXPECT_EQ(e.frequency_hz, m.frequency_hz);
    EXPECT_EQ(e.damping_ratio, m.damping_ratio);
    EXPECT_EQ(e.frequency_standard_error_hz, 0.0);
    EXPECT_EQ(e.damping_standard_error, 0.0);
    EXPECT_NEAR(e.frequency_hz / l.frequency_hz, 1.0, 3e-3 + 3 * e.frequency_standard_error_hz);
    ++fitted;
  }
  EXPECT_EQ(fitted, 2);
  ASSERT_EQ(r.rigs.size(), 1u);
  const RigSweep& s = r.rigs[0];
  ASSERT_TRUE(s.bisection.found) << s.bisection.note;
  // 0.2 %: the bisection's bracket (0.1 %) plus the sustained-oscillation criterion's ambiguous
  // band over a 60 s run (about ±0.06 % around the Hopf point, sweep.h max_decay). Measured
  // +0.04 %.
  EXPECT_NEAR(s.bisection.speed_mps / f.flutter_speed_mps, 1.0, 2e-3);
  EXPECT_LE(
      (s.bisection.bracket_high_mps - s.bisection.bracket_low_mps) / s.bisection.bracket_low_mps,
      o.bisection_relative_tolerance);
  // The damping extrapolation: a straight line through the three highest subcritical points,
  // which lie within 0.5 % of the onset after the bisection. 0.5 %: the line's curvature error
  // over that span. Measured +0.08 %.
  ASSERT_TRUE(s.extrapolation.found) << s.extrapolation.note;
  EXPECT_NEAR(s.extrapolation.speed_mps / f.flutter_speed_mps, 1.0, 5e-3);
}

// Issue 15: the tap sized to the encoders (SweepOptions::tap_counts). The written scenario's tap
// is 32 pitch counts of the default rig (the scenario's 0.01 rad is 16). With it, the 8-tap
// ensemble of the corrected, feedforward controller at 0.8 x case 1's onset measures the flutter
// mode within the bands of the ideal springs' (damping 10 %, frequency 1 %, on the
// ensemble's mean), and every tap's frequency is within 2.5 % and its damping within 25 % (one
// tap's damping scatters by about 5 % from seed to seed, its frequency by about 0.7 % with the
// ripple-band design: the demo's 8-tap standard error at 0.8 x is 0.24 %; the bounds are about
// five and three and a half of those; one tap here fits 1.011x the frequency). With the
// scenario's 16-count tap (the old sweep, tap_counts 0) one of the same taps fits 2.37x the
// damping and another 0.94x the frequency: the decay falls below one plunge and one pitch count
// within ~1.3 s, where the realized spring is the encoders' staircase, not the law
// (reports/bench/tap_resolution.md).
TEST_F(Campaign, AnEncoderSizedTapMeasuresTheFlutterModeOnTheDefaultRig) {
  SweepOptions o = Options("sweep_tap_counts");
  // The demo's fidelity controller: the velocity gain correction of data/designs/fidelity.json and
  // the friction feedforward of the demo's `vsds friction` estimate (issue 15's "both").
  o.config_path = vsds::testing::SourceDir() + "/reports/demo/controller_fidelity_friction.json";
  o.airspeeds = {11.1865};  // 0.8 x the linear onset
  o.bisect = false;
  o.duration_s = 30.0;
  const SweepResult r = RunSweep(o, nullptr);
  const Json tap = ReadJsonFile(o.out_dir + "/scenarios/case1_sim_11.18650.json")["initial"];
  const double pitch_count = 2 * M_PI / 10000;  // data/rig/default.json: direct drive, 10 000
  EXPECT_NEAR(tap["alpha_rad"].get<double>() / pitch_count, o.tap_counts, 1e-9);
  EXPECT_EQ(tap["h_m"].get<double>(), 0.0);
  ASSERT_EQ(r.points.size(), 2u);  // sim, then ideal
  ASSERT_TRUE(r.points[1].figures.flutter_mode);
  const FlutterModeFigures ideal = *r.points[1].figures.flutter_mode;
  ASSERT_EQ(r.points[0].taps.size(), 8u);
  for (const TapFit& t : r.points[0].taps) {
    ASSERT_TRUE(t.flutter_mode) << t.seed << ": " << t.failure;
    EXPECT_NEAR(t.flutter_mode->damping_ratio / ideal.damping_ratio, 1.0, 0.25) << t.seed;
    EXPECT_NEAR(t.flutter_mode->frequency_hz / ideal.frequency_hz, 1.0, 0.025) << t.seed;
  }
  ASSERT_TRUE(r.points[0].figures.ensemble);
  const EnsembleFigures& e = *r.points[0].figures.ensemble;
  EXPECT_EQ(e.fitted, 8);
  EXPECT_NEAR(e.damping_ratio / ideal.damping_ratio, 1.0, 0.10);
  EXPECT_NEAR(e.frequency_hz / ideal.frequency_hz, 1.0, 0.01);
}

// Identical results for any number of workers (the simulated rig's noise and the tap ensemble
// included: each tap's seed is fixed by its index, not by the worker that runs it).
TEST_F(Campaign, JobsDoNotChangeTheResult) {
  std::string dumps[2];
  for (int jobs : {1, 2}) {
    SweepOptions o = Options("sweep_jobs" + std::to_string(jobs));
    o.airspeeds = {13.0, 15.0};
    o.duration_s = 4.0;
    o.bisect = false;
    o.taps = 3;
    o.jobs = jobs;
    const SweepResult r = RunSweep(o, nullptr);
    EXPECT_EQ(r.points.size(), 4u);  // sim and ideal at both airspeeds
    // 13 m/s decays: three taps on the simulated rig, with their own seeds.
    ASSERT_EQ(r.points[0].taps.size(), 3u);
    EXPECT_EQ(r.points[0].taps[2].seed, TapSeed(o.seed, 2));
    ASSERT_TRUE(r.points[0].taps[1].flutter_mode && r.points[0].taps[2].flutter_mode);
    EXPECT_NE(r.points[0].taps[1].flutter_mode->damping_ratio,
              r.points[0].taps[2].flutter_mode->damping_ratio);
    dumps[jobs - 1] = SweepToJson(o, r).dump();
    EXPECT_EQ(dumps[jobs - 1], ReadJsonFile(o.out_dir + "/sweep.json").dump());
  }
  EXPECT_EQ(dumps[0], dumps[1]);
}

// Each onset chain is the bisection that a sweep with the chain's seed makes: the chain re-runs
// the grid's bracket ends with its seed (the runs that sweep's grid makes) and bisects the same
// way, so a second code path, the plain sweep, must give the same speed bit for bit. The ensemble
// is the chains' mean and standard error; the ideal springs ignore the seed: one chain, no spread.
TEST_F(Campaign, OnsetChainsAreTheBisectionsOfTheirOwnSeeds) {
  SweepOptions o = Options("sweep_onset_seeds");
  o.airspeeds = {13.5, 14.6};  // case 1: 0.965 and 1.044 x the linear onset
  o.duration_s = 12.0;
  o.taps = 1;
  o.bisection_relative_tolerance = 5e-3;
  o.onset_seeds = 3;
  const SweepResult r = RunSweep(o, nullptr);
  ASSERT_EQ(r.rigs.size(), 2u);
  const RigSweep& sim = r.rigs[0];
  const RigSweep& ideal = r.rigs[1];
  ASSERT_TRUE(ideal.bisection.found) << ideal.bisection.note;
  ASSERT_EQ(ideal.onset_ensemble.chains.size(), 1u);
  EXPECT_TRUE(ideal.onset_ensemble.deterministic);
  EXPECT_EQ(ideal.onset_ensemble.mean_mps, ideal.bisection.speed_mps);
  EXPECT_EQ(ideal.onset_ensemble.standard_error_mps, 0.0);

  const OnsetEnsemble& e = sim.onset_ensemble;
  ASSERT_EQ(e.chains.size(), 3u);
  EXPECT_FALSE(e.deterministic);
  EXPECT_EQ(e.chains[0].seed, o.seed);
  EXPECT_EQ(e.chains[0].bisection.speed_mps, sim.bisection.speed_mps);
  EXPECT_EQ(e.chains[0].bisection.runs, sim.bisection.runs);
  std::vector<double> found;
  for (size_t j = 0; j < e.chains.size(); ++j) {
    const OnsetEstimate& b = e.chains[j].bisection;
    if (b.found) found.push_back(b.speed_mps);
    if (j == 0) continue;
    SweepOptions q = o;
    q.seed = TapSeed(o.seed, static_cast<int>(j));
    EXPECT_EQ(e.chains[j].seed, q.seed);
    q.onset_seeds = 1;
    q.with_ideal = false;
    q.out_dir = vsds::testing::MakeTempDir("sweep_onset_seed" + std::to_string(j));
    const RigSweep one = RunSweep(q, nullptr).rigs[0];
    const OnsetEstimate& alone = one.bisection;
    // With one seed the ensemble is that one chain, the bisection itself.
    ASSERT_EQ(one.onset_ensemble.chains.size(), 1u);
    EXPECT_EQ(one.onset_ensemble.chains[0].bisection.speed_mps, alone.speed_mps);
    EXPECT_EQ(b.found, alone.found) << b.note << " / " << alone.note;
    if (!b.found || !alone.found) continue;
    EXPECT_EQ(b.speed_mps, alone.speed_mps) << "chain " << j;
    EXPECT_EQ(b.runs, alone.runs + 2) << "chain " << j;  // + the bracket's two ends
  }
  ASSERT_EQ(e.found, static_cast<int>(found.size()));
  ASSERT_GE(found.size(), 2u);
  double mean = 0, ss = 0;
  for (double v : found) mean += v / double(found.size());
  for (double v : found) ss += (v - mean) * (v - mean);
  EXPECT_NEAR(e.mean_mps, mean, 1e-12);
  EXPECT_NEAR(e.scatter_mps, std::sqrt(ss / double(found.size() - 1)), 1e-12);
  EXPECT_NEAR(e.standard_error_mps, e.scatter_mps / std::sqrt(double(found.size())), 1e-12);
  // The JSON carries every chain and the figures.
  const Json j = ReadJsonFile(o.out_dir + "/sweep.json");
  const Json& je = j["rigs"][0]["onset"]["ensemble"];
  EXPECT_EQ(je["chains"].size(), 3u);
  EXPECT_EQ(je["mean_mps"].get<double>(), e.mean_mps);
  EXPECT_EQ(j["method"]["onset_seeds"].get<int>(), 3);
}

// The ensemble's standard error on a seeded rig, checked by independent repetition: two
// ensembles from different sweep seeds (disjoint taps) estimate the same mode, so their means
// differ by a normal deviate of standard deviation sqrt(se1^2 + se2^2). 4 of those: a false
// failure once in ~16 000 per figure if the standard error is right; a standard error several
// times too small (scatter / taps instead of / sqrt(taps), or taps sharing one seed) fails.
// Also the ensemble is what its taps say: mean and sample standard deviation of their fits.
TEST_F(Campaign, EnsembleMeansOfIndependentSeedsAgreeWithinTheirStandardErrors) {
  EnsembleFigures e[2];
  for (int k = 0; k < 2; ++k) {
    SweepOptions o = Options("sweep_ensemble" + std::to_string(k));
    o.airspeeds = {12.58};  // 0.9 x the linear onset
    o.duration_s = 20.0;
    o.bisect = false;
    o.with_ideal = false;
    o.seed = 1 + 1000 * k;
    const SweepResult r = RunSweep(o, nullptr);
    ASSERT_EQ(r.points.size(), 1u);
    const SweepPoint& p = r.points[0];
    ASSERT_TRUE(p.figures.ensemble);
    e[k] = *p.figures.ensemble;
    EXPECT_FALSE(e[k].deterministic);
    ASSERT_EQ(e[k].fitted, o.taps);
    double sum = 0, ss = 0;
    for (const TapFit& t : p.taps) sum += t.flutter_mode->damping_ratio;
    for (const TapFit& t : p.taps) {
      ss += std::pow(t.flutter_mode->damping_ratio - sum / o.taps, 2);
    }
    EXPECT_NEAR(e[k].damping_ratio, sum / o.taps, 1e-12);
    EXPECT_NEAR(e[k].damping_standard_error, std::sqrt(ss / (o.taps - 1) / o.taps), 1e-12);
    EXPECT_GT(e[k].damping_standard_error, 0.0);
  }
  EXPECT_NEAR(e[0].frequency_hz, e[1].frequency_hz,
              4 * std::hypot(e[0].frequency_standard_error_hz, e[1].frequency_standard_error_hz));
  EXPECT_NEAR(e[0].damping_ratio, e[1].damping_ratio,
              4 * std::hypot(e[0].damping_standard_error, e[1].damping_standard_error));
}

// The ideal rig realizes its law exactly: identified = commanded (rounding), also for a law
// scaled k x0.9, c x1.2 identified against the unscaled one (error -10 % / +20 %).
TEST_F(Campaign, FidelityOnTheIdealRigIsExact) {
  const std::string nominal =
      Run(ScaledScenario("ideal_nominal", 17.2, 1.0, 1.0), "ideal", 8.0, "ideal_nominal");
  const std::string scaled = ScaledScenario("ideal_scaled", 17.2, 0.9, 1.2);
  const std::string scaled_log = Run(scaled, "ideal", 8.0, "ideal_scaled");
  FidelityOptions fo;
  fo.log_path = nominal;
  const FidelityReport a = IdentifyRealizedSprings(fo);
  fo.log_path = scaled_log;
  fo.scenario_path = Scenario("case1");  // the unscaled law as the "commanded" one
  const FidelityReport b = IdentifyRealizedSprings(fo);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NE(a.state_source.find("true state"), std::string::npos);
    // 1e-6 %: the regression on an exact law leaves only rounding (measured ~1e-12 %).
    for (double e : a.dofs[i].stiffness_error_percent) EXPECT_NEAR(e, 0.0, 1e-6);
    EXPECT_NEAR(a.dofs[i].damping_error_percent, 0.0, 1e-6);
    // The ideal rig's force is the law on the true state: no tracking error at all.
    EXPECT_NEAR(a.dofs[i].tracking.total, 0.0, 1e-6);
    EXPECT_NEAR(a.dofs[i].tracking.sensor, 0.0, 1e-6);
    EXPECT_NEAR(a.dofs[i].tracking.total_in_band, 0.0, 1e-6);
    EXPECT_EQ(a.dofs[i].tracking.band_hz, fo.tracking_band_hz);
    EXPECT_NEAR(a.dofs[i].displacement_to_force_phase_deg, a.dofs[i].law_phase_deg, 1e-6);
    // A held higher term stays at the unscaled law's value, 1/0.9 of what the rig realized; its
    // share of the force (< FidelityOptions::min_term_share) then leaks into k0: measured 0.007
    // percentage points on the plunge (cubic share 0.06 %).
    EXPECT_NEAR(b.dofs[i].stiffness_error_percent[0], -10.0,
                b.dofs[i].held_terms.empty() ? 1e-6 : 0.05);
    EXPECT_NEAR(b.dofs[i].damping_error_percent, 20.0, 1e-6);
  }
  // The pitch cubic carries a third of the torque at these amplitudes: identified, not held.
  EXPECT_TRUE(a.dofs[1].held_terms.empty());
  EXPECT_EQ(a.dofs[1].terms, (std::vector<int>{0, 2}));
}

// The simulated rig with a law mis-scaled on purpose (k x0.9, c x1.2 through the scenario, which
// the rig tracks) under the fidelity design (the suite's config): the tool sees the scaling, and
// the rig realizes it. Measured against the scaled law: dampings +0.20 % (plunge) / +0.22 %
// (pitch), stiffnesses +0.69 % / +0.34 %. What is left is the force loop's leak, |S| times the
// carriage's inertia force (the plunge k0 came out +1.3 % when the plunge loop had the pitch's
// |S|, +5.2 % under tuned.json's loops). Held within 1 %, the figure, far from the
// -10 % / +20 % of the unscaled law.
TEST_F(Campaign, FidelityRecoversAMisScaledLawOnTheSimulatedRig) {
  const std::string scaled = ScaledScenario("sim_scaled", 17.2, 0.9, 1.2);
  FidelityOptions fo;
  fo.log_path = Run(scaled, "sim", 20.0, "sim_scaled");
  const FidelityReport r = IdentifyRealizedSprings(fo);
  for (int i = 0; i < 2; ++i) {
    const DofFidelity& d = r.dofs[i];
    EXPECT_NEAR(d.damping_error_percent, 0.0, 1.0) << d.dof;
    // The budget's total is the run summary's tracking NRMSE, computed by the runtime from the
    // same samples (the law fully on after the ramp); 0.5 %: the ramp's end rounded to a period.
    const double summary_nrmse =
        ReadJsonFile(dir_ + "/sim_scaled.summary.json")["dofs"][d.dof]["tracking_nrmse_percent"]
            .get<double>();
    EXPECT_NEAR(d.tracking.total, summary_nrmse, 5e-3 * summary_nrmse) << d.dof;
    // Its parts: the law on the loop's estimate, the loop, and the transducer (the sim knows
    // the true force), each below the total's own size plus the other's (the triangle).
    EXPECT_GT(d.tracking.observer, 0.0);
    EXPECT_LE(d.tracking.total, d.tracking.observer + d.tracking.loop + 1e-9);
    EXPECT_TRUE(std::isfinite(d.tracking.sensor));
    // The in-band part is a part of the whole: at most it, up to the few % of samples the
    // transform's length leaves out (SplitAtFrequency).
    EXPECT_GE(d.tracking.total_in_band, 0.0);
    EXPECT_LE(d.tracking.total_in_band, 1.05 * d.tracking.total);
    EXPECT_NEAR(d.stiffness_error_percent[0], 0.0, 1.0) << d.dof;
    EXPECT_NEAR(d.commanded.damping /
                    ReadJsonFile(Scenario("case1"))["virtual"][d.dof]["damping"].get<double>(),
                1.2, 1e-12);
  }
  // The encoder state with the smoothing differentiator gives the same springs within 0.5 % of
  // the law (quantization of 1e-4 rad-class counts on a 0.1 rad motion).
  fo.state = StateSource::kEncoder;
  const FidelityReport e = IdentifyRealizedSprings(fo);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(e.dofs[i].damping, r.dofs[i].damping, 5e-3 * r.dofs[i].commanded.damping);
    EXPECT_NEAR(e.dofs[i].stiffness[0], r.dofs[i].stiffness[0],
                5e-3 * r.dofs[i].commanded.stiffness_poly[0]);
  }
}

TEST_F(Campaign, BadInputExitsWithStatus2) {
  const auto a =
      vsds::testing::RunVsds({"sweep", "--config", config_, "--scenario", Scenario("case1"),
                              "--airspeeds", "16:0.5:12", "--out", dir_ + "/bad"});
  EXPECT_EQ(a.exit_status, 2);
  EXPECT_NE(a.err.find("--airspeeds"), std::string::npos) << a.err;
  const auto b = vsds::testing::RunVsds({"fidelity", dir_ + "/no_such_log.csv"});
  EXPECT_EQ(b.exit_status, 2);
  EXPECT_NE(b.err.find("no_such_log.csv"), std::string::npos) << b.err;
  const auto c =
      vsds::testing::RunVsds({"sweep", "--config", config_, "--scenario", Scenario("case1"),
                              "--airspeeds", "13", "--duration", "-1", "--out", dir_ + "/bad"});
  EXPECT_EQ(c.exit_status, 2);
  EXPECT_NE(c.err.find("--duration"), std::string::npos) << c.err;
  // Within --duration's range but not within a run's in-memory trace (600 s at 10 kHz): refused
  // before any run, and nothing is written.
  const auto longer =
      vsds::testing::RunVsds({"sweep", "--config", config_, "--scenario", Scenario("case1"),
                              "--airspeeds", "13", "--duration", "700", "--out", dir_ + "/long"});
  EXPECT_EQ(longer.exit_status, 2);
  EXPECT_NE(longer.err.find("--duration 700.0 s at 10000 Hz"), std::string::npos) << longer.err;
  EXPECT_NE(longer.err.find("at most 6000001 samples"), std::string::npos) << longer.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/long"));
  for (const char* flag : {"--taps", "--tap-duration", "--onset-seeds"}) {
    const auto d =
        vsds::testing::RunVsds({"sweep", "--config", config_, "--scenario", Scenario("case1"),
                                "--airspeeds", "13", flag, "0", "--out", dir_ + "/bad"});
    EXPECT_EQ(d.exit_status, 2) << flag;
    EXPECT_NE(d.err.find(flag), std::string::npos) << d.err;
  }
  // A negative tap size (0 is valid: the scenario's own tap).
  const auto tap =
      vsds::testing::RunVsds({"sweep", "--config", config_, "--scenario", Scenario("case1"),
                              "--airspeeds", "13", "--tap-counts", "-1", "--out", dir_ + "/bad"});
  EXPECT_EQ(tap.exit_status, 2);
  EXPECT_NE(tap.err.find("--tap-counts must be in [0, 1e6]"), std::string::npos) << tap.err;
}

}  // namespace
}  // namespace vsds::campaign
