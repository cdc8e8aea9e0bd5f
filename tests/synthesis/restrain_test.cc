// The restrain law synthesize designs (synthesis/restrain.h), checked independently: the flutter
// boundary of the airfoil on the chosen laws by the Hurwitz determinant (analysis/flutter.h's
// second algorithm, not the eigenvalue sweep the design used), the closed forms k = m w^2 and
// c = 2 zeta m w, and the refusals of laws that fail a condition.
#include "synthesis/restrain.h"

#include <gtest/gtest.h>

#include <cmath>

#include "analysis/flutter.h"
#include "common/error.h"
#include "sim/scenario.h"
#include "synthesis/design.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

std::string Case1() { return vsds::testing::SourceDir() + "/data/scenarios/case1.json"; }

std::vector<RestrainDof> DefaultDofs() {
  const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  std::vector<RestrainDof> dofs;
  for (const DesignDof& dd : d.dofs) dofs.push_back({dd.name, dd.limits, dd.model});
  return dofs;
}

RestrainDesign Campaign(double airspeed_max, double margin) {
  RestrainDesign r;
  r.airfoil_path = Case1();
  r.airspeed_max_mps = airspeed_max;
  r.margin = margin;
  return r;
}

TEST(Restrain, TheChosenLawIsFlutterFreeByTheSecondAlgorithm) {
  const RestrainResult r = DesignRestrain(Campaign(21.0, 1.05), DefaultDofs());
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
  const RestrainResult fast = DesignRestrain(Campaign(21.0, 1.05), DefaultDofs());
  const RestrainResult slow = DesignRestrain(Campaign(15.0, 1.05), DefaultDofs());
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
    DesignRestrain(d, DefaultDofs());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pitch: restrain frequency"), std::string::npos)
        << e.what();
  }
  // The virtual law of case 1 itself flutters at 13.98 m/s: not a restrain law for 21 m/s.
  d.law[0] = VirtualLaw::FromCoefficients({50}, 14, "plunge");
  d.law[1] = VirtualLaw::FromCoefficients({0.3}, 0.042, "pitch");
  try {
    DesignRestrain(d, DefaultDofs());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("flutters at 13.98"), std::string::npos) << e.what();
  }
  // No candidate can hold a 60 m/s campaign.
  EXPECT_THROW(DesignRestrain(Campaign(60.0, 1.05), DefaultDofs()), InputError);
}

}  // namespace
}  // namespace vsds::synthesis
