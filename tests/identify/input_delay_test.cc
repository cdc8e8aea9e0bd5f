// Identification with an input delay: logs simulated from the plunge drive model of
// data/models/plunge.json with a 0.37 ms dead time (3.7 samples at 10 kHz), logarithmic chirp
// 1-150 Hz. The logs are simulated with common/linear_systems.h's DelayAugmentedDiscrete (checked
// against a fine-step simulation in tests/common/input_delay_test.cc), an implementation
// independent of the refinement's jet-differentiated delayed ZOH.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/state_space_json.h"
#include "identify/identify.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

constexpr double kRateHz = 10000, kTs = 1.0 / kRateHz;
constexpr double kTrueDelayS = 0.37e-3;  // 3.7 samples: a whole part and a fraction
// Noise-free: the model structure contains the truth, so the optimum is the true delay up to the
// solver's tolerances (function tolerance 1e-10 on a cost whose curvature in τ is large: a 1 µs
// error (0.01 sample) already costs a fit loss of ~1e-3 points); 1 µs is 1/370 of the delay.
constexpr double kNoiselessDelayTolS = 1e-6;
// The noise-free targets.
constexpr double kNoiselessPoleTol = 1e-3, kNoiselessMinFit = 99.9;
// 30 dB SNR over 5·10^4 samples: the delay's standard deviation is a few µs (it is reported);
// 3 % of 0.37 ms = 11 µs is several standard deviations. Poles: the 2 %.
constexpr double kNoisyDelayRelTol = 0.03, kNoisyPoleTol = 0.02;

StateSpaceModel PlungeModel() {
  return LoadModel(testing::SourceDir() + "/data/models/plunge.json");
}

Eigen::VectorXd LogChirp(double f0, double f1, double duration_s) {
  const int n = static_cast<int>(duration_s * kRateHz);
  Eigen::VectorXd u(n);
  const double k = std::log(f1 / f0) / duration_s;
  for (int i = 0; i < n; ++i)
    u[i] = std::sin(2 * M_PI * f0 * (std::exp(k * i / kRateHz) - 1.0) / k);
  return u;
}

Eigen::VectorXd SimulateDelayed(const StateSpaceModel& m, const Eigen::VectorXd& u) {
  const StateSpaceModel d = DelayAugmentedDiscrete(m, kTs);
  return SimulateDiscrete(d.A, d.B, d.C, d.D, Eigen::VectorXd::Zero(d.num_states()), u).col(0);
}

double WorstPoleError(const StateSpaceModel& est, const StateSpaceModel& truth) {
  const Eigen::VectorXcd pe = Poles(est), pt = Poles(truth);
  double worst = 0;
  for (Eigen::Index i = 0; i < pt.size(); ++i) {
    double best = 1e300;
    for (Eigen::Index j = 0; j < pe.size(); ++j) best = std::min(best, std::abs(pe[j] - pt[i]));
    worst = std::max(worst, best / std::abs(pt[i]));
  }
  return worst;
}

ingest::Log DelayedLog(double duration_s, double snr_db, unsigned seed) {
  StateSpaceModel truth = PlungeModel();
  truth.input_delay_s = kTrueDelayS;
  const Eigen::VectorXd u = LogChirp(1, 150, duration_s);
  Eigen::VectorXd y = SimulateDelayed(truth, u);
  if (snr_db > 0) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    const double sigma =
        std::sqrt((y.array() - y.mean()).square().mean()) / std::pow(10.0, snr_db / 20);
    for (Eigen::Index k = 0; k < y.size(); ++k) y[k] += sigma * g(rng);
  }
  return ingest::MakeLog("delayed", u, y, kTs);
}

const ingest::Log& NoiselessLog() {
  static const ingest::Log log = DelayedLog(5.0, 0, 0);
  return log;
}

