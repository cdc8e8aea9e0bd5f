// The restrain law synthesize designs (synthesis/restrain.h), checked independently: the flutter
// boundary of the airfoil on the chosen laws by the Hurwitz determinant (analysis/flutter.h's
// second algorithm, not the eigenvalue sweep the design used), the closed forms k = m w^2 and
// c = 2 zeta m w, and the refusals of laws that fail a condition.
#include "synthesis/restrain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "analysis/flutter.h"
#include "common/error.h"
#include "common/json_io.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "synthesis/design.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

std::string Case1() { return vsds::testing::SourceDir() + "/data/scenarios/case1.json"; }

const Design& DefaultDesign() {
  static const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  return d;
}

// The default design's DOFs with their synthesized discrete gains (check (3)'s force loops).
std::vector<RestrainDof> DefaultDofs() {
  static const SynthesisResult s = Synthesize(DefaultDesign());
  std::vector<RestrainDof> dofs;
  for (const DesignDof& dd : DefaultDesign().dofs) {
    dofs.push_back({dd.name, dd.limits, dd.model, dd.model, s.config.dofs.at(dd.name).discrete});
  }
  return dofs;
}

RestrainLoop DefaultLoop() { return {DefaultDesign().meso, DefaultDesign().rate_hz}; }

RestrainDesign Campaign(double airspeed_max, double margin) {
  RestrainDesign r;
  r.airfoil_path = Case1();
  r.airspeed_max_mps = airspeed_max;
  r.margin = margin;
  return r;
}

TEST(Restrain, TheChosenLawIsFlutterFreeByTheSecondAlgorithm) {
  const RestrainResult r = DesignRestrain(Campaign(21.0, 1.05), DefaultDofs(), DefaultLoop());
  sim::Scenario s = sim::LoadScenario(Case1());
  s.plunge = r.law[0];
  s.pitch = r.law[1];
  const analysis::HurwitzBoundary h = analysis::HurwitzFlutterBoundary(s, {});
  ASSERT_TRUE(h.found);
  EXPECT_GT(h.flutter_speed_mps, 21.0 * 1.05);
  // The two algorithms agree on the boundary (analysis' own 1e-3 agreement).
  ASSERT_TRUE(r.check.flutter_speed_mps);
  EXPECT_NEAR(h.flutter_speed_mps / *r.check.flutter_speed_mps, 1.0, 1e-3);
  // k = m w^2 and c = 2 zeta m w on the airfoil's own mass and inertia, zeta 0.25.
  const double m[2] = {s.airfoil.mass_kg, s.airfoil.inertia_kg_m2};
  for (int i = 0; i < 2; ++i) {
    const double w = std::sqrt(r.law[i].LinearStiffness() / m[i]);
    EXPECT_NEAR(r.law[i].damping / (2 * m[i] * w), 0.25, 1e-12) << i;
  }
  EXPECT_EQ(r.check.checked_up_to_mps, 21.0 * 1.05);
  EXPECT_FALSE(r.check.airfoil.is_null());
}

// The softest passing candidate: a lower campaign speed gets a softer (or equal) pitch law.
TEST(Restrain, ASlowerCampaignGetsASofterLaw) {
  const RestrainResult fast = DesignRestrain(Campaign(21.0, 1.05), DefaultDofs(), DefaultLoop());
  const RestrainResult slow = DesignRestrain(Campaign(15.0, 1.05), DefaultDofs(), DefaultLoop());
  EXPECT_LE(slow.law[1].LinearStiffness(), fast.law[1].LinearStiffness());
  EXPECT_LT(slow.law[1].LinearStiffness() + slow.law[0].LinearStiffness(),
            fast.law[1].LinearStiffness() + fast.law[0].LinearStiffness());
}

