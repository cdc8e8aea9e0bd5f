// The disturbance-rejection requirement (synthesis/rejection.h): the |S| figures against the
// runtime's own controller on the simulated rig (a second method: time domain, the DofController
// that `vsds run` executes, the rig's drive model and I/O delay), the search's result and
// minimality, and the refusals.
#include "synthesis/rejection.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common/error.h"
#include "config/controller_config.h"
#include "control/dof_controller.h"
#include "sim/chirp.h"
#include "sim/rig.h"
#include "synthesis/design.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

constexpr double kRateHz = 10000;

// fidelity.json (the demo's fidelity design: tuned.json plus the requirement) on its printed drive
// models, which are also the default simulated rig's, with the plunge UIE state weight 1e5 -> 1e3:
// on the printed plunge model (no identified I/O delay) 1e5 already puts the peak |S| at 2.7 (gain
// margin 4.7 dB), which no integral weight can lower, so the requirement is refused there (the demo
// designs on identified models, where 1e5 has M_s 1.2).
Design TunedDesign() {
  Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/fidelity.json");
  for (DesignDof& dd : d.dofs) {
    if (dd.name == "plunge") dd.weights.uie_state_weight *= 1e-2;
  }
  return d;
}

const DesignDof& Dof(const Design& d, const std::string& name) {
  for (const DesignDof& dd : d.dofs) {
    if (dd.name == name) return dd;
  }
  throw std::runtime_error("no DOF " + name);
}

SynthesisOptions Options(const RejectionDesign& rej) {
  SynthesisOptions o;
  o.rate_hz = kRateHz;
  o.points_per_decade = 100;
  o.disturbance_band_hz[0] = rej.band_lo_hz;
  o.disturbance_band_hz[1] = rej.band_hi_hz;
  return o;
}

// The DofController of `gains` holds the restrained simulated rig (noise, resolution and bias off;
// the rig's default one-period I/O delay) at zero force while a disturbance d = sin(2π f t) (N or
// N·m) adds to what the transducer measures, as the rig's inertia and friction do. Returns the
// amplitude of the measured force at f relative to d's: |S(f)| in the time domain. 6 s; the last
// 4 s (an integer number of periods at 2 and 3 Hz) are projected on sin/cos at f, after the slow
// integral pole (~0.5 Hz) has decayed.
double MeasuredSensitivity(const std::string& dof_name, const config::GainSet& gains, double f_hz) {
  sim::RigParameters rig = sim::DefaultRigParameters();
  for (sim::DriveChainParameters* c : {&rig.plunge, &rig.pitch}) {
    c->input_noise_v = c->transducer_noise = c->transducer_resolution = c->transducer_bias = 0.0;
  }
  sim::RigOptions ro;
  ro.rate_hz = kRateHz;
  ro.restrained = true;
  sim::SimulatedRig plant(rig, sim::RestrainedScenario(), ro);
  config::DofConfig dof;
  dof.name = dof_name;
  dof.discrete = gains;
  control::DofController controller(dof, true);
  const bool plunge = dof_name == "plunge";
  const int n = static_cast<int>(6 * kRateHz), start = static_cast<int>(2 * kRateHz);
  double s = 0, c = 0;
  for (int k = 0; k < n; ++k) {
    const double t = k / kRateHz;
    const double d = std::sin(2 * M_PI * f_hz * t);
    const SensorFrame& m = plant.measurement();
    const double y = (plunge ? m.force_n : m.torque_nm) + d;
    if (k >= start) {
      s += y * std::sin(2 * M_PI * f_hz * t);
      c += y * std::cos(2 * M_PI * f_hz * t);
    }
    const double u = std::clamp(controller.Step(0.0, y), -10.0, 10.0);
    plant.Step(plunge ? u : 0.0, plunge ? 0.0 : u);
  }
  return 2.0 * std::hypot(s, c) / (n - start);
}

