// Identification on bad input (issue 19): a sensor glitch must neither hang the fit nor decide
// the model; sizes, delays and counts are bounded against the data with exit 2 naming the flag;
// library diagnostics are one line; a quantized sensor is not taken for a clipped one.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <vector>

#include "common/json_io.h"
#include "common/linear_systems.h"
#include "common/state_space.h"
#include "identify/identify.h"
#include "identify/internal/model_structure.h"
#include "identify/internal/pipeline.h"
#include "identify/types.h"
#include "identify/validation.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::identify {
namespace {

// The reproducer: data/logs/pitch_chirp_est.csv cut to its first 3594 samples, the
// output at t = 1.4490 s multiplied by 100.
std::string GlitchCsv() {
  std::istringstream in(
      testing::ReadTextFile(testing::SourceDir() + "/data/logs/pitch_chirp_est.csv"));
  std::string line, out;
  int samples = 0;
  while (std::getline(in, line) && samples < 3594) {
    if (line.empty() || line[0] == '#' || line[0] == 't') {
      out += line + "\n";
      continue;
    }
    ++samples;
    const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1);
    if (line.substr(0, c1) == "1.4490") {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.9g", 100.0 * std::stod(line.substr(c2 + 1)));
      line = line.substr(0, c2 + 1) + buf;
    }
    out += line + "\n";
  }
  return out;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(IdentifyGlitch, ReturnsWithinSecondsAndRobustLossReportsTheGlitch) {
  const std::string dir = testing::MakeTempDir("identify_glitch");
  testing::WriteTextFile(dir + "/x.csv", GlitchCsv());
  // Before: never returned (ExpmTaylor halved an infinite norm forever). Now the refinement
  // refuses non-finite steps; either it ends with a model or with exit 1 and why.
  const auto t0 = std::chrono::steady_clock::now();
  const auto plain =
      testing::RunVsds({"identify", "--log", dir + "/x.csv", "--out", dir + "/p.json"});
  // 20 s: a generous bound for a 3594-sample fit (well under a second normally) on a loaded
  // machine; a hang is infinite.
  EXPECT_LT(Seconds(t0), 20.0);
  EXPECT_TRUE(plain.exit_status == 0 || plain.exit_status == 1) << plain.err;
  if (plain.exit_status == 1) {
    EXPECT_NE(plain.err.find("x.csv"), std::string::npos) << plain.err;
    EXPECT_EQ(plain.err.find('\n'), plain.err.size() - 1) << plain.err;  // one line
  } else {
    EXPECT_NE(plain.out.find("t = 1.449 s"), std::string::npos) << plain.out;
  }
  const auto robust = testing::RunVsds(
      {"identify", "--log", dir + "/x.csv", "--robust-loss", "huber", "--out", dir + "/r.json"});
  ASSERT_EQ(robust.exit_status, 0) << robust.err;
  EXPECT_NE(robust.out.find("robust loss: huber"), std::string::npos) << robust.out;
  EXPECT_NE(robust.out.find("t = 1.449 s"), std::string::npos) << robust.out;
  const Json j = ReadJsonFile(dir + "/r.json");
  const Json& outliers = j["identification"]["outliers"];
  ASSERT_TRUE(outliers.is_object()) << j["identification"].dump();
  EXPECT_EQ(outliers["count"], 1);
  // The log's time stamps have 4 decimals.
  EXPECT_NEAR(outliers["listed"][0]["time_s"].get<double>(), 1.4490, 1e-9);
  EXPECT_EQ(j["identification"]["robust_loss"]["loss"], "huber");
  EXPECT_EQ(j["identification"]["options"]["robust_loss"], "huber");
}

TEST(IdentifyBounds, SizesDelaysAndCountsAreCheckedAgainstTheDataWithTheFlagNamed) {
  const std::string log = testing::SourceDir() + "/data/logs/pitch_chirp_est.csv";
  const std::string dir = testing::MakeTempDir("identify_bounds");
  struct Case {
    std::vector<std::string> args;
    std::string flag;
  };
  const std::vector<Case> cases = {
      {{"--block-rows", "1073741824"}, "--block-rows"},  // SIGSEGV before
      {{"--input-delay", "1e300"}, "--input-delay"},     // exit 0 without delay before
      {{"--input-delay", "1e6"}, "--input-delay"},       //
      {{"--input-delay", "auto", "--max-input-delay", "1e6"}, "--max-input-delay"},  // bad_alloc
      {{"--input-delay", "auto", "--max-input-delay", "0.5"}, "--max-input-delay"},  // 1000 cand.
      {{"--decimate", "100000000"}, "--decimate"},  // bad_alloc before
      {{"--robust-loss", "tukey"}, "--robust-loss"},
      {{"--shooting", "double"}, "--shooting"},
      {{"--detrend", "cubic"}, "--detrend"},
      {{"--time-domain", "hybrid"}, "--time-domain"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args{"identify", "--log", log, "--out", dir + "/m.json"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto r = testing::RunVsds(args);
    EXPECT_EQ(r.exit_status, 2) << c.flag << ": " << r.err;
    EXPECT_NE(r.err.find(c.flag), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos) << r.err;
  }
}

TEST(IdentifyInternals, ExpmOfANonFiniteMatrixIsNanAndReturns) {
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(2, 2);
  M(0, 1) = std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd E = ExpmTaylor<double>(M);
  EXPECT_TRUE(E.array().isNaN().all());
  // A huge but finite norm still squares a bounded number of times (≤ 1025) and overflows to a
  // non-finite result instead of looping.
  M(0, 1) = 0.0;
  M(0, 0) = 1e300;  // e^(1e300) overflows
  EXPECT_FALSE(ExpmTaylor<double>(M).allFinite());
  // And the ordinary case is unchanged: expm(diag(1, 2)).
  const Eigen::MatrixXd D = ExpmTaylor<double>(Eigen::Vector2d(1, 2).asDiagonal().toDenseMatrix());
  EXPECT_NEAR(D(0, 0), std::exp(1.0), 1e-14 * std::exp(1.0));
  EXPECT_NEAR(D(1, 1), std::exp(2.0), 1e-14 * std::exp(2.0));
}

TEST(IdentifyInternals, MultiLineDiagnosticsBecomeOneLine) {
  EXPECT_EQ(OneLine("Residual and Jacobian evaluation failed.\n\nThere are two reasons.\n  "
                    "Either"),
            "Residual and Jacobian evaluation failed. There are two reasons. Either");
  EXPECT_EQ(OneLine("ok"), "ok");
}

TEST(IdentifyTypes, EveryNameParsesBackToItsValue) {
  for (Shooting s : kShootings) {
    Shooting back = Shooting::kAuto;
    EXPECT_TRUE(StringToShooting(ShootingToString(s), &back));
    EXPECT_EQ(back, s);
  }
  for (RobustLoss l : kRobustLosses) {
    RobustLoss back = RobustLoss::kNone;
    EXPECT_TRUE(StringToRobustLoss(RobustLossToString(l), &back));
    EXPECT_EQ(back, l);
  }
  for (TimeDomain t : kTimeDomains) {
    TimeDomain back = TimeDomain::kContinuous;
    EXPECT_TRUE(StringToTimeDomain(TimeDomainName(t), &back));
    EXPECT_EQ(back, t);
  }
  for (ingest::Detrend t : kDetrends) {
    ingest::Detrend back = ingest::Detrend::kNone;
    EXPECT_TRUE(StringToDetrend(ingest::DetrendName(t), &back));
    EXPECT_EQ(back, t);
  }
  Shooting untouched = Shooting::kSingle;
  EXPECT_FALSE(StringToShooting("Single", &untouched));
  EXPECT_EQ(untouched, Shooting::kSingle);
  EXPECT_EQ(EnumNameList(kShootings, ShootingToString), "auto, single or multiple");
}

TEST(IdentifyInternals, RobustSigmaIsTheGaussianSigmaAndIgnoresOutliers) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 2.0);
  Eigen::VectorXd v(20001);
  for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = g(rng);
  // 2 % relative: the MAD's standard error at N = 2·10^4 is 1.65/sqrt(N) ≈ 1.2 %.
  EXPECT_NEAR(RobustSigma(v), 2.0, 0.04);
  for (int i = 0; i < 100; ++i) v[i] = 1e6;
  EXPECT_NEAR(RobustSigma(v), 2.0, 0.06);
}

// A quantized sensor (0.25-unit steps) dwells at its peak level for several samples without any
// saturation; the clipping heuristic must not fire (issue 18). A really clipped signal still does.
TEST(IdentifyClipping, QuantizedPeakIsNotClippingButSaturationIs) {
  constexpr int kN = 20000;
  constexpr double kRate = 2000.0, kQuantum = 0.25;
  Eigen::VectorXd quantized(kN), clipped(kN);
  for (int i = 0; i < kN; ++i) {
    // A slow 1.3 Hz sine of amplitude 3.1 (12 levels each side): ~20 samples per peak in the top
    // quantum, at every one of its 13 peaks.
    const double y = 3.1 * std::sin(2 * M_PI * 1.3 * i / kRate);
    quantized[i] = kQuantum * std::round(y / kQuantum);
    clipped[i] = kQuantum * std::round(std::clamp(y, -2.0, 2.0) / kQuantum);
  }
  double frac = 0;
  EXPECT_FALSE(LooksClipped(quantized, &frac)) << frac;
  EXPECT_TRUE(LooksClipped(clipped, &frac)) << frac;
  // Unquantized saturation (the case the heuristic was made for) still fires.
  Eigen::VectorXd smooth_clipped(kN);
  for (int i = 0; i < kN; ++i)
    smooth_clipped[i] = std::clamp(3.1 * std::sin(2 * M_PI * 1.3 * i / kRate), -2.5, 2.5);
  EXPECT_TRUE(LooksClipped(smooth_clipped, &frac));
}

// The scale loop (robust-loss scale, MIMO output weights) says why it stopped: settled when the
// re-estimated scale moved by at most kScaleSettled, or at the kMaxScaleRounds cap while still
// moving; take() runs between rounds only.
TEST(ScaleLoop, SaysWhetherItSettledOrStoppedAtTheCap) {
  const auto run = [](std::vector<double> changes, int* takes) {
    size_t next = 0;
    return RefineUntilScaleSettles([](int) {}, [&] { return changes.at(next++); },
                                   [&] { ++*takes; });
  };
  int takes = 0;
  const ScaleLoopReport settled = run({0.5, 0.04}, &takes);
  EXPECT_EQ(settled.rounds, 2);
  EXPECT_TRUE(settled.settled);
  EXPECT_EQ(takes, 1);
  EXPECT_EQ(settled.Why(), "settled after 2 rounds: the scale last moved by 4 % <= 10 %");
  takes = 0;
  const ScaleLoopReport capped = run({0.5, 0.3, 0.2}, &takes);
  EXPECT_EQ(capped.rounds, kMaxScaleRounds);
  EXPECT_FALSE(capped.settled);
  EXPECT_EQ(takes, kMaxScaleRounds - 1);
  EXPECT_EQ(capped.Why(), "stopped at the cap of 3 rounds: the scale still moved by 20 % > 10 %");
  EXPECT_EQ((ScaleLoopReport{1, 0.0, true, false}.Why()), "the scale was given: one refinement");
}

}  // namespace
}  // namespace vsds::identify