TEST(Restrain, LawsThatFailACheckAreRefusedSayingWhich) {
  const double ia = 2.431e-3, w8 = 2 * M_PI * 8;
  RestrainDesign d = Campaign(21.0, 1.05);
  // 8 Hz in pitch is above 1/10 of the pitch drive's slowest pole (68.6 Hz): refused.
  d.law[0] = VirtualLaw::FromCoefficients({210}, 6.7, "plunge");
  d.law[1] = VirtualLaw::FromCoefficients({ia * w8 * w8}, 2 * 0.25 * ia * w8, "pitch");
  try {
    DesignRestrain(d, DefaultDofs(), DefaultLoop());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pitch: restrain frequency"), std::string::npos)
        << e.what();
  }
  // The virtual law of case 1 itself flutters at 13.98 m/s: not a restrain law for 21 m/s.
  d.law[0] = VirtualLaw::FromCoefficients({50}, 14, "plunge");
  d.law[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
  try {
    DesignRestrain(d, DefaultDofs(), DefaultLoop());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("flutters at 13.98"), std::string::npos) << e.what();
  }
  // No candidate can hold a 60 m/s campaign.
  EXPECT_THROW(DesignRestrain(Campaign(60.0, 1.05), DefaultDofs(), DefaultLoop()), InputError);
}

// Issue 20: restrain laws the ideal-spring check accepts but the VSDS cannot render. With the
// bandwidth heuristic relaxed (ratio 2), pitch laws of 7-9 Hz pass conditions (0)-(2) (stiffer
// than the chosen 6 Hz one, so they flutter even later), but through the sampled force loop they
// are unstable already with no wind: refused, saying so. The independent evidence is the time
// domain: on the default rig an 8 Hz pitch restrain law went unstable in the loop, 6 Hz at
// zeta 0.25 held (tests/bundle, restrain.h's damping_ratio note); here 6 Hz passes.
TEST(Restrain, ALawTheForceLoopCannotRenderIsRefused) {
  RestrainDesign d = Campaign(21.0, 1.05);
  d.bandwidth_ratio = 2;
  const double ia = 2.431e-3;
  d.law[0] = VirtualLaw::FromCoefficients({210}, 6.7, "plunge");
  for (double f : {6.0, 7.0, 8.0, 9.0}) {
    const double w = 2 * M_PI * f;
    d.law[1] = VirtualLaw::FromCoefficients({ia * w * w}, 2 * 0.25 * ia * w, "pitch");
    // The ideal-spring analysis alone: no flutter up to the campaign's 22.05 m/s.
    sim::Scenario s = sim::LoadScenario(Case1());
    s.plunge = *d.law[0];
    s.pitch = *d.law[1];
    const analysis::HurwitzBoundary h = analysis::HurwitzFlutterBoundary(s, {});
    ASSERT_TRUE(!h.found || h.flutter_speed_mps > 21.0 * 1.05) << f;
    if (f == 6.0) {
      EXPECT_NO_THROW(DesignRestrain(d, DefaultDofs(), DefaultLoop()));
      continue;
    }
    try {
      DesignRestrain(d, DefaultDofs(), DefaultLoop());
      ADD_FAILURE() << "a " << f << " Hz pitch restrain law was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("as the VSDS realizes them are unstable at 0.0"),
                std::string::npos)
          << e.what();
    }
  }
}

// The case that made issue 20's check necessary: on the demo's identified models (reports/demo,
// written by the demo), the 6 Hz pitch law the ideal-spring check chose holds with no wind but, as
// realized, flutters below the checked 22.05 m/s (ideal springs: 22.52 m/s). synthesize now takes
// the next candidate, and the old law given explicitly is refused naming the airspeed.
TEST(Restrain, OnTheDemosModelsTheIdealSpringChoiceFluttersAsRealized) {
  const std::string path = vsds::testing::SourceDir() + "/reports/demo/design.json";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " (written by the demo)";
  const Design design = LoadDesign(path);
  const SynthesisResult s = Synthesize(design);
  const double ia = 2.431e-3, w6 = 2 * M_PI * 6;
  EXPECT_GT(s.config.dofs.at("pitch").restrain.LinearStiffness(), 1.01 * ia * w6 * w6);
  std::vector<RestrainDof> dofs;
  for (const DesignDof& dd : design.dofs) {
    dofs.push_back({dd.name, dd.limits, dd.model, DesignPlant(design, dd, design.rate_hz),
                    s.config.dofs.at(dd.name).discrete});
  }
  RestrainDesign d = design.restrain;
  d.law[0] = s.config.dofs.at("plunge").restrain;
  d.law[1] = VirtualLaw::FromCoefficients({ia * w6 * w6}, 2 * 0.25 * ia * w6, "pitch");
  try {
    DesignRestrain(d, dofs, {design.meso, design.rate_hz});
    ADD_FAILURE() << "the 6 Hz pitch law was accepted on the demo's models";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("as the VSDS realizes them are unstable at 21."),
              std::string::npos)
        << e.what();
  }
}