// The frequency-domain |S| of the sampled loop (the identified-model loop the design sees: here the
// printed drive models, which are also the default rig's) against the time-domain one of the real
// controller on the rig. Agreement to 2 % relative: the rig integrates the same linear drive model
// (RK4 at 1e-4 s, error ~1e-6) with the same one-period delay, so the only differences are the
// finite projection window (leakage of the decaying transient, < 0.5 % after 2 s) and RK4.
TEST(DisturbanceRejection, SensitivityMatchesTheControllerOnTheRig) {
  const Design d = TunedDesign();
  ASSERT_TRUE(d.rejection.enabled);
  for (const char* name : {"plunge", "pitch"}) {
    const DesignDof& dd = Dof(d, name);
    // The design's own weights (|S| ~ 0.01-0.3) and the weights the requirement chose.
    const DofSynthesisSummary plain =
        SynthesizeDof(name, dd.model, dd.weights, Options(d.rejection));
    const RejectionResult chosen =
        SynthesizeDofForRejection(name, dd.model, dd.weights, d.rejection, Options(d.rejection));
    for (const DofSynthesisSummary* s : {&plain, &chosen.summary}) {
      for (double f : {2.0, 3.0}) {
        const double predicted =
            f == 2.0 ? s->sampled_loop.sensitivity_2hz : s->sampled_loop.sensitivity_3hz;
        const double measured = MeasuredSensitivity(name, s->discrete, f);
        EXPECT_NEAR(measured, predicted, 0.02 * predicted) << name << " at " << f << " Hz";
      }
    }
  }
}

// The requirement is met with margins, and the factor is the smallest that meets it: 4 % less
// (just outside the bisection's final bracket of (√10)^(1/32) = 3.7 %) fails.
TEST(DisturbanceRejection, ChosenFactorMeetsTheRequirementAndIsMinimal) {
  const Design d = TunedDesign();
  for (const char* name : {"plunge", "pitch"}) {
    const DesignDof& dd = Dof(d, name);
    const RejectionResult r =
        SynthesizeDofForRejection(name, dd.model, dd.weights, d.rejection, Options(d.rejection));
    const LoopReport& l = r.summary.sampled_loop;
    EXPECT_LE(l.sensitivity_band_max, d.rejection.max_sensitivity) << name;
    EXPECT_LE(l.sensitivity_peak, d.rejection.max_peak_sensitivity) << name;
    EXPECT_GE(l.sensitivity_band_max, l.sensitivity_2hz) << name;
    EXPECT_LT(r.summary.spectral_radius, 1.0) << name;
    EXPECT_GT(r.summary.integral_weight_scale, 1.0)
        << name << ": the design's own weights already meet it";
    DofWeights less = dd.weights;  // at the UIE factor the ripple band chose
    less.uie_state_weight *= r.summary.uie_weight_scale;
    less.lqi_integral_weight *= r.summary.integral_weight_scale / 1.04;
    const DofSynthesisSummary s = SynthesizeDof(name, dd.model, less, Options(d.rejection));
    EXPECT_GT(s.sampled_loop.sensitivity_band_max, d.rejection.max_sensitivity) << name;
    EXPECT_NE(r.BriefReport().find("LQI integral weight x"), std::string::npos);
  }
  // Through the whole design: the config's report records the factor.
  const SynthesisResult res = Synthesize(d);
  for (const DofSynthesisSummary& s : res.dofs) {
    EXPECT_GT(s.integral_weight_scale, 1.0) << s.name;
    EXPECT_NE(s.FullReport().find("disturbance rejection |S|"), std::string::npos);
    EXPECT_DOUBLE_EQ(res.config.raw.at("dofs").at(s.name).at("report").at("integral_weight_scale"),
                     s.integral_weight_scale);
  }
}

