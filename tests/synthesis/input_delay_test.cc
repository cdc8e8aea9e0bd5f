// UIE-LQG synthesis for a drive model with an input delay: the "dare" design on the
// delay-augmented sampled plant against the delay-ignorant design, both judged on the delayed
// plant: the sampled-data loop check (closed-loop poles, margins) and a time-domain tracking check
// that runs the runtime's DofController against the simulated rig, whose drive model carries the
// same delay (sim/rig.h implements the delayed ZOH independently of the design's
// DelayAugmentedDiscrete).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "common/error.h"
#include "common/json_io.h"
#include "common/linear_systems.h"
#include "config/controller_config.h"
#include "control/dof_controller.h"
#include "sim/chirp.h"
#include "sim/rig.h"
#include "synthesis/design.h"
#include "synthesis/uie_lqg.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

constexpr double kRateHz = 10000;
constexpr double kDelayS = 0.37e-3;  // 3.7 samples: with the computation delay 4.7

struct Plunge {
  StateSpaceModel model;
  DofWeights weights;
};

// The default design's plunge weights with a 100× lower UIE state weight: the default 1e5 makes
// the UIE's direct K_d·e path a ~570 Hz loop, which 4.7 samples of dead time (0.47 ms: 97° at
// 570 Hz) cannot carry; synthesize reports that design as unstable (tested below), and 1e3 is
// what the delayed plant supports with margins (phase 64°, gain 13 dB).
Plunge DefaultPlunge() {
  const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  for (const DesignDof& dd : d.dofs) {
    if (dd.name != "plunge") continue;
    Plunge p{dd.model, dd.weights};
    p.weights.uie_state_weight *= 1e-2;
    return p;
  }
  ADD_FAILURE() << "no plunge DOF";
  return {};
}

SynthesisOptions Options() {
  SynthesisOptions o;
  o.rate_hz = kRateHz;
  o.points_per_decade = 60;
  return o;
}

double SpectralRadius(const ClosedLoopSystem& cl) {
  const Eigen::VectorXcd p = Eigen::EigenSolver<Eigen::MatrixXd>(cl.A, false).eigenvalues();
  return p.cwiseAbs().maxCoeff();
}