// When every candidate is refused, the error names the first failure (the softest law's
// ideal-spring flutter) and the realized loop's nearest miss, which says what the force loop could
// not do (a near miss of min_damping_ratio reads as one, not as the softest law's flutter or the
// stiffest law's instability).
TEST(Restrain, ASearchWithNoPassingLawNamesTheRealizedLoopsLastRefusal) {
  RestrainDesign d = Campaign(21.0, 1.05);
  d.min_damping_ratio = 0.9;  // no aeroelastic mode of a 2-8 Hz, zeta 0.25 law is damped that much
  try {
    DesignRestrain(d, DefaultDofs(), DefaultLoop());
    FAIL() << "a restrain law was accepted with min_damping_ratio 0.9";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("first failure: the restrained airfoil flutters at"), std::string::npos)
        << what;
    EXPECT_NE(what.find("the realized loop's nearest miss: the restrain laws as the VSDS "
                        "realizes them leave an aeroelastic mode damped"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("below min_damping_ratio 0.9"), std::string::npos) << what;
  }
}

// "damping_ratio" is one number or the candidates' damping ratios in the order they are tried.
TEST(Restrain, DampingRatiosAreANumberOrAListTriedInOrder) {
  const auto read = [](const std::string& text) {
    const Json j = Json::parse(text);
    return ReadRestrainDesign(JsonReader(j, "design.json", "restrain"), "design.json");
  };
  EXPECT_EQ(read(R"({"airspeed_max_mps": 21})").damping_ratios, std::vector<double>{0.25});
  EXPECT_EQ(read(R"({"airspeed_max_mps": 21, "damping_ratio": 0.3})").damping_ratios,
            std::vector<double>{0.3});
  EXPECT_EQ(read(R"({"airspeed_max_mps": 21, "damping_ratio": [0.25, 0.3]})").damping_ratios,
            (std::vector<double>{0.25, 0.3}));
  for (const char* bad : {R"({"airspeed_max_mps": 21, "damping_ratio": []})",
                          R"({"airspeed_max_mps": 21, "damping_ratio": [0.25, -1]})",
                          R"({"airspeed_max_mps": 21, "damping_ratio": [0.25, 3]})"}) {
    try {
      read(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("damping_ratio"), std::string::npos) << e.what();
    }
  }
  // The first ratio with a passing law wins: [0.25, 0.3] chooses what 0.25 alone chooses, and
  // [0.3, 0.25] a law of damping ratio 0.3 (c = 2 ζ I ω at the chosen stiffness I ω²).
  RestrainDesign d = Campaign(21.0, 1.05);
  const RestrainResult alone = DesignRestrain(d, DefaultDofs(), DefaultLoop());
  d.damping_ratios = {0.25, 0.3};
  const RestrainResult first = DesignRestrain(d, DefaultDofs(), DefaultLoop());
  d.damping_ratios = {0.3, 0.25};
  const RestrainResult other = DesignRestrain(d, DefaultDofs(), DefaultLoop());
  const double inertia[2] = {0.851, 2.431e-3};  // case 1's mass and pitch inertia
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(first.law[i].LinearStiffness(), alone.law[i].LinearStiffness()) << i;
    EXPECT_EQ(first.law[i].damping, alone.law[i].damping) << i;
    const double w = std::sqrt(other.law[i].LinearStiffness() / inertia[i]);
    EXPECT_NEAR(other.law[i].damping, 2 * 0.3 * inertia[i] * w, 1e-9 * other.law[i].damping) << i;
  }
}

// The chosen law carries the realized-loop figures, and they meet the requirement.
TEST(Restrain, TheChosenLawIsDampedAsTheVsdsRealizesIt) {
  const RestrainResult r = DesignRestrain(Campaign(21.0, 1.05), DefaultDofs(), DefaultLoop());
  ASSERT_TRUE(r.check.realized);
  const config::RestrainCheck::Realized& x = *r.check.realized;
  EXPECT_GE(x.min_damping_ratio, x.required_damping_ratio);
  EXPECT_LT(x.spectral_radius_max, 1.0);
  EXPECT_EQ(x.airspeeds_checked, 90);  // 0..22.05 m/s at most 0.25 m/s apart: 89 intervals
  EXPECT_EQ(x.rig_source, sim::DefaultRigParametersPath());
}

}  // namespace
}  // namespace vsds::synthesis