// The ripple band (fidelity.json's 20-200 Hz): the UIE factor chosen meets the requirement and
// has the smallest |S| over the band of the factors around it: x1.1 (just outside the search's
// final bracket, 2^(1/8) = 1.09) and x2 either cannot meet the requirement, whatever the integral
// weight, or leave more |S| there. On the printed plunge model the band's |S| falls with the UIE
// weight (the factor is > 1, |S| at least 10 % lower than the design's own weight's); on the
// printed pitch model it does not (the peak |S| moves into the band first), and the search keeps
// the design's weight. |S| at 50 and 100 Hz, inside the band, against the DofController on the
// restrained rig (MeasuredSensitivity, the 2 % of the test above: at these frequencies too the rig
// integrates the same linear drive model and delay, 200 and 400 periods in the window).
TEST(DisturbanceRejection, RippleBandChoosesTheUieWeightWithTheLeastRipple) {
  const Design d = TunedDesign();
  ASSERT_TRUE(d.rejection.ripple);
  for (const char* name : {"plunge", "pitch"}) {
    const DesignDof& dd = Dof(d, name);
    const RejectionDesign& rej = dd.rejection.enabled ? dd.rejection : d.rejection;
    ASSERT_TRUE(rej.ripple) << name;
    RejectionDesign plain_rej = rej;
    plain_rej.ripple = false;
    auto ripple_at = [&](double uie_scale) {  // NaN: the requirement cannot be met there
      DofWeights w = dd.weights;
      w.uie_state_weight *= uie_scale;
      try {
        const RejectionResult r =
            SynthesizeDofForRejection(name, dd.model, w, plain_rej, Options(rej));
        EXPECT_TRUE(std::isnan(r.summary.sensitivity_ripple_max));
        return SampledSensitivityMax(dd.model, r.summary.discrete, true, rej.ripple_lo_hz,
                                     rej.ripple_hi_hz);
      } catch (const ComputationError&) {
        return std::numeric_limits<double>::quiet_NaN();
      }
    };
    const RejectionResult r =
        SynthesizeDofForRejection(name, dd.model, dd.weights, rej, Options(rej));
    const DofSynthesisSummary& s = r.summary;
    EXPECT_LE(s.sampled_loop.sensitivity_band_max, rej.max_sensitivity) << name;
    EXPECT_LE(s.sampled_loop.sensitivity_peak, rej.max_peak_sensitivity) << name;
    EXPECT_LT(s.spectral_radius, 1.0) << name;
    EXPECT_DOUBLE_EQ(s.sensitivity_ripple_max, ripple_at(s.uie_weight_scale)) << name;
    for (double k : {1.1, 2.0}) {
      const double neighbour = ripple_at(k * s.uie_weight_scale);
      if (!std::isnan(neighbour)) {
        EXPECT_GE(neighbour, s.sensitivity_ripple_max) << name << " at x" << k;
      }
    }
    if (std::string(name) == "plunge") {
      EXPECT_GT(s.uie_weight_scale, 1.0);
      EXPECT_LT(s.sensitivity_ripple_max, 0.9 * ripple_at(1.0));
      EXPECT_TRUE(std::isnan(ripple_at(1.1 * s.uie_weight_scale)))
          << "x1.1 the chosen UIE factor still meets the requirement";
    }
    EXPECT_NE(r.BriefReport().find("UIE state weight x"), std::string::npos);
    EXPECT_NE(s.FullReport().find("UIE state weight x"), std::string::npos);
    for (double f : {50.0, 100.0}) {
      const double predicted = SampledSensitivityMax(dd.model, s.discrete, true, f, f);
      const double measured = MeasuredSensitivity(name, s.discrete, f);
      EXPECT_NEAR(measured, predicted, 0.02 * predicted) << name << " at " << f << " Hz";
    }
  }
  // Through the whole design: the config's report records the factor and the band's |S|.
  const SynthesisResult res = Synthesize(d);
  for (const DofSynthesisSummary& s : res.dofs) {
    const Json& rep = res.config.raw.at("dofs").at(s.name).at("report");
    EXPECT_DOUBLE_EQ(rep.at("uie_weight_scale"), s.uie_weight_scale);
    EXPECT_DOUBLE_EQ(rep.at("sensitivity_ripple_max"), s.sensitivity_ripple_max);
  }
}

