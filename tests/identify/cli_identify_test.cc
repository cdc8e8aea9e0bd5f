// `vsds identify` end to end through the CLI: a chirp CSV as `vsds chirp` writes it (metadata,
// t,u,y + extras), a validation log, the model file of interfaces.md, and --order auto.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "common/json_io.h"
#include "common/linear_systems.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

// 2 s of a 1-150 Hz log chirp at 5 kHz through the pitch drive of system.md, 30 dB noise.
std::string ChirpCsv(unsigned seed) {
  StateSpaceModel m;
  m.A = (Eigen::MatrixXd(2, 2) << 18.67, -464, 429.1, -716.3).finished();
  m.B = (Eigen::MatrixXd(2, 1) << 5823, 7501).finished();
  m.C = (Eigen::MatrixXd(1, 2) << 0.4412, -0.0669).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  constexpr double kRate = 5000, kDuration = 2;
  const int n = static_cast<int>(kRate * kDuration);
  Eigen::MatrixXd u(n, 1);
  const double k = std::log(150.0) / kDuration;
  for (int i = 0; i < n; ++i)
    u(i, 0) = 0.5 * std::sin(2 * M_PI * (std::exp(k * i / kRate) - 1) / k);
  const DiscretePair p = DiscretizeZoh(m.A, m.B, 1 / kRate);
  Eigen::VectorXd y = SimulateDiscrete(p.Ad, p.Bd, m.C, m.D, Eigen::VectorXd::Zero(2), u).col(0);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  const double sigma = std::sqrt(y.array().square().mean()) / 31.6;
  std::string s = "# config_hash: none\n# rate_hz: 5000\n# rig: sim\nt,u,y,alpha_rad\n";
  char buf[128];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%.6f,%.9g,%.9g,0\n", i / kRate, u(i, 0), y[i] + sigma * g(rng));
    s += buf;
  }
  return s;
}

