// The typed sections of results.json (demo/demo_results.h): each struct written and read back is
// equal to itself (every field, exactly: a double round-trips through JSON text), a missing key is
// an InputError naming the key and the file, and the report rebuilt from the committed
// results.json through the readers is the committed REPORT.md.
#include "demo/demo_results.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "common/read_file.h"
#include "demo/demo.h"
#include "testing/test_paths.h"

namespace vsds::demo {
namespace {

// Through the text, as results.json is: what the file holds, not the in-memory Json.
Json ThroughText(const Json& j) { return ParseJson(j.dump(2), "results.json"); }

// Removing `key` from the object at `object_path` of `j` must make the reader fail naming
// "<file>" and the full key path.
template <typename Read>
void ExpectMissingKeyNamed(Json j, const std::vector<std::string>& object_path,
                           const std::string& key, const std::string& expected_path, Read read) {
  Json* node = &j;
  for (const std::string& k : object_path) node = &(*node)[k];
  ASSERT_EQ(node->erase(key), 1u) << key;
  try {
    read(j);
    ADD_FAILURE() << "no error for a missing " << expected_path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("results.json"), std::string::npos) << what;
    EXPECT_NE(what.find(expected_path), std::string::npos) << what;
  }
}

DriveIdentification SampleIdentification() {
  DriveIdentification d;
  d.model = "model_plunge.json";
  d.estimation_percent = 94.83639502409397;
  d.validation_percent = 94.9562584102564;
  d.poles = {{-87.44282952226764, 305.65985833678087, 50.59880759376513, 0.2750451881819777},
             {-87.44282952226764, -305.65985833678087, 50.59880759376513, 0.2750451881819777}};
  d.true_poles = {{-87.3455, 305.7652539608613, 50.61067804660115, 0.27467460659256515}};
  d.pole_relative_error = 4.511428696310568e-4;
  d.input_delay_s = 9.7361318191991e-05;
  d.input_delay_std_s = 1.1844450547161867e-06;
  d.true_input_delay_s = 1e-4;
  d.dc_gain = 4.115824858940404;
  d.true_dc_gain = 4.117325229256869;
  d.warnings = {"a warning"};
  d.seconds = 1.275052612;
  d.validation_fit_recomputed_percent = 94.95626148192477;
  d.residual_whiteness = {false, 0.9889050804183913, 0.005759715021901726, 50, 50};
  d.input_residual = {true, 0.018919772616467784, 0.04674057839618056, 0, 101};
  d.frequency_median_relative_error = 0.010571088484105203;
  return d;
}

TEST(DemoResults, DriveIdentificationRoundTripsAndNamesAMissingKey) {
  const DriveIdentification d = SampleIdentification();
  const auto read = [](const Json& j) {
    return DriveIdentificationFromJson(j, "results.json", "identification.plunge");
  };
  const Json j = ThroughText(DriveIdentificationToJson(d));
  EXPECT_TRUE(read(j) == d);
  DriveIdentification other = d;
  other.input_residual.lags = 100;  // the comparison sees a nested field
  EXPECT_FALSE(read(j) == other);
  ExpectMissingKeyNamed(j, {}, "validation_percent", "identification.plunge.validation_percent",
                        read);
  ExpectMissingKeyNamed(j, {"residual_whiteness"}, "pass",
                        "identification.plunge.residual_whiteness.pass", read);
  Json no_pole_key = j;
  no_pole_key["true_poles"][0].erase("imag");
  EXPECT_THROW(
      {
        try {
          read(no_pole_key);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("identification.plunge.true_poles[0].imag"),
                    std::string::npos)
              << e.what();
          throw;
        }
      },
      InputError);
}

TEST(DemoResults, SynthesisFiguresRoundTripANonFiniteMarginAsNaNAndNameAMissingKey) {
  SynthesisFigures s{0.9981, 0.0019, 11.2, 48.5, 95.0, -1.25, -2.5,
                     0.02,   0.045,  1.9,  3.5,  9.75, 60.25};
  const auto read = [](const Json& j) {
    return SynthesisFiguresFromJson(j, "results.json", "synthesis.pitch");
  };
  EXPECT_TRUE(read(ThroughText(SynthesisFiguresToJson(s))) == s);
  // An infinite gain margin is written as null (JSON has no infinity) and read back as NaN, which
  // the report prints as "n/a"; the key is still required.
  s.lqg_gain_margin_db = INFINITY;
  const Json j = ThroughText(SynthesisFiguresToJson(s));
  EXPECT_TRUE(j.at("lqg_gain_margin_db").is_null());
  EXPECT_TRUE(std::isnan(read(j).lqg_gain_margin_db));
  ExpectMissingKeyNamed(j, {}, "sensitivity_2hz", "synthesis.pitch.sensitivity_2hz", read);
}