TEST(DisturbanceRejection, UnreachableRequirementIsAComputationError) {
  const Design d = TunedDesign();
  RejectionDesign rej = d.rejection;
  rej.max_sensitivity = 1e-9;
  rej.max_weight_scale = 1e3;
  const DesignDof& dd = Dof(d, "pitch");
  try {
    SynthesizeDofForRejection("pitch", dd.model, dd.weights, rej, Options(rej));
    FAIL() << "expected ComputationError";
  } catch (const ComputationError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("disturbance_rejection"), std::string::npos) << m;
    EXPECT_NE(m.find("best band |S|"), std::string::npos) << m;
  }
}

TEST(DisturbanceRejection, BadBlocksNameTheKey) {
  auto read = [](const Json& j) { return ReadRejectionDesign(JsonReader(j, "d.json", "dr")); };
  EXPECT_NO_THROW(read({{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}}));
  EXPECT_FALSE(read({{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}}).ripple);
  const RejectionDesign rd =
      read({{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"ripple_band_hz", {20, 200}}});
  EXPECT_TRUE(rd.ripple);
  EXPECT_EQ(rd.ripple_lo_hz, 20);
  EXPECT_EQ(rd.ripple_hi_hz, 200);
  const Json bad[] = {
      {{"band_hz", {4, 0.5}}, {"max_sensitivity", 0.01}},
      {{"band_hz", {0.5}}, {"max_sensitivity", 0.01}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 1.5}},
      {{"band_hz", {0.5, 4}}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"max_peak_sensitivity", 0.9}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"max_weight_scale", 0.5}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"max_sensitivty", 0.01}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"ripple_band_hz", {200, 20}}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"ripple_band_hz", {20}}},
      {{"band_hz", {0.5, 4}}, {"max_sensitivity", 0.01}, {"max_uie_weight_scale", 0.5}},
  };
  for (const Json& j : bad) {
    try {
      read(j);
      ADD_FAILURE() << "accepted " << j.dump();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("d.json"), std::string::npos) << e.what();
    }
  }
}

// "velocity_gain_correction_hz" of a design (common/velocity_gain_correction.h): read from the
// design file, refused naming the file and the key above a quarter of the loop rate, and copied
// by synthesize into the controller config the runtime and the linearized loop read.
TEST(VelocityGainCorrection, TheDesignKeyReachesTheConfig) {
  const std::string src = vsds::testing::SourceDir();
  Json j = ReadJsonFile(src + "/data/designs/fidelity.json");
  for (const char* dof : {"plunge", "pitch"}) {
    j["dofs"][dof]["model"] = src + "/data/models/" + dof + ".json";
  }
  const std::string dir = vsds::testing::MakeTempDir("design_velocity_correction");
  j["velocity_gain_correction_hz"] = 20;
  WriteJsonFileAtomically(dir + "/d.json", j);
  Design d = LoadDesign(dir + "/d.json");
  EXPECT_EQ(d.velocity_gain_correction_hz, 20);
  for (DesignDof& dd : d.dofs) {
    if (dd.name == "plunge") dd.weights.uie_state_weight *= 1e-2;  // as TunedDesign()
  }
  EXPECT_EQ(Synthesize(d).config.velocity_gain_correction_hz, 20);
  j["velocity_gain_correction_hz"] = 3000;  // above 10 kHz / 4
  WriteJsonFileAtomically(dir + "/bad.json", j);
  try {
    LoadDesign(dir + "/bad.json");
    ADD_FAILURE() << "accepted a 3 kHz cutoff at 10 kHz";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.json"), std::string::npos) << what;
    EXPECT_NE(what.find("velocity_gain_correction_hz"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace vsds::synthesis