TEST(IdentifyCli, ChirpLogToModelFile) {
  const std::string dir = testing::MakeTempDir("identify_cli");
  testing::WriteTextFile(dir + "/est.csv", ChirpCsv(1));
  testing::WriteTextFile(dir + "/val.csv", ChirpCsv(2));
  const std::string out = dir + "/pitch.json";
  const auto r =
      testing::RunVsds({"identify", "--log", dir + "/est.csv", "--validate", dir + "/val.csv",
                        "--name", "pitch", "--output-unit", "N*m", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("validation"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("poles"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("DC gain"), std::string::npos) << r.out;
  const StateSpaceModel m = LoadModel(out);
  EXPECT_EQ(m.name, "pitch");
  EXPECT_EQ(m.time_domain, TimeDomain::kContinuous);
  EXPECT_EQ(m.num_states(), 2);
  EXPECT_EQ(m.output.unit, "N*m");
  EXPECT_DOUBLE_EQ(m.D(0, 0), 0.0);
  // 30 dB SNR: fit ≈ 96.8 % on both logs.
  EXPECT_NEAR(ModelFit(m).at("estimation_percent").get<double>(), 96.8, 0.5);
  EXPECT_NEAR(ModelFit(m).at("validation_percent").get<double>(), 96.8, 0.5);
  EXPECT_TRUE(ModelIdentification(m).contains("poles"));
  EXPECT_TRUE(ModelIdentification(m).at("poles")[0].contains("std_real"));
  EXPECT_TRUE(ModelIdentification(m).contains("frequency_response"));
  EXPECT_TRUE(ModelIdentification(m).at("estimation")[0].contains("residual_whiteness"));
  // --verbose adds the frequency table and the Ceres report.
  const auto v =
      testing::RunVsds({"identify", "--log", dir + "/est.csv", "--verbose", "--out", out});
  ASSERT_EQ(v.exit_status, 0) << v.err;
  EXPECT_NE(v.out.find("Frequency response"), std::string::npos);
  EXPECT_NE(v.out.find("Ceres"), std::string::npos);
}

TEST(IdentifyCli, OrderAutoPrintsTheTable) {
  const std::string dir = testing::MakeTempDir("identify_cli");
  testing::WriteTextFile(dir + "/est.csv", ChirpCsv(3));
  testing::WriteTextFile(dir + "/val.csv", ChirpCsv(4));
  const std::string out = dir + "/auto.json";
  const auto r = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--validate",
                                   dir + "/val.csv", "--order", "auto", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("order selection (validation fit)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("<- selected"), std::string::npos) << r.out;
  const StateSpaceModel m = LoadModel(out);
  // The plant is second order: order 1 fits clearly worse; 3 and 4 cannot beat 2 by more than
  // noise, so the choice is 2 or (by a hair) higher; the table holds four candidates.
  EXPECT_GE(m.num_states(), 2);
  EXPECT_EQ(ModelIdentification(m).at("order_selection").size(), 4u);
}

TEST(IdentifyCli, DiscreteDatWithSampleTime) {
  VSDS_REQUIRE_SHARED();
  const std::string dir = testing::MakeTempDir("identify_cli");
  const auto r =
      testing::RunVsds({"identify", "--log", testing::BenchmarkData("dryer.dat"), "--input", "1",
                        "--output", "2", "--sample-time", "1", "--time-domain", "discrete",
                        "--order", "3", "--out", dir + "/dryer.json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const StateSpaceModel m = LoadModel(dir + "/dryer.json");
  EXPECT_EQ(m.time_domain, TimeDomain::kDiscrete);
  EXPECT_DOUBLE_EQ(m.sample_time_s, 1.0);
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_LT(std::abs(Poles(m)[i]), 1.0);
}

// --allow-unstable is for discrete SISO models; elsewhere it is refused with exit 2 and why.
TEST(IdentifyCli, AllowUnstableOnlyForDiscreteSiso) {
  const std::string dir = testing::MakeTempDir("identify_cli");
  testing::WriteTextFile(dir + "/est.csv", ChirpCsv(1));
  const std::string out = dir + "/m.json";
  auto r =
      testing::RunVsds({"identify", "--log", dir + "/est.csv", "--allow-unstable", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("unstable models need a discrete model"), std::string::npos) << r.err;
  r = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--input", "u", "--input", "t",
                        "--output", "y", "--time-domain", "discrete", "--allow-unstable", "--out",
                        out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--allow-unstable: MIMO"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// --noise-model innovations: the report prints the one-step-ahead fit and the innovations, the
// model file holds identification.noise_model (K with one entry per state) and the option; an
// unknown model name, and a MIMO fit with it, exit 2 with nothing written.
TEST(IdentifyCli, NoiseModelInnovations) {
  const std::string dir = testing::MakeTempDir("identify_cli");
  testing::WriteTextFile(dir + "/est.csv", ChirpCsv(1));
  const std::string out = dir + "/m.json";
  auto r = testing::RunVsds(
      {"identify", "--log", dir + "/est.csv", "--noise-model", "innovations", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("fit (one-step-ahead prediction)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("innovations: std"), std::string::npos) << r.out;
  const StateSpaceModel m = LoadModel(out);
  ASSERT_TRUE(ModelIdentification(m).contains("noise_model"));
  EXPECT_EQ(ModelIdentification(m).at("noise_model").at("K").size(), 2u);
  EXPECT_EQ(ModelIdentification(m).at("options").at("noise_model"), "innovations");
  std::filesystem::remove(out);
  r = testing::RunVsds(
      {"identify", "--log", dir + "/est.csv", "--noise-model", "armax", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--noise-model"), std::string::npos) << r.err;
  r = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--input", "u", "--input", "t",
                        "--output", "y", "--time-domain", "discrete", "--noise-model",
                        "innovations", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("SISO models only"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// The feedthrough flags: by default the model file records the score test's evidence;
// --no-fit-d forces D = 0 without it; both flags together are refused with exit 2 and nothing
// written.
TEST(IdentifyCli, FeedthroughTestAndItsFlags) {
  const std::string dir = testing::MakeTempDir("identify_cli");
  testing::WriteTextFile(dir + "/est.csv", ChirpCsv(5));
  const std::string out = dir + "/m.json";
  auto r = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("feedthrough: D = 0 (score test"), std::string::npos) << r.out;
  StateSpaceModel m = LoadModel(out);
  EXPECT_TRUE(ModelIdentification(m).at("feedthrough").at("tested").get<bool>());
  EXPECT_TRUE(ModelIdentification(m).at("feedthrough").contains("score_statistic"));
  r = testing::RunVsds({"identify", "--log", dir + "/est.csv", "--no-fit-d", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  m = LoadModel(out);
  EXPECT_EQ(ModelIdentification(m).at("feedthrough").at("mode"), "forced D = 0 (--no-fit-d)");
  EXPECT_FALSE(ModelIdentification(m).at("feedthrough").at("tested").get<bool>());
  const std::string out2 = dir + "/m2.json";
  r = testing::RunVsds(
      {"identify", "--log", dir + "/est.csv", "--fit-d", "--no-fit-d", "--out", out2});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--fit-d excludes --no-fit-d"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out2));
}

}  // namespace
}  // namespace vsds
