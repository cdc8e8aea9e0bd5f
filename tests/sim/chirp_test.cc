#include "sim/chirp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::sim {
namespace {

// Calibration target (a): the source prototype's order-2 fits were 93.88 % / 94.04 %; the default
// rig must give chirp logs whose best order-2 description (the true drive model, whose fit an
// identified order-2 model matches to ~1 %: tests/sim/check_chirp_fit.py) lies in 90-96 %.
constexpr double kFitMinPercent = 90.0;
constexpr double kFitMaxPercent = 96.0;

TEST(Chirp, DefaultRigFitsInTheSourceBandForBothSweeps) {
  const RigParameters rig = DefaultRigParameters();
  for (Dof dof : {Dof::kPlunge, Dof::kPitch}) {
    for (bool narrow : {false, true}) {
      ChirpOptions o;
      o.dof = dof;
      if (narrow) {
        o.f0_hz = 2.0;
        o.f1_hz = 5.0;
      }
      ChirpSummary s;
      const ChirpLog log = RunChirp(rig, o, &s);
      EXPECT_TRUE(s.ran);
      EXPECT_EQ(log.t.size(), 200001u);
      EXPECT_EQ(s.saturated_fraction, 0.0);
      EXPECT_GT(s.true_model_fit_percent, kFitMinPercent) << DofName(dof) << " narrow " << narrow;
      EXPECT_LT(s.true_model_fit_percent, kFitMaxPercent) << DofName(dof) << " narrow " << narrow;
    }
  }
}

TEST(Chirp, LogSweepHasTheExpectedNumberOfCycles) {
  ChirpOptions o;
  o.duration_s = 4.0;
  o.f0_hz = 1.0;
  o.f1_hz = 50.0;
  ChirpSummary s;
  const ChirpLog log = RunChirp(DefaultRigParameters(), o, &s);
  int upward = 0;
  for (size_t k = 1; k < log.u.size(); ++k) upward += (log.u[k - 1] < 0.0 && log.u[k] >= 0.0);
  // Phase at T of a log sweep: 2π f0 T / ln(f1/f0) (f1/f0 - 1) → cycles = f0 T (f1/f0 - 1)/ln.
  const double cycles = 1.0 * 4.0 * (50.0 - 1.0) / std::log(50.0);
  EXPECT_NEAR(upward, cycles, 1.0);
  EXPECT_NEAR(s.u_rms_v, DefaultRigParameters().plunge.chirp_amplitude_v / std::sqrt(2.0), 0.01);
}

TEST(Chirp, InvalidOptionsAreInputErrors) {
  ChirpOptions o;
  o.f0_hz = 5.0;
  o.f1_hz = 2.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(RunChirp(DefaultRigParameters(), o, nullptr), InputError);
  o = ChirpOptions{};
  o.amplitude_v = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = ChirpOptions{};
  o.f1_hz = 6000.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("Nyquist"), std::string::npos);
}

TEST(ChirpCli, WritesALogIdentifyCanRead) {
  const std::string out = testing::MakeTempDir("chirp") + "/pitch.csv";
  const testing::CliResult r =
      testing::RunVsds({"chirp", "--rig", "sim", "--dof", "pitch", "--f0", "2", "--f1", "5",
                        "--duration", "2", "--out", out});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("true drive model fit"), std::string::npos) << r.out;
  std::ifstream in(out);
  std::string line, header;
  int metadata = 0, rows = 0;
  bool saw_dof = false;
  while (std::getline(in, line)) {
    if (line.rfind("#", 0) == 0) {
      ++metadata;
      saw_dof |= line == "# dof: pitch";
    } else if (header.empty()) {
      header = line;
    } else {
      ++rows;
    }
  }
  EXPECT_TRUE(saw_dof);
  EXPECT_GT(metadata, 5);
  EXPECT_EQ(header, "t,u,y,y_true");
  EXPECT_EQ(rows, 20001);
}

TEST(ChirpCli, BadUsageExitsTwoWithAReason) {
  const std::string out = testing::MakeTempDir("chirp") + "/x.csv";
  testing::CliResult r = testing::RunVsds({"chirp", "--dof", "yaw", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--dof"), std::string::npos) << r.err;
  r = testing::RunVsds({"chirp", "--dof", "plunge", "--f0", "5", "--f1", "2", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("f0 < f1"), std::string::npos) << r.err;
  r = testing::RunVsds(
      {"chirp", "--dof", "plunge", "--rig-params", "/nonexistent.json", "--out", out});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("/nonexistent.json"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(out).good());  // nothing written
}

}  // namespace
}  // namespace vsds::sim
