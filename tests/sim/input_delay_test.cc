// The drive model's input_delay_s on the simulated rig (on top of its whole-period I/O delay):
// the restrained rig (its own two-piece sub-step ZOH maps) against SimulateModelOnInput (the
// common delay-augmented ZOH model), two independent implementations of the same delayed ZOH;
// drive models from a vsds.model/1 file; refusals naming the key.
#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "common/json_io.h"
#include "common/state_space_json.h"
#include "sim/chirp.h"
#include "sim/rig.h"
#include "sim_fixtures.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::sim {
namespace {

// Both sides are exact ZOH maps composed over 3000 periods; rounding stays ~1e-13 relative, and
// 1e-9 (the rig tests' exactness tolerance) is far below the effect of a delay error of 1 % of a
// sample (~1e-3 relative at the 61 Hz component).
constexpr double kExactTol = 1e-9;

RigParameters Noiseless() { return fixtures::NoiselessRig(); }

struct RigRun {
  std::vector<double> u, y;
};

RigRun RestrainedRun(const RigParameters& rig, double rate_hz) {
  RigOptions o;
  o.restrained = true;
  o.rate_hz = rate_hz;
  SimulatedRig sim(rig, RestrainedScenario(), o);
  RigRun r;
  for (int k = 0; k < 3000; ++k) {
    const double t = k / rate_hz;
    const double uk = std::sin(2 * M_PI * 7.0 * t) + 0.3 * std::sin(2 * M_PI * 61.0 * t);
    r.y.push_back(sim.measurement().force_n);
    r.u.push_back(uk);
    sim.Step(uk, 0.0);
  }
  return r;
}

double RelativeWorst(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0.0, scale = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    worst = std::max(worst, std::abs(a[k] - b[k]));
    scale = std::max(scale, std::abs(b[k]));
  }
  return worst / scale;
}

TEST(RigInputDelay, RestrainedRigMatchesTheDelayedZohModel) {
  // 10 kHz: one substep; 1 kHz and 2.5 kHz: the switch falls inside one of several substeps
  // (0.37 ms at 1 kHz: substep 3 of 10, 0.07 ms in; at its first half, at its second half).
  for (double rate_hz : {1e4, 1e3, 2.5e3}) {
    for (double tau : {0.37e-3, 0.2e-3, 0.04e-3, 0.085e-3}) {
      RigParameters rig = Noiseless();
      rig.plunge.drive.input_delay_s = tau;
      const RigRun r = RestrainedRun(rig, rate_hz);
      const std::vector<double> ref = SimulateModelOnInput(rig.plunge.drive, r.u, rate_hz, 1);
      EXPECT_LT(RelativeWorst(r.y, ref), kExactTol) << rate_hz << " Hz, tau " << tau;
      // Ignoring the model's delay would be visibly different (the test can fail).
      StateSpaceModel no_delay = rig.plunge.drive;
      no_delay.input_delay_s = 0.0;
      EXPECT_GT(RelativeWorst(r.y, SimulateModelOnInput(no_delay, r.u, rate_hz, 1)), 1e-4)
          << rate_hz << " Hz, tau " << tau;
    }
  }
}

TEST(RigInputDelay, ChirpTrueModelFitHonoursTheDelay) {
  RigParameters rig = Noiseless();
  rig.plunge.drive.input_delay_s = 0.37e-3;
  ChirpOptions o;
  o.duration_s = 2.0;
  o.f1_hz = 150.0;
  ChirpSummary s;
  RunChirp(rig, o, &s);
  // Noise-free: the true model (with its delay) reproduces the log to rounding.
  EXPECT_GT(s.true_model_fit_percent, 100.0 - 1e-6);
}

TEST(RigInputDelay, DriveModelFromAModelFileWithItsDelay) {
  const std::string dir = testing::MakeTempDir("rig_delay");
  StateSpaceModel m = LoadModel(testing::SourceDir() + "/data/models/plunge.json");
  m.input_delay_s = 0.37e-3;
  SaveModel(dir + "/plunge_delayed.json", m);
  Json rig = ReadJsonFile(DefaultRigParametersPath());
  rig["plunge"]["drive_model"] = {{"file", "plunge_delayed.json"}};
  WriteJsonFileAtomically(dir + "/rig.json", rig);
  const RigParameters p = LoadRigParameters(dir + "/rig.json");
  EXPECT_EQ(p.plunge.drive.input_delay_s, 0.37e-3);
  EXPECT_EQ(p.plunge.drive.A, m.A);
  EXPECT_EQ(p.plunge.drive.name, "plunge");

  rig["plunge"]["drive_model"] = ReadJsonFile(DefaultRigParametersPath())["plunge"]["drive_model"];
  rig["plunge"]["drive_model"]["input_delay_s"] = -1e-4;
  WriteJsonFileAtomically(dir + "/bad.json", rig);
  try {
    LoadRigParameters(dir + "/bad.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plunge.drive_model.input_delay_s"), std::string::npos)
        << e.what();
  }
  // Through the CLI: exit status 2 with the key named.
  const auto r =
      testing::RunVsds({"chirp", "--rig", "sim", "--rig-params", dir + "/bad.json", "--dof",
                        "plunge", "--duration", "1", "--out", dir + "/log.csv"});
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("plunge.drive_model.input_delay_s"), std::string::npos) << r.err;
}

TEST(RigInputDelay, DelayBeyondTheRingIsRefused) {
  RigParameters rig = Noiseless();
  rig.pitch.drive.input_delay_s = 0.1;  // 1000 periods at 10 kHz
  RigOptions o;
  o.restrained = true;
  EXPECT_THROW(SimulatedRig(rig, RestrainedScenario(), o), InputError);
}

}  // namespace
}  // namespace vsds::sim
