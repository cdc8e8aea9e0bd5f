// Issue 15: `vsds friction` recovers the simulated rig's friction from a run log, using only
// what a lab has (the run log and the drive models identified from the chirps); the rig file's
// true parameters (data/rig/default.json) are the independent check. Then `vsds synthesize`
// turns the estimate into the force loop's feedforward.
#include "synthesis/friction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/error.h"
#include "common/hash.h"
#include "common/json_io.h"
#include "common/linear_systems.h"
#include "common/state_space_json.h"
#include "config/controller_config.h"
#include "sim/rig.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::campaign {
namespace {

class FrictionEstimate : public ::testing::Test {
 protected:
  // One 10 s case-1 run of the demo's fidelity design (a limit cycle: ~50 velocity reversals per
  // DOF) and the estimate from its log with the demo's identified drive models.
  static void SetUpTestSuite() {
    dir_ = vsds::testing::MakeTempDir("friction");
    const std::string demo = vsds::testing::SourceDir() + "/reports/demo";
    design_ = demo + "/design_fidelity.json";
    auto r = vsds::testing::RunVsds({"synthesize", "--design", design_, "--out", dir_ + "/c.json"});
    ASSERT_EQ(r.exit_status, 0) << r.err;
    r = vsds::testing::RunVsds({"run", "--config", dir_ + "/c.json", "--scenario",
                                vsds::testing::SourceDir() + "/data/scenarios/case1.json", "--rig",
                                "sim", "--duration", "20", "--log", dir_ + "/run.csv"});
    ASSERT_EQ(r.exit_status, 0) << r.err;
    r = vsds::testing::RunVsds({"friction", "--log", dir_ + "/run.csv", "--plunge-model",
                                demo + "/model_plunge.json", "--pitch-model",
                                demo + "/model_pitch.json", "--out", dir_ + "/friction.json"});
    ASSERT_EQ(r.exit_status, 0) << r.err;
    std::remove((dir_ + "/run.csv").c_str());  // ~140 MB
  }
  static std::string dir_, design_;
};
std::string FrictionEstimate::dir_, FrictionEstimate::design_;

TEST_F(FrictionEstimate, RecoversTheRigsFrictionWithinItsTolerances) {
  const synthesis::FrictionEstimate e = synthesis::LoadFrictionEstimate(dir_ + "/friction.json");
  const sim::RigParameters rig = sim::DefaultRigParameters();
  ASSERT_EQ(e.dofs.size(), 2u);
  for (const synthesis::DofFrictionEstimate& d : e.dofs) {
    const FrictionModel& truth = d.dof == "plunge" ? rig.plunge.friction : rig.pitch.friction;
    SCOPED_TRACE(d.dof);
    // The Coulomb level is what the feedforward carries at flutter speeds. From the demo's 20 s
    // case-1 run of the fidelity design (the ripple-band design; 10 s left the plunge level +11 %
    // off, before the limit cycle had grown), over rig seeds 1-8 (independent noise streams; this
    // test runs seed 1) the plunge level came out -0.7 % +- 1.8 % (1 sigma; worst -3.8 %) and the
    // pitch one -2.1 % +- 8.6 % (worst +13.8 %): bounds of 8 % and 20 % hold that scatter, inside
    // the +-30 % the feedforward is shown to tolerate (tests/bench/friction_compensation.py).
    const double coulomb_tol = d.dof == "plunge" ? 0.08 : 0.20;
    EXPECT_NEAR(d.friction.coulomb, truth.coulomb, coulomb_tol * truth.coulomb);
    // The Stribeck peak: never above the truth (an over-compensated peak would push the rig at
    // rest) and never below the Coulomb level, and equal to it when flagged unresolved. Reversals
    // at flutter speeds cross the Stribeck band (|v| < v_S = 10 mm/s) in ~7 ms, about one plunge
    // encoder count: over seeds 1-8 the plunge peak was resolved on all 8, at most 0.82 of the
    // truth; the pitch one on 4, at most 0.93.
    EXPECT_LE(d.friction.breakaway, truth.breakaway * 1.05);
    EXPECT_GE(d.friction.breakaway, d.friction.coulomb);
    if (!d.stribeck_resolved) {
      EXPECT_EQ(d.friction.breakaway, d.friction.coulomb);
    }
    // Standard errors are a lower bound (white residual assumed) but must be small against the
    // level for the estimate to mean anything.
    EXPECT_LT(d.coulomb_std, 0.05 * d.friction.coulomb);
    EXPECT_GT(d.observer_velocity_error_rms, 0.0);
    EXPECT_GE(d.feedforward_smoothing_velocity,
              synthesis::kSmoothingPerNoise * d.observer_velocity_error_rms * (1 - 1e-12));
  }
  // The plunge's viscous part (3 N s/m, ~20 % of c_h) is excited by the LCO: over seeds 1-8 it
  // came out +1.7 % +- 4.7 % (worst +9.4 %); 20 % holds that.
  for (const synthesis::DofFrictionEstimate& d : e.dofs) {
    if (d.dof != "plunge") continue;
    EXPECT_NEAR(d.friction.viscous, rig.plunge.friction.viscous, 0.2 * rig.plunge.friction.viscous);
  }
}

TEST_F(FrictionEstimate, SynthesizeEmitsTheFeedforwardThroughTheDriveGain) {
  Json design = ReadJsonFile(design_);
  const std::string demo = vsds::testing::SourceDir() + "/reports/demo/";
  for (const char* dof : {"plunge", "pitch"}) {
    design["dofs"][dof]["model"] = demo + design["dofs"][dof]["model"].get<std::string>();
  }
  design["meso"]["file"] = demo + design["meso"]["file"].get<std::string>();
  design["restrain"]["airfoil"] = demo + design["restrain"]["airfoil"].get<std::string>();
  design["friction_compensation"] = {{"file", "friction.json"}};
  vsds::testing::WriteTextFile(dir_ + "/design.json", design.dump());
  auto r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir_ + "/design.json", "--out", dir_ + "/cf.json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const config::ControllerConfig with = config::LoadControllerConfig(dir_ + "/cf.json");
  const config::ControllerConfig without = config::LoadControllerConfig(dir_ + "/c.json");
  const synthesis::FrictionEstimate e = synthesis::LoadFrictionEstimate(dir_ + "/friction.json");
  for (const synthesis::DofFrictionEstimate& d : e.dofs) {
    SCOPED_TRACE(d.dof);
    ASSERT_TRUE(with.dofs.at(d.dof).friction_compensation.has_value());
    EXPECT_FALSE(without.dofs.at(d.dof).friction_compensation.has_value());
    const config::FrictionCompensation& f = *with.dofs.at(d.dof).friction_compensation;
    const double gain = DcGain(LoadModel(demo + "model_" + d.dof + ".json"))(0, 0);
    EXPECT_NEAR(f.volts_per_unit * gain, 1.0, 1e-12);
    EXPECT_EQ(f.model.coulomb, d.friction.coulomb);
    EXPECT_EQ(f.model.viscous, 0.0);
    EXPECT_EQ(f.model.smoothing_velocity, d.feedforward_smoothing_velocity);
    EXPECT_EQ(f.source_hash, e.content_hash);
    // Its largest command: the breakaway level through the gain, a few % of the voltage range.
    EXPECT_NEAR(f.max_voltage_v, d.friction.breakaway / std::abs(gain), 1e-15);
    EXPECT_LT(f.max_voltage_v, synthesis::kMaxFeedforwardShare * 10.0);
    // The gains are the design's: the feedforward changes nothing else.
    EXPECT_EQ(with.dofs.at(d.dof).discrete.Kx, without.dofs.at(d.dof).discrete.Kx);
  }
  // A friction estimate that needs more than 20 % of the voltage range is refused, naming it.
  Json f = ReadJsonFile(dir_ + "/friction.json");
  f["dofs"]["plunge"]["breakaway"] = 20.0;  // 4.9 V through 4.1 N/V
  f.erase("content_hash");
  f["content_hash"] = JsonContentHash(f, "content_hash");
  vsds::testing::WriteTextFile(dir_ + "/friction.json.big", f.dump());
  design["friction_compensation"] = {{"file", "friction.json.big"}};
  vsds::testing::WriteTextFile(dir_ + "/design_big.json", design.dump());
  r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir_ + "/design_big.json", "--out", dir_ + "/bad.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("friction_compensation"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("20 %"), std::string::npos) << r.err;
}

TEST_F(FrictionEstimate, BadInputIsRefusedWithExitStatus2) {
  auto r = vsds::testing::RunVsds({"friction", "--log", dir_ + "/missing.csv", "--plunge-model",
                                   vsds::testing::SourceDir() + "/data/models/plunge.json", "--out",
                                   dir_ + "/x.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("missing.csv"), std::string::npos) << r.err;
  r = vsds::testing::RunVsds({"friction", "--log", dir_ + "/c.json", "--out", dir_ + "/x.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("drive model"), std::string::npos) << r.err;
  // A tampered estimate is refused by synthesize's reader, naming the hash.
  Json f = ReadJsonFile(dir_ + "/friction.json");
  f["dofs"]["pitch"]["coulomb"] = 0.001;
  vsds::testing::WriteTextFile(dir_ + "/tampered.json", f.dump());
  try {
    synthesis::LoadFrictionEstimate(dir_ + "/tampered.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("content_hash"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vsds::campaign