// Tracking check: the DofController of `gains` drives the restrained simulated rig (noise off)
// whose plunge drive has input delay `plant_delay_s`; reference 2 N at 3 Hz (the flutter band)
// for 1 s. Returns RMS(r − y)/RMS(r) over the last 0.5 s (inf when the loop diverged).
double TrackingError(const config::GainSet& gains, double plant_delay_s) {
  sim::RigParameters rig = sim::DefaultRigParameters();
  for (sim::DriveChainParameters* c : {&rig.plunge, &rig.pitch}) {
    c->input_noise_v = c->transducer_noise = c->transducer_resolution = c->transducer_bias = 0.0;
  }
  rig.plunge.drive.input_delay_s = plant_delay_s;
  sim::RigOptions ro;
  ro.rate_hz = kRateHz;
  ro.restrained = true;
  sim::SimulatedRig plant(rig, sim::RestrainedScenario(), ro);
  config::DofConfig dof;
  dof.name = "plunge";
  dof.discrete = gains;
  control::DofController controller(dof, true);
  const int n = static_cast<int>(kRateHz);
  double err2 = 0, ref2 = 0;
  for (int k = 0; k < n; ++k) {
    const double r = 2.0 * std::sin(2 * M_PI * 3.0 * k / kRateHz);
    const double y = plant.measurement().force_n;
    if (k >= n / 2) {
      err2 += (r - y) * (r - y);
      ref2 += r * r;
    }
    // The runtime's limits (±10 V) keep a diverging loop bounded.
    const double u = std::clamp(controller.Step(r, y), -10.0, 10.0);
    plant.Step(u, 0.0);
  }
  const double e = std::sqrt(err2 / ref2);
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

TEST(SynthesizeInputDelay, DesignIncludesTheDelayStates) {
  Plunge p = DefaultPlunge();
  p.model.input_delay_s = kDelayS;
  const DofSynthesisSummary s = SynthesizeDof("plunge", p.model, p.weights, Options());
  // τ + Ts = 4.7 samples: 5 input states on top of the 2 drive states.
  EXPECT_EQ(s.discrete.A.rows(), 7);
  EXPECT_EQ(s.discrete.L.rows(), 7);
  EXPECT_EQ(s.discrete.Kx.cols(), 7);
  EXPECT_NE(s.FullReport().find("model input delay 0.37 ms"), std::string::npos);
  // Without a delay the design is unchanged: [x; u_prev].
  const DofSynthesisSummary s0 =
      SynthesizeDof("plunge", DefaultPlunge().model, p.weights, Options());
  EXPECT_EQ(s0.discrete.A.rows(), 3);
}

struct Judged {
  double rho = 0, pm_deg = 0, gm_db = 0, tracking = 0;
};
// A gain set judged on the plunge drive with input delay tau_s.
Judged OnDelayedPlant(const StateSpaceModel& model, double tau_s, const config::GainSet& g) {
  StateSpaceModel delayed = model;
  delayed.input_delay_s = tau_s;
  const LoopReport l = AnalyzeLoop(delayed, g, true, true, 60);
  return {SpectralRadius(SampledClosedLoop(delayed, g, true)), l.phase_margin_deg, l.gain_margin_db,
          TrackingError(g, tau_s)};
}

// 1 ms of dead time (10 samples), UIE state weight 1e3, Kalman process noise 1e4: the numbers
// (README): delay-aware ρ 0.999525, PM 87.9°, GM 13.2 dB, tracking 2.7 %; delay-ignorant on the
// same plant PM 61.0°, GM 10.0 dB. At 3 Hz both track within a few % (the ignorant loop even
// shows a little phase lead there); the ignorant design pays with its margins.
TEST(SynthesizeInputDelay, DelayAwareDesignKeepsTheMarginsTheIgnorantOneLoses) {
  constexpr double kTau = 1e-3;
  Plunge p = DefaultPlunge();
  p.weights.kalman_process_noise *= 100.0;
  StateSpaceModel delayed = p.model;
  delayed.input_delay_s = kTau;
  const DofSynthesisSummary aware = SynthesizeDof("plunge", delayed, p.weights, Options());
  const DofSynthesisSummary ignorant = SynthesizeDof("plunge", p.model, p.weights, Options());
  const Judged a = OnDelayedPlant(p.model, kTau, aware.discrete);
  const Judged i = OnDelayedPlant(p.model, kTau, ignorant.discrete);
  SCOPED_TRACE(aware.FullReport());
  std::printf(
      "1 ms: delay-aware rho %.6f PM %.1f deg GM %.1f dB tracking %.4f | ignorant rho %.6f "
      "PM %.1f deg GM %.1f dB tracking %.4f\n",
      a.rho, a.pm_deg, a.gm_db, a.tracking, i.rho, i.pm_deg, i.gm_db, i.tracking);
  EXPECT_TRUE(aware.solved);
  EXPECT_NEAR(a.rho, aware.spectral_radius, 1e-12);  // the summary's check is on the delayed plant
  EXPECT_LT(a.rho, 1.0);
  EXPECT_GT(a.pm_deg, 60.0);
  EXPECT_GT(a.gm_db, 6.0);
  EXPECT_NEAR(aware.sampled_loop.dc_gain, 1.0, 1e-9);  // K_r on the augmented plant
  // Tracking check (runtime controller on the simulated delayed rig, 2 N at 3 Hz): within 5 %.
  // 2.7 % is what the dead time itself costs: 1.1 ms of total delay is 1.2° at 3 Hz.
  EXPECT_LT(a.tracking, 0.05);
  // The delay-ignorant design on the same plant: 20° less phase margin, less gain margin.
  EXPECT_LT(i.pm_deg, a.pm_deg - 20.0);
  EXPECT_LT(i.gm_db, a.gm_db - 2.0);
}

// 2 ms of dead time with the same UIE weight and the default Kalman weights: the delay-aware
// design is still stable, the delay-ignorant one is not (and its tracking run diverges to the
// ±10 V limits).
TEST(SynthesizeInputDelay, WithTwoMillisecondsTheIgnorantDesignIsUnstable) {
  constexpr double kTau = 2e-3;
  const Plunge p = DefaultPlunge();
  StateSpaceModel delayed = p.model;
  delayed.input_delay_s = kTau;
  const DofSynthesisSummary aware = SynthesizeDof("plunge", delayed, p.weights, Options());
  const DofSynthesisSummary ignorant = SynthesizeDof("plunge", p.model, p.weights, Options());
  const Judged a = OnDelayedPlant(p.model, kTau, aware.discrete);
  const Judged i = OnDelayedPlant(p.model, kTau, ignorant.discrete);
  std::printf(
      "2 ms: delay-aware rho %.6f PM %.1f deg GM %.1f dB tracking %.4f | ignorant rho %.6f "
      "tracking %.4g\n",
      a.rho, a.pm_deg, a.gm_db, a.tracking, i.rho, i.tracking);
  EXPECT_LT(a.rho, 1.0);
  EXPECT_LT(a.tracking, 0.1);
  EXPECT_GT(i.rho, 1.0);
  EXPECT_GT(i.tracking, 1.0);
}

TEST(SynthesizeInputDelay, TooAggressiveUieForTheDelayIsReportedUnstable) {
  const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  for (const DesignDof& dd : d.dofs) {
    if (dd.name != "plunge") continue;
    StateSpaceModel delayed = dd.model;
    delayed.input_delay_s = kDelayS;
    try {
      SynthesizeDof("plunge", delayed, dd.weights, Options());
      FAIL() << "the default UIE weight cannot be stable with 0.37 ms of dead time";
    } catch (const ComputationError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("input delay 0.37 ms"), std::string::npos) << m;
      EXPECT_NE(m.find("limits the loop bandwidth whatever the rate"), std::string::npos) << m;
    }
  }
}