CampaignCase SampleCampaign() {
  CampaignCase c;
  c.name = "case1";
  c.linear_onset_mps = 13.983131991699334;
  c.sweep_file = "sweep_case1/sweep.csv";
  c.lqg_sweep_file = "sweep_case1_lqg/sweep.csv";
  c.run_duration_s = 60;
  c.bisection_tolerance = 2e-3;
  c.onset_ideal = CampaignOnset{13.996241177941553,
                                13.983131991699334,
                                14.00935036418377,
                                "",
                                13.98953999564723,
                                "straight line",
                                1,
                                1,
                                13.996241177941553,
                                0.0,
                                0.0};
  // Eight seeds, none bracketed: no mean, and NaN spreads (written as null, read back as NaN).
  c.onset_uie_lqg = CampaignOnset{
      std::nullopt, 13.8, 13.9, "not bracketed", std::nullopt, "-", 8, 0, std::nullopt, NAN, NAN};
  campaign::PointFigures ideal{
      false,       false,   5.5e-43,      4.1e-42,
      1.6,         6.3e-43, std::nullopt, campaign::LinearModeFigures{1.686, 0.186},
      std::nullopt};
  campaign::PointFigures uie{
      true,
      true,
      2.5e-5,
      1.9e-4,
      1.66,
      4.9e-5,
      campaign::FlutterModeFigures{1.6609, 0.0018, 0.1974, 0.0012},
      std::nullopt,
      campaign::EnsembleFigures{8, 8, false, 1.6587, 0.0059, 0.0021, 0.198, 0.0044, 0.0015}};
  c.points = {{0.8, 11.186505593359469, ideal, uie, std::nullopt},
              {1.1, 15.38, std::nullopt, uie, ideal}};
  return c;
}

TEST(DemoResults, CampaignCaseRoundTripsItsNullsAndNamesAMissingKey) {
  const CampaignCase c = SampleCampaign();
  const auto read = [](const Json& j) {
    return CampaignCaseFromJson(j, "results.json", "campaign[0]");
  };
  const Json j = ThroughText(CampaignCaseToJson(c));
  EXPECT_TRUE(j.at("points")[0].at("lqg").is_null());
  EXPECT_TRUE(j.at("points")[0].at("ideal").at("flutter_mode").is_null());
  EXPECT_FALSE(j.at("points")[0].at("uie-lqg").contains("linear_flutter_mode"));
  EXPECT_TRUE(read(j) == c);
  ExpectMissingKeyNamed(j, {"onset", "ideal"}, "extrapolation_note",
                        "campaign[0].onset.ideal.extrapolation_note", read);
  Json no_point_key = j;
  no_point_key["points"][1]["uie-lqg"]["flutter_mode"].erase("damping_ratio");
  try {
    read(no_point_key);
    ADD_FAILURE() << "no error for a missing damping_ratio";
  } catch (const InputError& e) {
    EXPECT_NE(
        std::string(e.what()).find("campaign[0].points[1].uie-lqg.flutter_mode.damping_ratio"),
        std::string::npos)
        << e.what();
  }
}

// The committed demo folder: REPORT.md rebuilt from its results.json (through the typed readers)
// is the committed REPORT.md, byte for byte. The figures are only checked for existence, so empty
// files with their names stand in for them.
TEST(DemoResults, TheReportRebuiltFromTheCommittedResultsIsTheCommittedReport) {
  const std::string demo = testing::SourceDir() + "/reports/demo";
  if (!std::filesystem::exists(demo + "/results.json")) GTEST_SKIP() << "no committed demo";
  const std::string out = testing::MakeTempDir("demo_report");
  for (const auto& e : std::filesystem::directory_iterator(demo)) {
    if (e.path().extension() == ".png") std::ofstream(out + "/" + e.path().filename().string());
  }
  WriteReport(out, ReadJsonFile(demo + "/results.json"));
  EXPECT_EQ(ReadRegularFile(out + "/REPORT.md", "report"),
            ReadRegularFile(demo + "/REPORT.md", "report"));
  std::filesystem::remove_all(out);
}

