// End-to-end: the whole workflow (chirp → identify → MESO tuning → synthesize → run → flutter →
// report) on the simulated rig with shortened durations, asserting the source's claims in numbers.
#include "demo/demo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "common/json_io.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::demo {
namespace {

double Get(const Json& j, const char* a, const char* b) { return j.at(a).at(b).get<double>(); }

void CheckEveryArtifactIsWritten([[maybe_unused]] const DemoSummary& summary,
                                 [[maybe_unused]] const std::string& out) {
  ASSERT_TRUE(summary.run);
  for (const char* f :
       {"chirp_plunge.csv", "chirp_pitch_validation.csv", "model_plunge.json", "model_pitch.json",
        "meso.json", "design.json", "controller.json", "summary_case1_uie-lqg.json",
        "summary_case2_lqg.json", "design_fidelity.json", "controller_fidelity.json",
        "summary_case1_uie-lqg-fidelity.json", "summary_case2_ideal.json",
        "summary_case1_uie-lqg_realtime.json", "flutter_case1_vg.csv", "results.json", "REPORT.md",
        "friction.json"}) {
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  }
  EXPECT_EQ(summary.steps.size(), 9u);
  // Issue 15: the demo's friction estimate becomes the feedforward of the fidelity design's
  // friction variant, which the fidelity runs and the campaign use; both carry the fidelity
  // design's velocity gain correction (data/designs/fidelity.json).
  const Json with = ReadJsonFile(out + "/controller_fidelity_friction.json");
  const Json without = ReadJsonFile(out + "/controller_fidelity.json");
  for (const char* dof : {"plunge", "pitch"}) {
    EXPECT_TRUE(with["dofs"][dof].contains("friction_compensation")) << dof;
    EXPECT_FALSE(without["dofs"][dof].contains("friction_compensation")) << dof;
  }
  for (const Json* c : {&with, &without}) {
    EXPECT_EQ((*c)["velocity_gain_correction_hz"].get<double>(), 20.0);
  }
  EXPECT_EQ(ReadJsonFile(out + "/summary_case1_uie-lqg-fidelity.json")["config_hash"],
            with["content_hash"]);
  // The report names that controller (by the run's hash, demo_report.cc FidelityRunConfig).
  EXPECT_NE(vsds::testing::ReadTextFile(out + "/REPORT.md")
                .find("UIE-LQG with the fidelity design (`controller_fidelity_friction.json`)"),
            std::string::npos);
}

void CheckBothDriveModelsFitAtLeast90Percent([[maybe_unused]] const DemoSummary& summary,
                                             [[maybe_unused]] const std::string& out) {
  for (const char* dof : {"plunge", "pitch"}) {
    const Json& r = summary.results["identification"][dof];
    EXPECT_GE(r["estimation_percent"].get<double>(), 90.0) << dof;
    EXPECT_GE(r["validation_percent"].get<double>(), 90.0) << dof;
    // The identified model is the rig's drive model (issue 6: within 10 % in poles and DC gain).
    EXPECT_LE(r["pole_relative_error"].get<double>(), 0.10) << dof;
    EXPECT_NEAR(r["dc_gain"].get<double>() / r["true_dc_gain"].get<double>(), 1.0, 0.10) << dof;
  }
}

void CheckUieLqgReachesTheIdealLimitCycleAndLqgSuppressesIt(
    [[maybe_unused]] const DemoSummary& summary, [[maybe_unused]] const std::string& out) {
  for (const Json& sc : summary.results["scenarios"]) {
    const std::string name = sc["name"];
    const Json& ideal = sc["runs"]["ideal"]["flutter"];
    const Json& uie = sc["runs"]["uie-lqg"]["flutter"];
    const Json& lqg = sc["runs"]["lqg"]["flutter"];
    ASSERT_TRUE(ideal["lco"].get<bool>()) << name << ": the ideal springs must flutter";
    EXPECT_TRUE(uie["lco"].get<bool>()) << name;
    const double ratio_a =
        uie["alpha_amplitude_rad"].get<double>() / ideal["alpha_amplitude_rad"].get<double>();
    const double ratio_h =
        uie["h_amplitude_m"].get<double>() / ideal["h_amplitude_m"].get<double>();
    // The source's claim: the LCO develops (at least half the ideal amplitude, where standard LQG
    // stays below half). Fidelity to the ideal springs is the fidelity design's, checked to 2 %
    // below; this source-structure design's force loop leaves its LCO 10-30 % large.
    EXPECT_GE(ratio_a, 0.5) << name;
    EXPECT_GE(ratio_h, 0.5) << name;
    // The rig must have tracked the scenario's own law (a design that bakes in another case's law
    // makes the comparison with the ideal springs meaningless; vsds run warns about it).
    for (const char* ctrl : {"uie-lqg", "lqg"}) {
      for (const Json& w : sc["runs"][ctrl].value("warnings", Json::array())) {
        EXPECT_EQ(w.get<std::string>().find("virtual law"), std::string::npos)
            << name << " " << ctrl << ": " << w.get<std::string>();
      }
    }
    // Standard LQG: the rig's inertia and friction leak into the felt force and flutter does not
    // develop: its oscillation stays well below the ideal amplitude (half, at most).
    EXPECT_LT(lqg["alpha_amplitude_rad"].get<double>(),
              0.5 * ideal["alpha_amplitude_rad"].get<double>())
        << name;
    // No FAULT, neither in the run nor in the ramped stop.
    for (const char* ctrl : {"uie-lqg", "lqg"}) {
      EXPECT_TRUE(sc["runs"][ctrl]["safe_stop"].is_null())
          << name << " " << ctrl << ": " << sc["runs"][ctrl]["safe_stop"].dump();
    }
  }
}

void CheckUieLqgTracksAtLeastThreeTimesBetterThanLqg([[maybe_unused]] const DemoSummary& summary,
                                                     [[maybe_unused]] const std::string& out) {
  for (const Json& sc : summary.results["scenarios"]) {
    const std::string name = sc["name"];
    for (const char* dof : {"plunge", "pitch"}) {
      const double uie = Get(sc["runs"]["uie-lqg"], "tracking_nrmse_percent", dof);
      const double lqg = Get(sc["runs"]["lqg"], "tracking_nrmse_percent", dof);
      EXPECT_GE(lqg, 3.0 * uie) << name << " " << dof << ": LQG " << lqg << " %, UIE-LQG " << uie;
      // The source's claim: displacement-to-force phase lag at most 4 degrees at the 2-3 Hz LCO
      // (either sign: a lead adds damping the ideal spring does not have).
      const double lag = Get(sc["runs"]["uie-lqg"], "phase_lag_deg", dof);
      EXPECT_LE(std::abs(lag), 4.0) << name << " " << dof;
    }
  }
}

// The fidelity design (data/designs/fidelity.json) against the ideal springs at both scenarios'
// airspeeds (1.06 and 1.04 times the onset): issue 15's bounds, α and h amplitude within 2 % and
// the LCO frequency within 0.5 %. Both DOFs' force loops met the requirement by raising the
// integral weight (the given weights do not: factor > 1).
void CheckFidelityDesignMatchesTheIdealSprings([[maybe_unused]] const DemoSummary& summary,
                                               [[maybe_unused]] const std::string& out) {
  for (const Json& sc : summary.results["scenarios"]) {
    const std::string name = sc["name"];
    const Json& ideal = sc["runs"]["ideal"]["flutter"];
    const Json& fid = sc["runs"]["uie-lqg-fidelity"]["flutter"];
    ASSERT_TRUE(fid["lco"].get<bool>()) << name;
    for (const char* k : {"alpha_amplitude_rad", "h_amplitude_m"}) {
      EXPECT_NEAR(fid[k].get<double>() / ideal[k].get<double>(), 1.0, 0.02) << name << " " << k;
    }
    EXPECT_NEAR(fid["frequency_hz"].get<double>() / ideal["frequency_hz"].get<double>(), 1.0, 0.005)
        << name;
  }
  for (const char* dof : {"plunge", "pitch"}) {
    const Json& s = summary.results["synthesis_fidelity"][dof];
    EXPECT_GT(s["integral_weight_scale"].get<double>(), 1.0) << dof;
    EXPECT_LE(s["sensitivity_2hz"].get<double>(), 0.01) << dof;
    EXPECT_LE(s["sensitivity_peak"].get<double>(), 2.0) << dof;
  }
}

// The campaign step (issue 15): both scenarios swept, the ideal springs' bisected onset near the
// linear boundary. 2 %: the shortened campaign's 2 % bisection bracket (its midpoint within 1 %)
// plus the criterion's wider ambiguous band over 20 s runs.
void CheckCampaignFindsTheIdealOnset([[maybe_unused]] const DemoSummary& summary,
                                     [[maybe_unused]] const std::string& out) {
  ASSERT_EQ(summary.results["campaign"].size(), 2u);
  for (const Json& c : summary.results["campaign"]) {
    const Json& b = c["onset"]["ideal"]["bisection"];
    ASSERT_TRUE(b.is_number()) << c["name"] << ": " << c["onset"]["ideal"]["bisection_note"];
    EXPECT_NEAR(b.get<double>() / c["linear_onset_mps"].get<double>(), 1.0, 0.02) << c["name"];
    EXPECT_TRUE(std::filesystem::exists(out + "/" + c["sweep_file"].get<std::string>()));
    // The onset over seeds: UIE-LQG bisected per seed, the ideal springs once (they ignore it).
    EXPECT_EQ(c["onset"]["uie-lqg"]["seeds"]["chains"].get<int>(), 2) << c["name"];
    EXPECT_EQ(c["onset"]["ideal"]["seeds"]["chains"].get<int>(), 1) << c["name"];
    EXPECT_EQ(c["onset"]["ideal"]["seeds"]["mean_mps"].get<double>(), b.get<double>());
  }
}

// The campaign's tap ensemble (issue 15): below flutter (0.9x) UIE-LQG's flutter mode is measured
// over `campaign_taps` seeded taps, the ideal springs' once (they ignore the seed), and the
// report states the ensemble ratio with its standard error.
void CheckCampaignMeasuresATapEnsembleBelowFlutter([[maybe_unused]] const DemoSummary& summary,
                                                   [[maybe_unused]] const std::string& out,
                                                   int taps) {
  for (const Json& c : summary.results["campaign"]) {
    const Json& p = c["points"][0];  // 0.9 x
    ASSERT_TRUE(p["uie-lqg"].contains("ensemble")) << c["name"];
    const Json& v = p["uie-lqg"]["ensemble"];
    const Json& i = p["ideal"]["ensemble"];
    EXPECT_EQ(v["taps"].get<int>(), taps) << c["name"];
    EXPECT_FALSE(v["deterministic"].get<bool>());
    EXPECT_TRUE(i["deterministic"].get<bool>());
    ASSERT_GE(v["fitted"].get<int>(), 2) << c["name"];
    EXPECT_GT(v["damping_standard_error"].get<double>(), 0.0) << c["name"];
  }
  const std::string md = vsds::testing::ReadTextFile(out + "/REPORT.md");
  EXPECT_NE(md.find(" taps) |"), std::string::npos);
}

void CheckReportStatesTheClaimsWithNumbers([[maybe_unused]] const DemoSummary& summary,
                                           [[maybe_unused]] const std::string& out) {
  const std::string md = vsds::testing::ReadTextFile(out + "/REPORT.md");
  EXPECT_NE(md.find("What matches the source's claims"), std::string::npos);
  EXPECT_NE(md.find("| case1 |"), std::string::npos);
  EXPECT_NE(md.find("| case2 |"), std::string::npos);
  // Numbers are formatted by the report; a non-finite one would print as "nan" / "inf" or, through
  // its formatter, "n/a": none may appear in the tables of a complete run.
  for (const char* bad : {" nan", "-nan", " inf", "n/a"}) {
    EXPECT_EQ(md.find(bad), std::string::npos) << "'" << bad << "' in the report";
  }
}

// One demo run (about a minute) serves every check: each check is a function, not its own TEST,
// because CTest runs every TEST in a process of its own and would repeat the whole workflow.
TEST(DemoEndToEnd, WholeWorkflowOnTheSimulatedRigMeetsTheClaims) {
  DemoOptions o;
  o.out_dir = vsds::testing::MakeTempDir("demo");
  // Shortened: 10 s chirps still sweep 1-100 Hz; 40 s runs let the LCO grow (it settles within
  // ~10 s from α0 = 0.01 rad) and leave the last quarter for the metrics; a smaller NLopt budget.
  o.chirp_duration_s = 10;
  o.run_duration_s = 40;
  // The real-time run is only exercised (its timing figures are never asserted: a loaded CI
  // machine may even fault it on the overrun budget, which the report then states).
  o.realtime_run_s = 2;
  o.meso_global_evaluations = 200;
  o.meso_local_evaluations = 60;
  o.make_figures = false;
  // The campaign at two airspeeds, 20 s runs, a 2 % bisection bracket: the step runs end to end.
  o.campaign_factors = {0.9, 1.1};
  o.campaign_run_s = 20;
  o.campaign_bisection_tolerance = 0.02;
  // Three taps: the ensemble's mechanism end to end at a small cost (four extra 20 s runs).
  o.campaign_taps = 3;
  // Two onset seeds: the seeds' mean in results.json (a second chain of about four 20 s runs).
  o.campaign_onset_seeds = 2;
  const DemoSummary summary = RunDemo(o, nullptr);
  {
    SCOPED_TRACE("EveryArtifactIsWritten");
    CheckEveryArtifactIsWritten(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("BothDriveModelsFitAtLeast90Percent");
    CheckBothDriveModelsFitAtLeast90Percent(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("UieLqgReachesTheIdealLimitCycleAndLqgSuppressesIt");
    CheckUieLqgReachesTheIdealLimitCycleAndLqgSuppressesIt(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("UieLqgTracksAtLeastThreeTimesBetterThanLqg");
    CheckUieLqgTracksAtLeastThreeTimesBetterThanLqg(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("FidelityDesignMatchesTheIdealSprings");
    CheckFidelityDesignMatchesTheIdealSprings(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("CampaignFindsTheIdealOnset");
    CheckCampaignFindsTheIdealOnset(summary, o.out_dir);
  }
  {
    SCOPED_TRACE("CampaignMeasuresATapEnsembleBelowFlutter");
    CheckCampaignMeasuresATapEnsembleBelowFlutter(summary, o.out_dir, o.campaign_taps);
  }
  {
    SCOPED_TRACE("ReportStatesTheClaimsWithNumbers");
    CheckReportStatesTheClaimsWithNumbers(summary, o.out_dir);
  }
}

}  // namespace
}  // namespace vsds::demo
