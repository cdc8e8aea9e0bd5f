// The synthesis stage's modes as enums with name/parse pairs (config::Discretization,
// riccati::RiccatiEquation), the CLI options built from them, and the typed synthesis report's one
// JSON writer.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "common/json_io.h"
#include "config/discretization.h"
#include "riccati/riccati.h"
#include "synthesis/design.h"
#include "synthesis/synthesis_report.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

TEST(Discretization, EveryValueRoundTripsThroughItsName) {
  std::set<std::string> names;
  for (config::Discretization d : config::kAllDiscretizations) {
    config::Discretization parsed = d == config::Discretization::kDare
                                        ? config::Discretization::kZoh
                                        : config::Discretization::kDare;
    ASSERT_TRUE(config::StringToDiscretization(config::ToString(d), &parsed))
        << config::ToString(d);
    EXPECT_EQ(parsed, d);
    names.insert(config::ToString(d));
  }
  EXPECT_EQ(names, (std::set<std::string>{"dare", "zoh", "tustin"}));  // the files' names
}

TEST(Discretization, UnknownNamesAreRefusedWithTheAcceptedOnes) {
  config::Discretization d = config::Discretization::kTustin;
  EXPECT_FALSE(config::StringToDiscretization("euler", &d));
  EXPECT_FALSE(config::StringToDiscretization("DARE", &d));  // file names are exact
  EXPECT_FALSE(config::StringToDiscretization("", &d));
  EXPECT_EQ(d, config::Discretization::kTustin);  // unchanged on failure
  EXPECT_EQ(config::UnknownDiscretizationMessage("euler"),
            "expected \"dare\", \"zoh\" or \"tustin\", got \"euler\"");
}

// The Riccati stage's PSD-weight check is opt-in; synthesis turns it on (its LQ weights are
// costs, never H∞-type).
TEST(SynthesisOptions, RequirePsdRiccatiWeights) {
  EXPECT_TRUE(SynthesisOptions().riccati.require_psd_weights);
  EXPECT_FALSE(riccati::RiccatiOptions().require_psd_weights);
}

// Each figure lands under its own key: distinct values, so a swapped or renamed key fails.
TEST(SynthesisReport, LoopReportKeysCarryTheirFields) {
  LoopReport l;
  l.gain_margin_db = 1;
  l.gain_margin_frequency_hz = 2;
  l.phase_margin_deg = 3;
  l.crossover_frequency_hz = 4;
  l.bandwidth_hz = 5;
  l.phase_lag_2hz_deg = 6;
  l.phase_lag_3hz_deg = 7;
  l.magnitude_2hz = 8;
  l.magnitude_3hz = 9;
  l.dc_gain = 10;
  l.sensitivity_2hz = 11;
  l.sensitivity_3hz = 12;
  l.sensitivity_band_max = 13;
  l.sensitivity_peak = 14;
  l.sensitivity_peak_frequency_hz = 15;
  const Json j = LoopReportToJson(l);
  EXPECT_EQ(j.size(), 15u);
  EXPECT_EQ(j.at("sensitivity_2hz"), 11.0);
  EXPECT_EQ(j.at("sensitivity_3hz"), 12.0);
  EXPECT_EQ(j.at("sensitivity_band_max"), 13.0);
  EXPECT_EQ(j.at("sensitivity_peak"), 14.0);
  EXPECT_EQ(j.at("sensitivity_peak_frequency_hz"), 15.0);
  EXPECT_EQ(j.at("gain_margin_db"), 1.0);
  EXPECT_EQ(j.at("gain_margin_frequency_hz"), 2.0);
  EXPECT_EQ(j.at("phase_margin_deg"), 3.0);
  EXPECT_EQ(j.at("crossover_frequency_hz"), 4.0);
  EXPECT_EQ(j.at("bandwidth_hz"), 5.0);
  EXPECT_EQ(j.at("phase_lag_2hz_deg"), 6.0);
  EXPECT_EQ(j.at("phase_lag_3hz_deg"), 7.0);
  EXPECT_EQ(j.at("magnitude_2hz"), 8.0);
  EXPECT_EQ(j.at("magnitude_3hz"), 9.0);
  EXPECT_EQ(j.at("dc_gain"), 10.0);
  // A loop without crossovers: infinite margins and NaN frequencies are null, never a number.
  const Json none = LoopReportToJson(LoopReport{});
  EXPECT_TRUE(none.at("gain_margin_db").is_null());
  EXPECT_TRUE(none.at("phase_margin_deg").is_null());
  EXPECT_TRUE(none.at("crossover_frequency_hz").is_null());
}

