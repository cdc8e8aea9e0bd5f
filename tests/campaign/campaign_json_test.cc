// The campaign's JSON readers beside their writers: the realized springs (vsds.fidelity/1,
// campaign/fidelity.h) and a sweep point's figures (campaign/sweep.h), read from the committed
// demo's results.json (which the writers wrote) and written again unchanged; a sweep.json point
// carries the same figures; a missing key is an InputError naming its full path.
#include <gtest/gtest.h>

#include <filesystem>

#include "campaign/fidelity.h"
#include "campaign/sweep.h"
#include "common/error.h"
#include "testing/test_paths.h"

namespace vsds::campaign {
namespace {

std::string Demo() { return testing::SourceDir() + "/reports/demo"; }

template <typename Read>
void ExpectNamed(const Json& j, const std::string& path, Read read) {
  try {
    read(j);
    ADD_FAILURE() << "no error for a missing " << path;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("results.json: key '" + path + "'"), std::string::npos)
        << e.what();
  }
}

TEST(CampaignJson, TheCommittedRealizedSpringsReadAndWrittenAgainAreUnchanged) {
  if (!std::filesystem::exists(Demo() + "/results.json")) GTEST_SKIP() << "no committed demo";
  const Json R = ReadJsonFile(Demo() + "/results.json");
  int read = 0;
  for (const Json& sc : R.at("scenarios")) {
    for (const char* run : {"uie-lqg", "uie-lqg-fidelity"}) {
      const Json& j = sc.at("runs").at(run).at("realized_springs");
      const FidelityReport f = FidelityFromJson(JsonReader(j, "results.json"));
      EXPECT_EQ(FidelityToJson(f), j) << run;
      EXPECT_EQ(f.dofs[0].dof, "plunge");
      EXPECT_EQ(f.dofs[1].dof, "pitch");
      ++read;
    }
  }
  EXPECT_EQ(read, 4);
  Json j = R.at("scenarios")[0].at("runs").at("uie-lqg").at("realized_springs");
  j["dofs"]["pitch"]["damping"].erase("std");
  ExpectNamed(j, "springs.dofs.pitch.damping.std", [](const Json& x) {
    return FidelityFromJson(JsonReader(x, "results.json", "springs"));
  });
}

TEST(CampaignJson, TheCommittedPointFiguresReadAndWrittenAgainAreUnchanged) {
  if (!std::filesystem::exists(Demo() + "/results.json")) GTEST_SKIP() << "no committed demo";
  const Json R = ReadJsonFile(Demo() + "/results.json");
  int read = 0, with_mode = 0;
  for (const Json& c : R.at("campaign")) {
    for (const Json& row : c.at("points")) {
      for (const char* rig : {"ideal", "uie-lqg", "lqg"}) {
        if (row.at(rig).is_null()) continue;
        const PointFigures p = PointFiguresFromJson(JsonReader(row.at(rig), "results.json"));
        EXPECT_EQ(PointFiguresToJson(p), row.at(rig));
        with_mode += p.flutter_mode ? 1 : 0;
        ++read;
      }
    }
  }
  EXPECT_GT(read, 20);
  EXPECT_GT(with_mode, 0);  // the subcritical points carry their fitted flutter mode
  Json j = R.at("campaign")[0].at("points")[0].at("ideal");
  ASSERT_FALSE(j.at("flutter_mode").is_null());
  j["flutter_mode"].erase("damping_std");
  ExpectNamed(j, "p.flutter_mode.damping_std", [](const Json& x) {
    return PointFiguresFromJson(JsonReader(x, "results.json", "p"));
  });
  Json no_flag = R.at("campaign")[0].at("points")[0].at("ideal");
  no_flag.erase("sustained");
  ExpectNamed(no_flag, "p.sustained", [](const Json& x) {
    return PointFiguresFromJson(JsonReader(x, "results.json", "p"));
  });
}

// sweep.json writes each point's figures with the same writer: they read back as the point's.
TEST(CampaignJson, ASweepJsonPointCarriesItsFigures) {
  SweepOptions o;
  o.config_path = Demo() + "/controller.json";
  if (!std::filesystem::exists(o.config_path)) GTEST_SKIP() << "no committed demo";
  SweepResult r;
  SweepPoint p;
  p.rig = "sim";
  p.airspeed_mps = 12.5;
  p.figures = {false,
               false,
               1e-3,
               4e-3,
               1.3,
               2e-3,
               FlutterModeFigures{1.73, 1e-3, 0.13, 2e-3},
               LinearModeFigures{1.74, 0.12},
               std::nullopt};
  p.amplitude_ratio = 0.9;
  r.points = {p};
  const Json j = SweepToJson(o, r);
  const Json& point = j.at("points")[0];
  EXPECT_TRUE(PointFiguresFromJson(JsonReader(point, "sweep.json")) == p.figures);
  EXPECT_EQ(point.at("amplitude_ratio").get<double>(), 0.9);
  EXPECT_EQ(point.at("rig").get<std::string>(), "sim");
  // With a tap ensemble (one fitted tap: no scatter, null in JSON, NaN again when read), and the
  // ideal springs' beside it: the ratio with its standard error on the rig's point.
  p.figures.ensemble = EnsembleFigures{3, 1, false, 1.72, NAN, NAN, 0.14, NAN, NAN};
  SweepPoint ideal = p;
  ideal.rig = "ideal";
  ideal.figures.ensemble = EnsembleFigures{3, 3, true, 1.76, 0, 0, 0.125, 0, 0};
  r.points = {p, ideal};
  const Json k = SweepToJson(o, r);
  EXPECT_TRUE(k.at("points")[0].at("ensemble").at("damping_standard_error").is_null());
  EXPECT_TRUE(PointFiguresFromJson(JsonReader(k.at("points")[0], "sweep.json")) == p.figures);
  EXPECT_TRUE(PointFiguresFromJson(JsonReader(k.at("points")[1], "sweep.json")) == ideal.figures);
  EXPECT_DOUBLE_EQ(
      k.at("points")[0].at("ensemble_ratio_to_ideal").at("damping_ratio").get<double>(),
      0.14 / 0.125);
  EXPECT_FALSE(k.at("points")[1].contains("ensemble_ratio_to_ideal"));
  Json bad = k.at("points")[0];
  bad["ensemble"].erase("fitted");
  try {
    PointFiguresFromJson(JsonReader(bad, "sweep.json"));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ensemble.fitted"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vsds::campaign
