// The flutter boundary's one JSON writer and reader (analysis/flutter_json.h): a computed
// boundary written and read back keeps every number it writes exactly (a double round-trips
// through JSON text), a boundary not found is null and reads back as not found, and a missing
// key or a speed without its frequency is an InputError naming the key path.
#include "analysis/flutter_json.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "sim/scenario.h"
#include "testing/test_paths.h"

namespace vsds::analysis {
namespace {

FlutterResult ThroughText(const FlutterResult& f) {
  const Json j = ParseJson(f.ToJson(), "flutter.json");
  return FlutterResultFromJson(JsonReader(j, "flutter.json", "scenarios[0].flutter"));
}

TEST(FlutterJson, AComputedBoundaryRoundTripsExactly) {
  const sim::Scenario s = sim::LoadScenario(testing::SourceDir() + "/data/scenarios/case1.json");
  const FlutterResult f = FindFlutterBoundary(s, {});
  ASSERT_TRUE(f.found);
  const FlutterResult r = ThroughText(f);
  EXPECT_TRUE(r.found);
  EXPECT_EQ(r.flutter_speed_mps, f.flutter_speed_mps);
  EXPECT_EQ(r.flutter_frequency_hz, f.flutter_frequency_hz);
  EXPECT_EQ(r.divergence_speed_mps, f.divergence_speed_mps);
  EXPECT_EQ(r.speed_min_mps, f.speed_min_mps);
  EXPECT_EQ(r.speed_max_mps, f.speed_max_mps);
  EXPECT_EQ(FlutterResultToJson(r), FlutterResultToJson(f));
}

TEST(FlutterJson, NotFoundIsNullAndReadsBackAsNotFound) {
  FlutterResult f;
  f.speed_min_mps = 0.1;
  f.speed_max_mps = 60;
  f.divergence_speed_mps = 42.5;
  const Json j = FlutterResultToJson(f);
  EXPECT_TRUE(j.at("flutter_speed_mps").is_null());
  EXPECT_TRUE(j.at("flutter_frequency_hz").is_null());
  const FlutterResult r = ThroughText(f);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.divergence_speed_mps, 42.5);
}

TEST(FlutterJson, AMissingKeyOrAHalfBoundaryIsNamed) {
  FlutterResult f;
  f.found = true;
  f.flutter_speed_mps = 13.98;
  f.flutter_frequency_hz = 1.82;
  const Json good = FlutterResultToJson(f);
  for (const char* key : {"flutter_speed_mps", "divergence_speed_mps", "speed_range_mps"}) {
    Json j = good;
    j.erase(key);
    try {
      FlutterResultFromJson(JsonReader(j, "results.json", "scenarios[1].flutter"));
      ADD_FAILURE() << "no error for a missing " << key;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("results.json: key 'scenarios[1].flutter." +
                                           std::string(key) + "'"),
                std::string::npos)
          << e.what();
    }
  }
  Json half = good;
  half["flutter_frequency_hz"] = nullptr;
  EXPECT_THROW(FlutterResultFromJson(JsonReader(half, "results.json")), InputError);
}

}  // namespace
}  // namespace vsds::analysis