// The report Synthesize stores in the config is SynthesisReportToJson of its result, and the
// written config carries it per DOF beside the gains.
TEST(SynthesisReport, ConfigCarriesTheTypedReport) {
  const Design design = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  const SynthesisResult r = Synthesize(design);
  EXPECT_EQ(r.config.raw, SynthesisReportToJson(r));
  EXPECT_EQ(r.design_path, design.path);
  EXPECT_EQ(r.meso_source, "design");
  const Json written = config::ControllerConfigToJson(r.config);
  ASSERT_EQ(r.dofs.size(), design.dofs.size());
  for (const DofSynthesisSummary& s : r.dofs) {
    SCOPED_TRACE(s.name);
    const Json& dof = written.at("dofs").at(s.name);
    EXPECT_EQ(dof.at("report"), DofReportToJson(s));
    EXPECT_EQ(dof.at("report").at("sampled"), LoopReportToJson(s.sampled_loop));
    EXPECT_EQ(dof.at("report").at("riccati").size(), s.riccati_reports.size());
    EXPECT_EQ(dof.at("closed_loop_poles"), ClosedLoopPolesToJson(s));
    EXPECT_EQ(dof.at("closed_loop_poles").at("sampled").size(),
              static_cast<size_t>(s.sampled_loop.closed_loop_poles.size()));
    EXPECT_EQ(dof.at("discretization_method"), config::ToString(s.method));
  }
  EXPECT_EQ(written.at("generator"), r.generator);
  EXPECT_EQ(written.at("meso").at("source"), "design");
}

TEST(SynthesisCli, RiccatiEquationOptionFromTheEnum) {
  const std::string problem = vsds::testing::SourceDir() + "/data/riccati/darex_1_3.json";
  const auto flag = vsds::testing::RunVsds({"riccati", "--problem", problem, "--discrete"});
  ASSERT_EQ(flag.exit_status, 0) << flag.err;
  const auto named =
      vsds::testing::RunVsds({"riccati", "--problem", problem, "--equation", "dare"});
  ASSERT_EQ(named.exit_status, 0) << named.err;
  EXPECT_EQ(Json::parse(named.out).at("equation"), "DARE");
  EXPECT_EQ(Json::parse(named.out).at("X"), Json::parse(flag.out).at("X"));
  EXPECT_EQ(
      vsds::testing::RunVsds({"riccati", "--problem", problem, "--equation", "DARE"}).exit_status,
      0);
  // Names only (not the enum's integers), refused with the accepted ones.
  for (const char* bad : {"lyapunov", "1"}) {
    const auto r = vsds::testing::RunVsds({"riccati", "--problem", problem, "--equation", bad});
    EXPECT_EQ(r.exit_status, 2) << bad;
    EXPECT_NE(r.err.find("expected care or dare"), std::string::npos) << r.err;
  }
  // --discrete is --equation dare: both at once is a usage error.
  EXPECT_EQ(
      vsds::testing::RunVsds({"riccati", "--problem", problem, "--discrete", "--equation", "care"})
          .exit_status,
      2);
}

TEST(SynthesisCli, DiscretizationOptionFromTheEnum) {
  const std::string dir = vsds::testing::MakeTempDir("synth_types_cli");
  const std::string design = vsds::testing::SourceDir() + "/data/designs/default.json";
  for (const char* bad : {"euler", "1", "DARE"}) {
    const auto r = vsds::testing::RunVsds(
        {"synthesize", "--design", design, "--discretization", bad, "--out", dir + "/c.json"});
    EXPECT_EQ(r.exit_status, 2) << bad;
    EXPECT_NE(r.err.find(config::UnknownDiscretizationMessage(bad)), std::string::npos) << r.err;
  }
}

}  // namespace
}  // namespace vsds::synthesis
