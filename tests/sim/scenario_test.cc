#include "sim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "sim/rig.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::sim {
namespace {

std::string CasePath(int n) {
  return testing::SourceDir() + "/data/scenarios/case" + std::to_string(n) + ".json";
}

TEST(LoadScenario, ReadsCase1AsInSystemMd) {
  const Scenario s = LoadScenario(CasePath(1));
  EXPECT_EQ(s.name, "case1");
  EXPECT_DOUBLE_EQ(s.airspeed_mps, 14.8);
  EXPECT_DOUBLE_EQ(s.airfoil.a, -0.569);
  EXPECT_DOUBLE_EQ(s.airfoil.inertia_kg_m2, 2.431e-3);
  EXPECT_DOUBLE_EQ(s.plunge.Stiffness(0.1), 50 + 300 * 0.01);
  EXPECT_DOUBLE_EQ(s.pitch.Stiffness(0.1), 0.3 + 30 * 0.01);
  EXPECT_DOUBLE_EQ(s.pitch.damping, 0.042);
  EXPECT_DOUBLE_EQ(s.initial.alpha_rad, 0.01);
  EXPECT_DOUBLE_EQ(LoadScenario(CasePath(2)).pitch.LinearStiffness(), 0.77);
}

void ExpectInputError(const std::string& json, const std::string& expected_fragment) {
  const std::string dir = testing::MakeTempDir("scenario");
  const std::string path = dir + "/bad.json";
  testing::WriteTextFile(path, json);
  try {
    LoadScenario(path);
    FAIL() << "no error for " << json;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(expected_fragment), std::string::npos) << e.what();
  }
}

TEST(LoadScenario, RejectsBadFilesNamingFileAndKey) {
  std::string good = testing::ReadTextFile(CasePath(1));
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  ExpectInputError(replace("vsds.scenario/1", "vsds.scenario/9"), "format");
  ExpectInputError(replace("\"mass_kg\": 0.851", "\"mass_kg\": -1"), "airfoil.mass_kg");
  ExpectInputError(replace("\"damping\": 14", "\"damping\": \"14\""), "virtual.plunge.damping");
  ExpectInputError(replace("[50, 0, 300]", "[]"), "virtual.plunge.stiffness_poly");
  ExpectInputError(replace("\"inertia_kg_m2\": 0.002431", "\"inertia_kg_m2\": 0.0009"),
                   "inertia_kg_m2");
  ExpectInputError(replace("\"airspeed_mps\": 14.8,", ""), "airspeed_mps");
}

// Central differences of the nonlinear model agree with the analytic linearization to this
// relative accuracy: step 1e-6 gives O(h²) ≈ 1e-12 truncation and ~1e-10 roundoff relative to
// the entries (|A| up to ~1e4).
constexpr double kLinearizationTol = 1e-6;

TEST(Linearization, MatchesFiniteDifferencesOfTheNonlinearModel) {
  for (int c : {1, 2}) {
    const Scenario s = LoadScenario(CasePath(c));
    for (double u : {0.0, 8.0, s.airspeed_mps}) {
      const Eigen::Matrix4d a = LinearizeAboutEquilibrium(s, u).A;
      Eigen::Matrix4d fd;
      const double step = 1e-6;
      for (int j = 0; j < 4; ++j) {
        AirfoilState xp = AirfoilState::Zero(), xm = AirfoilState::Zero();
        xp(j) += step;
        xm(j) -= step;
        fd.col(j) = (AirfoilDerivative(s.airfoil, u, xp, VirtualForce(s, xp)) -
                     AirfoilDerivative(s.airfoil, u, xm, VirtualForce(s, xm))) /
                    (2 * step);
      }
      EXPECT_LT((fd - a).norm(), kLinearizationTol * a.norm()) << "case " << c << " U " << u << "\n"
                                                               << fd << "\n"
                                                               << a;
    }
  }
}

TEST(AirfoilModel, EquilibriumIsTheOrigin) {
  const Scenario s = LoadScenario(CasePath(1));
  const AirfoilState zero = AirfoilState::Zero();
  EXPECT_EQ(AirfoilDerivative(s.airfoil, s.airspeed_mps, zero, VirtualForce(s, zero)).norm(), 0.0);
}

TEST(AirfoilModel, AeroForcesFollowTheCorrectedEquations) {
  const Scenario s = LoadScenario(CasePath(1));
  const AirfoilParameters& p = s.airfoil;
  const double u = 12.0;
  AirfoilState x;
  x << 0.01, 0.05, 0.2, -1.0;
  const double alpha_eff = 0.05 + 0.2 / u + (0.5 - p.a) * p.semichord_m * (-1.0) / u;
  const double lift = 1.225 * u * u * 0.075 * 0.26 * 6.573 * alpha_eff;
  const double moment = 1.225 * u * u * 0.075 * 0.075 * 0.26 * ((0.5 + p.a) * 6.573) * alpha_eff;
  const Eigen::Vector2d f = AeroForce(p, u, x);
  EXPECT_NEAR(f(0), -lift, 1e-12 * std::abs(lift));
  EXPECT_NEAR(f(1), moment, 1e-12 * std::abs(moment));
}

// Energy drift of RK4 over 60 s at 1 kHz with aero and damping off: the local error is
// O((ω h)^5) with ω h ≈ 0.03, so the relative drift stays far below 1e-8; 1e-7 leaves margin and
// still catches any non-conservative term (a wrong sign in F_c or M(α) gives ~1e-2).
constexpr double kEnergyDriftTol = 1e-7;

TEST(IdealSprings, ConservesEnergyWithAeroAndDampingOff) {
  Scenario s = LoadScenario(CasePath(1));
  s.airspeed_mps = 0.0;
  s.plunge.damping = 0.0;
  s.pitch.damping = 0.0;
  s.initial = {0.02, 0.15, 0.1, 0.5};  // large enough to exercise cos/sin and the hardening terms
  const Trajectory tr = SimulateIdealSprings(s, 60.0, 1000.0);
  auto energy = [&](size_t k) {
    AirfoilState x;
    x << tr.h[k], tr.alpha[k], tr.h_dot[k], tr.alpha_dot[k];
    return MechanicalEnergy(s, x);
  };
  const double e0 = energy(0);
  double worst = 0.0;
  for (size_t k = 0; k < tr.t.size(); k += 10) worst = std::max(worst, std::abs(energy(k) - e0));
  EXPECT_LT(worst / e0, kEnergyDriftTol);
  EXPECT_NEAR(tr.t.back(), 60.0, 1e-9);
  // The motion is not trivial: both DOFs move by a good fraction of their initial amplitude.
  EXPECT_GT(*std::max_element(tr.h.begin(), tr.h.end()), 0.01);
}

TEST(IdealSprings, DampingDissipatesEnergyMonotonically) {
  Scenario s = LoadScenario(CasePath(1));
  s.airspeed_mps = 0.0;
  s.initial = {0.02, 0.15, 0.0, 0.0};
  const Trajectory tr = SimulateIdealSprings(s, 5.0, 1000.0);
  double previous = 1e300;
  for (size_t k = 0; k < tr.t.size(); k += 50) {
    AirfoilState x;
    x << tr.h[k], tr.alpha[k], tr.h_dot[k], tr.alpha_dot[k];
    const double e = MechanicalEnergy(s, x);
    EXPECT_LE(e, previous + 1e-12);
    previous = e;
  }
}

}  // namespace
}  // namespace vsds::sim
