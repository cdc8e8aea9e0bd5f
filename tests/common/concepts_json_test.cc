// The shared concepts' JSON blocks (common/concepts_json.h): the one reader of limits and virtual
// laws refuses what would otherwise silently fall back to a default (issue 19, "lax parsing").
#include "common/concepts_json.h"

#include <gtest/gtest.h>

#include <string>

#include "common/error.h"

namespace vsds {
namespace {

JsonReader Reader(const Json& j) { return JsonReader(j, "limits.json"); }

TEST(ConceptsJson, LimitsReadOverDefaults) {
  const Json j = ParseJson(R"({"voltage_max_v": 5, "position_max": 0.05})", "limits.json");
  const Limits defaults = DefaultLimits("plunge");
  const Limits l = ReadLimits(Reader(j), &defaults);
  EXPECT_EQ(l.voltage_max_v, 5.0);
  EXPECT_EQ(l.position_max, 0.05);
  EXPECT_EQ(l.force_max, defaults.force_max);  // omitted: the one default
}

TEST(ConceptsJson, MisspeltLimitIsRefusedNotDefaulted) {
  // "force_mx" would leave force_max at its default: a limit the user thinks is set is not.
  const Json j = ParseJson(R"({"voltage_max_v": 5, "force_mx": 20})", "limits.json");
  const Limits defaults = DefaultLimits("plunge");
  try {
    ReadLimits(Reader(j), &defaults);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("limits.json"), std::string::npos) << what;
    EXPECT_NE(what.find("force_mx"), std::string::npos) << what;
  }
}

TEST(ConceptsJson, MisspeltVirtualLawKeyIsRefused) {
  const Json j =
      ParseJson(R"({"stiffness_poly": [50, 0, 300], "dampin": 14, "damping": 14})", "law.json");
  try {
    ReadVirtualLaw(JsonReader(j, "law.json"));
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dampin"), std::string::npos) << e.what();
  }
  const Json ok = ParseJson(R"({"stiffness_poly": [50, 0, 300], "damping": 14})", "law.json");
  EXPECT_EQ(ReadVirtualLaw(JsonReader(ok, "law.json")).damping, 14.0);
}

}  // namespace
}  // namespace vsds
