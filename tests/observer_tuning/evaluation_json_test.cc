// The observers' comparison (observer_tuning/evaluation.h): its one writer and its one reader.
// A computed score written and read back keeps every figure exactly (a double round-trips
// through JSON text), a non-finite figure is null and reads back as NaN, the committed demo's
// comparison reads and writes back unchanged, and a missing key is named by its full path.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "common/error.h"
#include "observer/meso.h"
#include "observer_tuning/evaluation.h"
#include "testing/test_paths.h"

namespace vsds::observer_tuning {
namespace {

Json ThroughText(const Json& j) { return ParseJson(j.dump(2), "results.json"); }

TEST(EvaluationJson, AComputedComparisonRoundTripsExactly) {
  const EvaluationSet set{EvaluationOptions{}};
  const Comparison c = CompareWithBaselines(observer::MesoParams{}, set);
  ASSERT_EQ(c.observers.size(), 4u);
  Json written = ThroughText(c.ToJson());
  const Json holder = {{"comparison", written}};
  const Comparison r = ComparisonFromJson(JsonReader(holder, "results.json", "meso"), "comparison");
  ASSERT_EQ(r.observers.size(), c.observers.size());
  for (size_t i = 0; i < c.observers.size(); ++i) {
    const ObserverScore &a = c.observers[i], &b = r.observers[i];
    EXPECT_EQ(b.observer, a.observer);
    EXPECT_EQ(b.tuning_objective, a.tuning_objective);
    EXPECT_EQ(b.validation_objective, a.validation_objective);
    ASSERT_EQ(b.motions.size(), a.motions.size());
    EXPECT_EQ(b.motions.back().dof[1].rms_velocity_error,
              a.motions.back().dof[1].rms_velocity_error);
    ASSERT_EQ(b.frequencies.size(), a.frequencies.size());
    EXPECT_EQ(b.frequencies[0].phase_lag_deg[0], a.frequencies[0].phase_lag_deg[0]);
    EXPECT_EQ(b.standstill_noise_counts_per_s[0], a.standstill_noise_counts_per_s[0]);
    EXPECT_EQ(b.mean_position_error_counts[1], a.mean_position_error_counts[1]);
  }
  EXPECT_EQ(r.ToJson(), written);
}

TEST(EvaluationJson, ANonFiniteFigureIsNullAndReadsBackAsNaN) {
  ObserverScore s;
  s.observer = "MESO";
  s.description = "p = 90 / 20000 / 80000";
  s.tuning_objective = 1.5;  // the rest NaN: nothing scored
  const Json j = ThroughText(ScoreToJson(s));
  EXPECT_TRUE(j.at("validation_objective_percent").is_null());
  const ObserverScore r = ScoreFromJson(JsonReader(j, "results.json"));
  EXPECT_EQ(r.tuning_objective, 1.5);
  EXPECT_TRUE(std::isnan(r.validation_objective));
  EXPECT_TRUE(std::isnan(r.standstill_noise[1]));
}

TEST(EvaluationJson, TheCommittedComparisonReadsBackAndAMissingKeyIsNamed) {
  const std::string path = testing::SourceDir() + "/reports/demo/results.json";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no committed demo";
  const Json R = ReadJsonFile(path);
  const JsonReader meso = JsonReader(R, "results.json").Child("meso");
  EXPECT_EQ(ComparisonFromJson(meso, "comparison").ToJson(), R.at("meso").at("comparison"));
  Json broken = R.at("meso");
  broken["comparison"][3]["motions"][1]["pitch"].erase("rms_true_velocity");
  try {
    ComparisonFromJson(JsonReader(broken, "results.json", "meso"), "comparison");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("meso.comparison[3].motions[1].pitch.rms_true_velocity"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace vsds::observer_tuning