TEST(SynthesizeInputDelay, ContinuousControllerDiscretizationsRefuseADelay) {
  Plunge p = DefaultPlunge();
  p.model.input_delay_s = kDelayS;
  SynthesisOptions o = Options();
  o.method = config::Discretization::kTustin;
  try {
    SynthesizeDof("plunge", p.model, p.weights, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input_delay_s"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vsds::synthesis

namespace vsds::synthesis {
namespace {

// A design whose two models are the repository's drive models with an input delay of
// `delay_samples` periods, optionally flagged as identified from a log of this loop.
std::string WriteDelayedDesign(const std::string& dir, double delay_samples, bool flag) {
  const std::string models = vsds::testing::SourceDir() + "/data/models/";
  for (const char* dof : {"plunge", "pitch"}) {
    Json m = Json::parse(vsds::testing::ReadTextFile(models + dof + ".json"));
    m["input_delay_s"] = delay_samples / kRateHz;
    vsds::testing::WriteTextFile(dir + "/" + dof + ".json", m.dump());
  }
  Json d = Json::parse(
      vsds::testing::ReadTextFile(vsds::testing::SourceDir() + "/data/designs/default.json"));
  for (const char* dof : {"plunge", "pitch"}) {
    d["dofs"][dof]["model"] = dir + "/" + dof + ".json";
    // The delayed plant supports a 100x lower UIE weight (see DefaultPlunge above).
    d["dofs"][dof]["uie"]["state_weight"] = 1e3;
  }
  d["meso"] = {{"p1", 90}, {"p2", 20000}, {"p3", 80000}};
  d["restrain"]["airfoil"] = vsds::testing::SourceDir() + "/data/scenarios/case1.json";
  if (flag) d["model_delay_includes_computation_delay"] = true;
  const std::string path = dir + "/design.json";
  vsds::testing::WriteTextFile(path, d.dump());
  return path;
}

// One identified period of delay that is the loop's own computation delay is not counted twice:
// the design equals the one on the delay-free models (same state size, same gains), while without
// the flag the same models get one more delay state.
TEST(SynthesizeInputDelay, ComputationDelayIdentifiedInTheModelIsNotCountedTwice) {
  const std::string dir = vsds::testing::MakeTempDir("synth_delay_flag");
  const std::string free_dir = dir + "/free", flagged_dir = dir + "/flagged",
                    plain_dir = dir + "/plain";
  for (const std::string& d : {free_dir, flagged_dir, plain_dir})
    std::filesystem::create_directories(d);
  // 0.97 periods: what `vsds identify --input-delay auto` finds on the simulated rig's chirp.
  const std::string designs[3] = {WriteDelayedDesign(free_dir, 0.0, false),
                                  WriteDelayedDesign(flagged_dir, 0.97, true),
                                  WriteDelayedDesign(plain_dir, 0.97, false)};
  config::ControllerConfig c[3];
  for (int i = 0; i < 3; ++i) {
    const auto r = vsds::testing::RunVsds(
        {"synthesize", "--design", designs[i], "--out", designs[i] + ".controller.json"});
    ASSERT_EQ(r.exit_status, 0) << r.err;
    c[i] = config::LoadControllerConfig(designs[i] + ".controller.json");
  }
  for (const char* dof : {"plunge", "pitch"}) {
    const Eigen::MatrixXd& k_free = c[0].dofs.at(dof).discrete.Kx;
    const Eigen::MatrixXd& k_flag = c[1].dofs.at(dof).discrete.Kx;
    ASSERT_EQ(k_flag.cols(), k_free.cols()) << dof;
    // Same plant, same equations: equal to the Riccati solver's accuracy (1e-9 relative covers
    // the Newton refinement's stopping point on gains of this conditioning).
    EXPECT_LE((k_flag - k_free).norm(), 1e-9 * k_free.norm()) << dof;
    EXPECT_EQ(c[2].dofs.at(dof).discrete.Kx.cols(), k_free.cols() + 1) << dof;
  }
}

TEST(SynthesizeInputDelay, FlaggedDelayShorterThanTheComputationDelayIsExit2) {
  const std::string dir = vsds::testing::MakeTempDir("synth_delay_flag_bad");
  const std::string design = WriteDelayedDesign(dir, 0.3, true);
  const auto r =
      vsds::testing::RunVsds({"synthesize", "--design", design, "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("model_delay_includes_computation_delay"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("design.json"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vsds::synthesis