// Every typed section of the committed results.json, read and written again, is the section as
// the demo wrote it (same keys, same values): the writers and readers agree with the file.
TEST(DemoResults, TheCommittedSectionsReadAndWrittenAgainAreUnchanged) {
  const std::string demo = testing::SourceDir() + "/reports/demo";
  if (!std::filesystem::exists(demo + "/results.json")) GTEST_SKIP() << "no committed demo";
  const Json R = ReadJsonFile(demo + "/results.json");
  for (const char* dof : {"plunge", "pitch"}) {
    const Json& d = R.at("identification").at(dof);
    EXPECT_EQ(DriveIdentificationToJson(DriveIdentificationFromJson(d, "results.json", dof)), d);
    for (const char* key : {"synthesis", "synthesis_fidelity", "synthesis_fidelity_friction"}) {
      const Json& s = R.at(key).at(dof);
      EXPECT_EQ(SynthesisFiguresToJson(SynthesisFiguresFromJson(s, "results.json", key)), s);
    }
  }
  ASSERT_EQ(R.at("campaign").size(), 2u);
  for (const Json& c : R.at("campaign")) {
    EXPECT_EQ(CampaignCaseToJson(CampaignCaseFromJson(c, "results.json", "campaign")), c);
  }
  // The sections the report read by key before they were typed: options, steps, chirps, the MESO
  // section (the observers' comparison through observer_tuning's reader), every scenario (its
  // runs, their realized springs through campaign's reader, the flutter boundary through
  // analysis') and the real-time run.
  const JsonReader root(R, "results.json");
  EXPECT_EQ(RecordedOptionsToJson(RecordedOptionsFromJson(root.Child("options"))), R.at("options"));
  EXPECT_EQ(StepsToJson(StepsFromJson(root, "steps")), R.at("steps"));
  for (const char* dof : {"plunge", "pitch"}) {
    for (const char* log : {"estimation", "validation"}) {
      const JsonReader c = root.Child("chirp").Child(dof).Child(log);
      EXPECT_EQ(ChirpRecordToJson(ChirpRecordFromJson(c)), c.Raw()) << dof << " " << log;
    }
  }
  EXPECT_EQ(MesoResultsToJson(MesoResultsFromJson(root.Child("meso"))), R.at("meso"));
  const std::vector<JsonReader> scenarios = root.GetObjects("scenarios");
  ASSERT_EQ(scenarios.size(), 2u);
  for (const JsonReader& sc : scenarios) {
    EXPECT_EQ(ScenarioResultsToJson(ScenarioResultsFromJson(sc)), sc.Raw()) << sc.path();
  }
  EXPECT_EQ(DemoRunToJson(DemoRunFromJson(R.at("realtime_run"), "results.json", "realtime_run")),
            R.at("realtime_run"));
}

// A number the report reads, removed from the committed results.json: the error names the file
// and the key's full path (before these sections were typed, only the last key was named: "key
// 'loop': missing"), and no report is written.
TEST(DemoResults, AMissingKeyOfEveryTypedSectionIsNamedByItsFullPath) {
  const std::string demo = testing::SourceDir() + "/reports/demo";
  if (!std::filesystem::exists(demo + "/results.json")) GTEST_SKIP() << "no committed demo";
  const Json committed = ReadJsonFile(demo + "/results.json");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/options/run_duration_s", "options.run_duration_s"},
      {"/steps/3/seconds", "steps[3].seconds"},
      {"/warnings", "warnings"},
      {"/chirp/pitch/validation/true_drive_model_fit_percent",
       "chirp.pitch.validation.true_drive_model_fit_percent"},
      {"/meso/p2", "meso.p2"},
      {"/meso/comparison/2/standstill/plunge/rms_counts_per_s",
       "meso.comparison[2].standstill.plunge.rms_counts_per_s"},
      {"/meso/comparison/1/frequencies/0/plunge/phase_lag_deg",
       "meso.comparison[1].frequencies[0].plunge.phase_lag_deg"},
      {"/scenarios/0/airspeed_mps", "scenarios[0].airspeed_mps"},
      {"/scenarios/0/flutter/flutter_frequency_hz", "scenarios[0].flutter.flutter_frequency_hz"},
      {"/scenarios/1/runs/uie-lqg-fidelity/realized_springs/dofs/pitch/tracking_nrmse_percent/loop",
       "scenarios[1].runs.uie-lqg-fidelity.realized_springs.dofs.pitch.tracking_nrmse_percent."
       "loop"},
      {"/scenarios/1/runs/uie-lqg/realized_springs/dofs/plunge/stiffness_terms/0/error_percent",
       "scenarios[1].runs.uie-lqg.realized_springs.dofs.plunge.stiffness_terms[0].error_percent"},
      {"/campaign/1/points/2/ideal/sustained", "campaign[1].points[2].ideal.sustained"},
  };
  const std::string out = testing::MakeTempDir("demo_report_missing_paths");
  for (const auto& [pointer, path] : cases) {
    Json R = committed;
    const Json::json_pointer key(pointer);
    ASSERT_EQ(R.at(key.parent_pointer()).erase(key.back()), 1u) << pointer;
    try {
      WriteReport(out, R);
      ADD_FAILURE() << "no error for a missing " << path;
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("results.json"), std::string::npos) << what;
      EXPECT_NE(what.find("'" + path + "'"), std::string::npos) << what;
    }
  }
  EXPECT_FALSE(std::filesystem::exists(out + "/REPORT.md"));
  std::filesystem::remove_all(out);
}

// A key the report needs, removed from the committed results.json: an error naming it.
TEST(DemoResults, TheReportRefusesResultsWithAMissingKey) {
  const std::string demo = testing::SourceDir() + "/reports/demo";
  if (!std::filesystem::exists(demo + "/results.json")) GTEST_SKIP() << "no committed demo";
  Json R = ReadJsonFile(demo + "/results.json");
  R["synthesis_fidelity"]["pitch"].erase("integral_weight_scale");
  const std::string out = testing::MakeTempDir("demo_report_missing");
  try {
    WriteReport(out, R);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("synthesis_fidelity.pitch.integral_weight_scale"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out + "/REPORT.md"));
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace vsds::demo
