#include "config/controller_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "common/error.h"
#include "common/hash.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::config {
namespace {

using Eigen::MatrixXd;

GainSet SomeGains(int nz, double ts, double seed) {
  GainSet g;
  g.A = MatrixXd::Constant(nz, nz, 0.1 * seed);
  g.A.diagonal().setConstant(0.9);
  g.B = MatrixXd::Constant(nz, 1, 0.5);
  g.C = MatrixXd::Constant(1, nz, 1.0 / 3.0);  // not exactly representable: tests round trip
  g.D = MatrixXd::Zero(1, 1);
  g.Kx = MatrixXd::Constant(1, nz, 1.2345678901234567 * seed);
  g.Kw = MatrixXd::Constant(1, 1, -3.1622776601683795);
  g.Kr = MatrixXd::Constant(1, 1, 0.39999);
  g.L = MatrixXd::Constant(nz, 1, 1e-7 / 7.0);
  g.Kd = MatrixXd::Constant(1, 1, 6.6);
  g.Af = MatrixXd::Constant(1, 1, ts > 0 ? 0.99005 : -100.0);
  g.Bf = MatrixXd::Constant(1, 1, ts > 0 ? 0.00995 : 100.0);
  g.Cf = MatrixXd::Identity(1, 1);
  g.sample_time_s = ts;
  return g;
}

ControllerConfig SomeConfig() {
  ControllerConfig c;
  c.rate_hz = 10000.0;
  for (const char* name : {"plunge", "pitch"}) {
    DofConfig d;
    d.name = name;
    d.continuous = SomeGains(2, 0.0, 1.0);
    d.discrete = SomeGains(3, 1e-4, 2.0);
    d.discretization_method = Discretization::kDare;
    d.model_path = std::string("data/models/") + name + ".json";
    d.model_hash = std::string(64, 'a');
    d.limits = vsds::DefaultLimits(name);
    d.limits.voltage_max_v = 9.5;
    if (std::string(name) == "plunge") d.law = VirtualLaw::FromCoefficients({50, 0, 300}, 14, name);
    d.restrain = VirtualLaw::FromCoefficients({std::string(name) == "plunge" ? 209.97 : 3.455},
                                              std::string(name) == "plunge" ? 6.68 : 0.0458, name);
    d.live_bounds = vsds::DefaultLiveBounds(d.limits);
    d.closed_loop_poles =
        Json{{"continuous", Json::array()}, {"sampled", Json::array({Json::array({0.5, 0.1})})}};
    d.spectral_radius = 0.9992;
    d.stability_margin = 0.0008;
    c.dofs[name] = d;
  }
  c.restrain.airspeed_max_mps = 21.0;
  c.restrain.margin = 1.05;
  c.restrain.checked_up_to_mps = 22.05;
  c.restrain.flutter_speed_mps = 22.52;
  c.restrain.sweep_max_mps = 60;
  c.restrain.airfoil = Json{{"a", -0.569}, {"mass_kg", 0.851}};
  c.restrain.airfoil_source = "data/scenarios/case1.json";
  c.meso = vsds::MesoGains{90, 20000, 80000};
  c.meso_discrete = Json{{"rate_hz", 10000.0}, {"sample_time_s", 1e-4}};
  c.raw = Json{{"generator", "test"}, {"dofs", {{"plunge", {{"report", {{"x", 1}}}}}}}};
  return c;
}

TEST(ControllerConfig, RoundTripsExactlyAndVerifiesHash) {
  const std::string dir = vsds::testing::MakeTempDir("config");
  const ControllerConfig c = SomeConfig();
  SaveControllerConfig(dir + "/c.json", c);
  const ControllerConfig r = LoadControllerConfig(dir + "/c.json");
  EXPECT_EQ(r.content_hash.size(), 64u);
  EXPECT_EQ(r.content_hash, JsonContentHash(ReadJsonFile(dir + "/c.json"), "content_hash"));
  ASSERT_EQ(r.dofs.size(), 2u);
  const DofConfig& a = c.dofs.at("plunge");
  const DofConfig& b = r.dofs.at("plunge");
  EXPECT_EQ(a.discrete.Kx, b.discrete.Kx);  // bit-exact: JSON doubles round-trip
  EXPECT_EQ(a.discrete.C, b.discrete.C);
  EXPECT_EQ(a.discrete.L, b.discrete.L);
  EXPECT_EQ(a.continuous.Af, b.continuous.Af);
  EXPECT_EQ(b.discrete.sample_time_s, 1e-4);
  EXPECT_EQ(b.limits.voltage_max_v, 9.5);
  ASSERT_TRUE(b.law.has_value());
  EXPECT_FALSE(r.dofs.at("pitch").law.has_value());
  EXPECT_EQ(b.law->Coefficients(), (std::vector<double>{50, 0, 300}));
  EXPECT_EQ(r.meso.p3, 80000.0);
  EXPECT_EQ(r.dofs.at("pitch").restrain, c.dofs.at("pitch").restrain);
  EXPECT_EQ(r.restrain.flutter_speed_mps, 22.52);
  EXPECT_FALSE(r.restrain.divergence_speed_mps.has_value());
  EXPECT_EQ(r.restrain.airfoil, c.restrain.airfoil);
  EXPECT_EQ(r.restrain.wind_off_mps, 0.5);
  EXPECT_EQ(r.raw["dofs"]["plunge"]["report"]["x"], 1);  // extras kept
  EXPECT_EQ(r.raw["generator"], "test");
  // Saving what was loaded reproduces the same hash.
  SaveControllerConfig(dir + "/c2.json", r);
  EXPECT_EQ(LoadControllerConfig(dir + "/c2.json").content_hash, r.content_hash);
}

TEST(ControllerConfig, TamperedFileIsRefusedNamingTheHash) {
  const std::string dir = vsds::testing::MakeTempDir("config_tamper");
  SaveControllerConfig(dir + "/c.json", SomeConfig());
  Json j = ReadJsonFile(dir + "/c.json");
  j["dofs"]["plunge"]["discrete"]["Kd"][0][0] = 7.0;
  vsds::testing::WriteTextFile(dir + "/t.json", j.dump());
  try {
    LoadControllerConfig(dir + "/t.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("t.json: key 'content_hash'"), std::string::npos) << m;
    EXPECT_NE(m.find("does not match"), std::string::npos) << m;
  }
}

TEST(ControllerConfig, FormatAndKeysChecked) {
  const std::string dir = vsds::testing::MakeTempDir("config_keys");
  SaveControllerConfig(dir + "/c.json", SomeConfig());
  const Json good = ReadJsonFile(dir + "/c.json");
  auto expect_error = [&](Json j, const std::string& needle) {
    j["content_hash"] = JsonContentHash(j, "content_hash");  // a consistent hash: other checks bite
    try {
      ControllerConfigFromJson(j, "x.json");
      ADD_FAILURE() << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  Json j = good;
  j["format"] = "vsds.controller/2";
  expect_error(j, "key 'format'");
  j = good;
  j["dofs"]["plunge"]["discrete"].erase("Kx");
  expect_error(j, "key 'dofs.plunge.discrete.Kx'");
  j = good;
  j["dofs"]["plunge"]["discrete"]["L"] = Json::parse("[[1],[2]]");
  expect_error(j, "key 'dofs.plunge.discrete.L': expected a 3x1 matrix");
  j = good;
  j["dofs"]["roll"] = j["dofs"]["plunge"];
  expect_error(j, "key 'dofs.roll'");
  j = good;
  j["dofs"]["pitch"]["discretization_method"] = "euler";
  expect_error(j, "discretization_method");
  j = good;
  j["dofs"]["pitch"]["discrete"]["sample_time_s"] = 2e-4;
  expect_error(j, "expected 1/rate_hz");
  j = good;
  j["meso"]["p2"] = -1;
  expect_error(j, "key 'meso.p2'");
  j = good;
  j["dofs"]["pitch"]["limits"]["position_max"] = -5;
  expect_error(j, "position_max");
  j = good;
  j["dofs"]["pitch"].erase("restrain");
  expect_error(j, "key 'dofs.pitch.restrain': missing");
  j = good;
  j.erase("restrain");
  expect_error(j, "key 'restrain': missing");
  j = good;
  j["dofs"]["plunge"].erase("live_bounds");
  expect_error(j, "key 'dofs.plunge.live_bounds': missing");
  j = good;
  j["dofs"]["plunge"]["live_bounds"]["damping"] = Json::array({5.0, 1.0});
  expect_error(j, "key 'dofs.plunge.live_bounds.damping'");
  j = good;
  j["dofs"]["pitch"]["live_bounds"]["stiffness_poly"][1] = Json::array({0.0});
  expect_error(j, "key 'dofs.pitch.live_bounds.stiffness_poly[1]': expected [min, max]");
  j = good;
  j["restrain"]["margin"] = 0.5;
  expect_error(j, "key 'restrain.margin'");
  j = good;
  j["restrain"]["wind_off"] = 1;
  expect_error(j, "wind_off");
}

TEST(ControllerConfig, SaveIsAtomicAndRejectsEmpty) {
  const std::string dir = vsds::testing::MakeTempDir("config_atomic");
  ControllerConfig c;
  c.rate_hz = 1000;
  EXPECT_THROW(SaveControllerConfig(dir + "/c.json", c), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir + "/c.json"));
  EXPECT_THROW(SaveControllerConfig(dir + "/missing_dir/c.json", SomeConfig()), InputError);
}

// Issue 15: the optional per-DOF friction feedforward. Present: round-trips bit-exactly inside the
// hash; absent: the document has no such key, so a config written before the key existed hashes
// and loads as it did (the committed demo config, synthesized before it, still verifies).
TEST(ControllerConfig, FrictionCompensationIsOptionalAndRoundTrips) {
  const std::string dir = vsds::testing::MakeTempDir("config_friction");
  ControllerConfig c = SomeConfig();
  EXPECT_FALSE(ControllerConfigToJson(c)["dofs"]["plunge"].contains("friction_compensation"));
  FrictionCompensation f;
  f.model.coulomb = 0.8;
  f.model.breakaway = 1.2;
  f.model.stribeck_velocity = 0.01;
  f.model.smoothing_velocity = 1.0 / 300.0;  // not exactly representable
  f.volts_per_unit = 1.0 / 4.12;
  f.max_voltage_v = 1.2 / 4.12;
  f.source = "friction.json";
  f.source_hash = std::string(64, 'b');
  c.dofs.at("plunge").friction_compensation = f;
  SaveControllerConfig(dir + "/c.json", c);
  const ControllerConfig r = LoadControllerConfig(dir + "/c.json");
  ASSERT_TRUE(r.dofs.at("plunge").friction_compensation.has_value());
  EXPECT_FALSE(r.dofs.at("pitch").friction_compensation.has_value());
  const FrictionCompensation& g = *r.dofs.at("plunge").friction_compensation;
  EXPECT_EQ(g.model.smoothing_velocity, f.model.smoothing_velocity);
  EXPECT_EQ(g.volts_per_unit, f.volts_per_unit);
  EXPECT_EQ(g.model.breakaway, 1.2);
  EXPECT_EQ(g.source_hash, f.source_hash);
  // Removing it from the DofConfig removes it from the file (raw does not bring it back).
  ControllerConfig off = r;
  off.dofs.at("plunge").friction_compensation.reset();
  EXPECT_FALSE(ControllerConfigToJson(off)["dofs"]["plunge"].contains("friction_compensation"));
  EXPECT_EQ(ControllerConfigToJson(off)["content_hash"],
            ControllerConfigToJson(SomeConfig())["content_hash"]);
  // An inconsistent block is refused naming the key.
  Json j = ReadJsonFile(dir + "/c.json");
  j["dofs"]["plunge"]["friction_compensation"]["breakaway"] = 0.1;
  j["content_hash"] = JsonContentHash(j, "content_hash");
  try {
    ControllerConfigFromJson(j, "t.json");
    FAIL() << "expected InputError";
  } catch (const vsds::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("friction_compensation.breakaway"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(
      LoadControllerConfig(vsds::testing::SourceDir() + "/reports/demo/controller_fidelity.json"));
}

// "encoder_interpolation": absent means none and is not written (an old config's hash holds),
// "cell" round-trips, an unknown name is refused naming the key.
TEST(ControllerConfig, EncoderInterpolationIsOptionalAndRoundTrips) {
  const std::string dir = vsds::testing::MakeTempDir("config_encoder");
  ControllerConfig c = SomeConfig();
  EXPECT_FALSE(ControllerConfigToJson(c).contains("encoder_interpolation"));
  c.encoder_interpolation = EncoderInterpolation::kCell;
  SaveControllerConfig(dir + "/c.json", c);
  const ControllerConfig r = LoadControllerConfig(dir + "/c.json");
  EXPECT_EQ(r.encoder_interpolation, EncoderInterpolation::kCell);
  ControllerConfig off = r;
  off.encoder_interpolation = EncoderInterpolation::kNone;
  EXPECT_EQ(ControllerConfigToJson(off)["content_hash"],
            ControllerConfigToJson(SomeConfig())["content_hash"]);
  Json j = ReadJsonFile(dir + "/c.json");
  j["encoder_interpolation"] = "linear";
  j["content_hash"] = JsonContentHash(j, "content_hash");
  try {
    ControllerConfigFromJson(j, "t.json");
    FAIL() << "expected InputError";
  } catch (const vsds::InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t.json"), std::string::npos) << what;
    EXPECT_NE(what.find("encoder_interpolation"), std::string::npos) << what;
    EXPECT_NE(what.find("\"cell\""), std::string::npos) << what;
  }
}

// "velocity_gain_correction_hz": absent means off and is not written (an old config's hash
// holds), a cutoff round-trips, one above a quarter of the loop rate or not positive is refused
// naming the key.
TEST(ControllerConfig, VelocityGainCorrectionIsOptionalAndRoundTrips) {
  const std::string dir = vsds::testing::MakeTempDir("config_velocity_correction");
  ControllerConfig c = SomeConfig();
  EXPECT_FALSE(ControllerConfigToJson(c).contains("velocity_gain_correction_hz"));
  c.velocity_gain_correction_hz = 20;
  SaveControllerConfig(dir + "/c.json", c);
  const ControllerConfig r = LoadControllerConfig(dir + "/c.json");
  EXPECT_EQ(r.velocity_gain_correction_hz, 20);
  ControllerConfig off = r;
  off.velocity_gain_correction_hz = 0;
  EXPECT_EQ(ControllerConfigToJson(off)["content_hash"],
            ControllerConfigToJson(SomeConfig())["content_hash"]);
  for (double bad : {0.0, -1.0, r.rate_hz / 4 * 1.01}) {
    Json j = ReadJsonFile(dir + "/c.json");
    j["velocity_gain_correction_hz"] = bad;
    j["content_hash"] = JsonContentHash(j, "content_hash");
    try {
      ControllerConfigFromJson(j, "t.json");
      FAIL() << "expected InputError for " << bad;
    } catch (const vsds::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("t.json"), std::string::npos) << what;
      EXPECT_NE(what.find("velocity_gain_correction_hz"), std::string::npos) << what;
    }
  }
}

}  // namespace
}  // namespace vsds::config
