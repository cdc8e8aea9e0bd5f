#include "common/state_space.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "common/state_space_json.h"
#include "testing/cli_runner.h"
#include "testing/drive_models.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

StateSpaceModel PlungeModel() {
  StateSpaceModel m = testing::SpecPlungeDrive();
  SetModelNotes(&m, {{"estimation_percent", 93.9}}, Json::object());
  return m;
}

TEST(StateSpaceModel, JsonRoundTripThroughFile) {
  const std::string dir = testing::MakeTempDir("model");
  const StateSpaceModel m = PlungeModel();
  SaveModel(dir + "/plunge.json", m);
  const StateSpaceModel back = LoadModel(dir + "/plunge.json");
  EXPECT_EQ(back.A, m.A);
  EXPECT_EQ(back.B, m.B);
  EXPECT_EQ(back.C, m.C);
  EXPECT_EQ(back.D, m.D);
  EXPECT_EQ(back.name, "plunge");
  EXPECT_EQ(back.output.unit, "N");
  EXPECT_EQ(back.time_domain, TimeDomain::kContinuous);
  EXPECT_DOUBLE_EQ(ModelFit(back).at("estimation_percent").get<double>(), 93.9);
  EXPECT_EQ(ModelHash(back), ModelHash(m));
}

// The hash is the model's, not its diagnostics': identifying the same record twice writes
// different wall-clock timings into the notes, and must give the same hash (and so the same
// controller content hash); any change to the dynamics or channels must change it.
TEST(StateSpaceModel, HashCoversTheDynamicsAndChannelsButNotTheNotes) {
  const StateSpaceModel m = PlungeModel();
  StateSpaceModel timed = m;
  SetModelNotes(&timed, {{"estimation_percent", 93.9}},
                {{"seconds", {{"total", 1.09}}}, {"termination", "CONVERGENCE"}});
  EXPECT_EQ(ModelHash(timed), ModelHash(m));
  StateSpaceModel a = m;
  a.A(1, 0) = std::nextafter(a.A(1, 0), 0.0);
  EXPECT_NE(ModelHash(a), ModelHash(m));
  StateSpaceModel d = m;
  d.D(0, 0) = 1e-12;
  EXPECT_NE(ModelHash(d), ModelHash(m));
  StateSpaceModel unit = m;
  unit.output.unit = "kN";
  EXPECT_NE(ModelHash(unit), ModelHash(m));
  StateSpaceModel discrete = m;
  discrete.time_domain = TimeDomain::kDiscrete;
  discrete.sample_time_s = 1e-4;
  EXPECT_NE(ModelHash(discrete), ModelHash(m));
}

TEST(StateSpaceModel, DiscreteKeepsSampleTime) {
  StateSpaceModel m = PlungeModel();
  m.time_domain = TimeDomain::kDiscrete;
  m.sample_time_s = 1e-4;
  const StateSpaceModel back = ModelFromJson(JsonReader(ModelToJson(m), "x.json"));
  EXPECT_EQ(back.time_domain, TimeDomain::kDiscrete);
  EXPECT_DOUBLE_EQ(back.sample_time_s, 1e-4);
}

std::string ErrorOf(const Json& j) {
  try {
    ModelFromJson(JsonReader(j, "model.json"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(StateSpaceModel, MalformedFilesRejectedWithKeyNamed) {
  const Json good = ModelToJson(PlungeModel());

  Json v = good;
  v["format"] = "vsds.model/7";
  EXPECT_NE(ErrorOf(v).find("model.json: key 'format': unsupported version"), std::string::npos)
      << ErrorOf(v);

  v = good;
  v.erase("A");
  EXPECT_EQ(ErrorOf(v), "model.json: key 'A': missing required key");

  v = good;
  v["B"] = "45.5";
  EXPECT_NE(ErrorOf(v).find("model.json: key 'B'"), std::string::npos) << ErrorOf(v);

  v = good;
  v["time_domain"] = "hybrid";
  EXPECT_NE(ErrorOf(v).find("key 'time_domain'"), std::string::npos) << ErrorOf(v);

  v = good;
  v["time_domain"] = "discrete";  // without sample_time_s
  EXPECT_NE(ErrorOf(v).find("key 'sample_time_s'"), std::string::npos) << ErrorOf(v);

  v = good;
  v["C"] = Json::parse("[[1, 2, 3]]");
  EXPECT_NE(ErrorOf(v).find("C must have 2 columns"), std::string::npos) << ErrorOf(v);
}

TEST(StateSpaceModel, LoadMalformedFileNamesLine) {
  const std::string dir = testing::MakeTempDir("model");
  testing::WriteTextFile(dir + "/m.json", "{\"format\": \"vsds.model/1\",\n \"A\": [[1,]]}");
  try {
    LoadModel(dir + "/m.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.json:2:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vsds