TEST(IdentifyInputDelay, AutoEstimatesTheDelayExactlyWithoutNoise) {
  IdentifyOptions o;
  o.estimate_input_delay = true;
  const IdentifyResult r = Identify({NoiselessLog()}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  std::printf("noise-free auto: delay %.6f ms (error %.3g us), pole error %.2g, fit %.4f %%\n",
              1e3 * r.model.input_delay_s, 1e6 * (r.model.input_delay_s - kTrueDelayS),
              WorstPoleError(r.model, PlungeModel()), r.summary.estimation_percent);
  EXPECT_NEAR(r.model.input_delay_s, kTrueDelayS, kNoiselessDelayTolS);
  EXPECT_NEAR(r.summary.input_delay_s, kTrueDelayS, kNoiselessDelayTolS);
  EXPECT_TRUE(r.summary.input_delay_estimated);
  EXPECT_TRUE(r.summary.refinement.used_multiple_shooting);  // 5·10^4 samples: multiple shooting
  EXPECT_EQ(r.summary.input_delay_samples, 3);
  EXPECT_LT(WorstPoleError(r.model, PlungeModel()), kNoiselessPoleTol);
  EXPECT_GE(r.summary.estimation_percent, kNoiselessMinFit);
  // The search: 11 candidates (0..1 ms), at least one refined, the selected one is 3 samples.
  ASSERT_EQ(r.summary.delay_candidates.size(), 11u);
  EXPECT_TRUE(r.summary.delay_candidates[3].selected);
  // Reported in the model file's identification block, with its standard deviation.
  ASSERT_TRUE(ModelIdentification(r.model).contains("input_delay"));
  EXPECT_TRUE(ModelIdentification(r.model).at("input_delay").at("estimated").get<bool>());
  EXPECT_TRUE(ModelIdentification(r.model).at("input_delay").contains("std_s"));
  EXPECT_NE(r.summary.BriefReport().find("input delay: 0.3"), std::string::npos);
}

TEST(IdentifyInputDelay, FixedDelayAtTheTrueValueGivesTheSameModel) {
  IdentifyOptions o;
  o.input_delay_s = kTrueDelayS;
  const IdentifyResult r = Identify({NoiselessLog()}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  std::printf("noise-free fixed: pole error %.2g, fit %.4f %%\n",
              WorstPoleError(r.model, PlungeModel()), r.summary.estimation_percent);
  EXPECT_EQ(r.model.input_delay_s, kTrueDelayS);
  EXPECT_FALSE(r.summary.input_delay_estimated);
  EXPECT_LT(WorstPoleError(r.model, PlungeModel()), kNoiselessPoleTol);
  EXPECT_GE(r.summary.estimation_percent, kNoiselessMinFit);
}

// Ignoring the dead time: the order-2 model cannot produce 3.7 samples of delay, and the
// simulation fit drops visibly (numbers in src/identify/README.md) with biased poles.
// D = 0 (--no-fit-d): the feedthrough test would add a D here, a biproper approximation of part
// of the delay (src/identify/README.md), which is another claim than "the delay is ignored".
TEST(IdentifyInputDelay, IgnoringTheDelayFitsVisiblyWorse) {
  IdentifyOptions o;
  o.test_feedthrough = false;
  const IdentifyResult r = Identify({NoiselessLog()}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  std::printf("noise-free, delay ignored: pole error %.2g, fit %.4f %%\n",
              WorstPoleError(r.model, PlungeModel()), r.summary.estimation_percent);
  EXPECT_EQ(r.model.input_delay_s, 0.0);
  EXPECT_LT(r.summary.estimation_percent, 99.5);                              // measured 95.9 %
  EXPECT_GT(WorstPoleError(r.model, PlungeModel()), 10 * kNoiselessPoleTol);  // measured 2.3 %
  EXPECT_FALSE(ModelIdentification(r.model).contains("input_delay"));
}

TEST(IdentifyInputDelay, SingleShootingEstimatesTheDelayToo) {
  IdentifyOptions o;
  o.estimate_input_delay = true;
  o.refinement.shooting = Shooting::kSingle;
  const ingest::Log log = DelayedLog(2.0, 0, 0);
  const IdentifyResult r = Identify({log}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  EXPECT_FALSE(r.summary.refinement.used_multiple_shooting);
  EXPECT_NEAR(r.model.input_delay_s, kTrueDelayS, kNoiselessDelayTolS);
  EXPECT_LT(WorstPoleError(r.model, PlungeModel()), kNoiselessPoleTol);
}

TEST(IdentifyInputDelay, ThirtyDbNoiseAutoAndFixed) {
  const ingest::Log est = DelayedLog(5.0, 30, 11), val = DelayedLog(5.0, 30, 12);
  IdentifyOptions o;
  o.estimate_input_delay = true;
  const IdentifyResult r = Identify({est}, o, {val});
  SCOPED_TRACE(r.summary.BriefReport());
  std::printf("30 dB auto: delay %.5f ms (std %.2g ms), pole error %.2g, validation fit %.3f %%\n",
              1e3 * r.model.input_delay_s, 1e3 * r.summary.input_delay_std_s,
              WorstPoleError(r.model, PlungeModel()), r.summary.validation_percent);
  EXPECT_NEAR(r.model.input_delay_s, kTrueDelayS, kNoisyDelayRelTol * kTrueDelayS);
  EXPECT_LT(WorstPoleError(r.model, PlungeModel()), kNoisyPoleTol);
  // The reported standard deviation is finite, small, and consistent with the actual error
  // (within 5 σ: a 1-in-10^6 event for a Gaussian estimate).
  ASSERT_TRUE(std::isfinite(r.summary.input_delay_std_s));
  EXPECT_LT(r.summary.input_delay_std_s, kNoisyDelayRelTol * kTrueDelayS);
  EXPECT_LT(std::abs(r.model.input_delay_s - kTrueDelayS), 5 * r.summary.input_delay_std_s);
  const double noise_fit = 100.0 * (1.0 - std::pow(10.0, -30.0 / 20.0));
  EXPECT_NEAR(r.summary.validation_percent, noise_fit, 0.3);

  IdentifyOptions fixed;
  fixed.input_delay_s = kTrueDelayS;
  const IdentifyResult f = Identify({est}, fixed, {val});
  std::printf("30 dB fixed: pole error %.2g, validation fit %.3f %%\n",
              WorstPoleError(f.model, PlungeModel()), f.summary.validation_percent);
  EXPECT_LT(WorstPoleError(f.model, PlungeModel()), kNoisyPoleTol);
  EXPECT_NEAR(f.summary.validation_percent, noise_fit, 0.3);
}

// A discrete model with a whole-sample delay: the ZOH plant with 3 samples of dead time is exactly
// an order-2 discrete model behind a 3-sample shift.
TEST(IdentifyInputDelay, DiscreteModelWithWholeSampleDelay) {
  StateSpaceModel truth = PlungeModel();
  truth.input_delay_s = 3e-4;
  const Eigen::VectorXd u = LogChirp(1, 150, 2.0);
  const ingest::Log log = ingest::MakeLog("d3", u, SimulateDelayed(truth, u), kTs);
  IdentifyOptions o;
  o.time_domain = TimeDomain::kDiscrete;
  o.input_delay_s = 3e-4;
  const IdentifyResult r = Identify({log}, o);
  SCOPED_TRACE(r.summary.BriefReport());
  EXPECT_EQ(r.model.time_domain, TimeDomain::kDiscrete);
  EXPECT_NEAR(r.model.input_delay_s, 3e-4, 1e-15);
  EXPECT_TRUE(r.model.Validate().empty()) << r.model.Validate();
  EXPECT_GE(r.summary.estimation_percent, kNoiselessMinFit);
  // Its poles are those of the true ZOH plant. They sit near z = 1, where a relative error in z
  // is Ts·|s| ≈ 0.03 times the relative error in s: 1e-6 in z is ~3e-5 in s, inside the 0.1 %.
  const StateSpaceModel zoh = ToDiscreteZoh(PlungeModel(), kTs);
  EXPECT_LT(WorstPoleError(r.model, zoh), 1e-6);
}

TEST(IdentifyInputDelay, OptionsRefusedWhereTheyCannotWork) {
  const ingest::Log& log = NoiselessLog();
  IdentifyOptions o;
  o.estimate_input_delay = true;
  o.time_domain = TimeDomain::kDiscrete;
  EXPECT_THROW(Identify({log}, o), InputError);
  o = IdentifyOptions();
  o.estimate_input_delay = true;
  o.fit_d = true;
  EXPECT_THROW(Identify({log}, o), InputError);
  o = IdentifyOptions();
  o.input_delay_s = -1e-3;
  EXPECT_THROW(Identify({log}, o), InputError);
  o = IdentifyOptions();
  o.time_domain = TimeDomain::kDiscrete;
  o.input_delay_s = 0.35e-3;  // 3.5 samples: not whole
  try {
    Identify({log}, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("whole number of samples"), std::string::npos) << e.what();
  }
}

void WriteCsv(const std::string& path, const ingest::Log& log) {
  std::ofstream f(path);
  f << "t,u,y\n";
  f.precision(12);
  for (Eigen::Index k = 0; k < log.u.size(); ++k)
    f << k * kTs << "," << log.u[k] << "," << log.y[k] << "\n";
}

TEST(IdentifyInputDelayCli, AutoWritesTheDelayAndBadValuesExitWith2) {
  const std::string dir = testing::MakeTempDir("identify_delay_cli");
  WriteCsv(dir + "/est.csv", DelayedLog(2.0, 0, 0));
  const std::string out = dir + "/m.json";
  const auto r = testing::RunVsds(
      {"identify", "--log", dir + "/est.csv", "--input-delay", "auto", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  // The printed delay in ms.
  const size_t at = r.out.find("input delay: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(std::stod(r.out.substr(at + 13)), 1e3 * kTrueDelayS, 1e3 * kNoiselessDelayTolS)
      << r.out;
  const StateSpaceModel m = LoadModel(out);
  EXPECT_NEAR(m.input_delay_s, kTrueDelayS, kNoiselessDelayTolS);
  const Json j = ReadJsonFile(out);
  EXPECT_TRUE(j["identification"]["input_delay"].contains("std_s"));
  EXPECT_EQ(j["identification"]["options"]["input_delay"], "auto");

  const auto fixed = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--input-delay",
                                       "0.00037", "--out", dir + "/f.json"});
  ASSERT_EQ(fixed.exit_status, 0) << fixed.err;
  EXPECT_EQ(LoadModel(dir + "/f.json").input_delay_s, 0.00037);

  const auto bad = testing::RunVsds(
      {"identify", "--log", dir + "/est.csv", "--input-delay", "3ms", "--out", dir + "/x.json"});
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("--input-delay: expected a delay in seconds >= 0 or 'auto', got '3ms'"),
            std::string::npos)
      << bad.err;
  const auto discrete =
      testing::RunVsds({"identify", "--log", dir + "/est.csv", "--input-delay", "auto",
                        "--time-domain", "discrete", "--out", dir + "/x.json"});
  EXPECT_EQ(discrete.exit_status, 2);
  EXPECT_NE(discrete.err.find("input delay estimation needs a continuous model"), std::string::npos)
      << discrete.err;
  const auto negative =
      testing::RunVsds({"identify", "--log", dir + "/est.csv", "--max-input-delay", "-1",
                        "--input-delay", "auto", "--out", dir + "/x.json"});
  EXPECT_EQ(negative.exit_status, 2);
  EXPECT_NE(negative.err.find("--max-input-delay"), std::string::npos) << negative.err;
}

}  // namespace
}  // namespace vsds::identify
