#include "analysis/flutter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "common/json_io.h"
#include "sim/rig.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::analysis {
namespace {

std::string CasePath(int n) {
  return testing::SourceDir() + "/data/scenarios/case" + std::to_string(n) + ".json";
}

// The brief's agreement between two independent algorithms.
constexpr double kAgreementRel = 1e-3;
// Against the SciPy reference (brentq to 1e-12 on the largest real part of the eigenvalues of the
// same equations written independently in tests/analysis/flutter_reference.py): both sides are
// converged to ~1e-10, so 1e-8 only absorbs LAPACK-vs-Eigen eigenvalue roundoff.
constexpr double kReferenceRel = 1e-8;

struct Reference {
  int scenario;
  double speed_mps, frequency_hz;
};
// Output of /usr/bin/python3 tests/analysis/flutter_reference.py (SciPy 1.10, NumPy 1.24).
const Reference kReferences[] = {{1, 13.983131991351991, 1.8192892420455786},
                                 {2, 16.139808992772338, 2.5276613909732037}};

TEST(FlutterBoundary, MatchesHurwitzAndTheScipyReference) {
  for (const Reference& ref : kReferences) {
    const sim::Scenario s = sim::LoadScenario(CasePath(ref.scenario));
    const FlutterResult r = FindFlutterBoundary(s, FlutterOptions{});
    const HurwitzBoundary h = HurwitzFlutterBoundary(s, FlutterOptions{});
    ASSERT_TRUE(r.found);
    ASSERT_TRUE(h.found);
    EXPECT_NEAR(r.flutter_speed_mps, h.flutter_speed_mps, kAgreementRel * h.flutter_speed_mps);
    EXPECT_NEAR(r.flutter_frequency_hz, h.flutter_frequency_hz,
                kAgreementRel * h.flutter_frequency_hz);
    EXPECT_NEAR(r.flutter_speed_mps, ref.speed_mps, kReferenceRel * ref.speed_mps);
    EXPECT_NEAR(r.flutter_frequency_hz, ref.frequency_hz, kReferenceRel * ref.frequency_hz);
    // Both scenario airspeeds are just above their boundary (system.md section 2).
    EXPECT_GT(s.airspeed_mps, r.flutter_speed_mps);
    EXPECT_LT(s.airspeed_mps, 1.1 * r.flutter_speed_mps);
    // Flutter frequencies of 2-3 Hz are what the source saw (the LCO is a bit above the Hopf one).
    EXPECT_GT(r.flutter_frequency_hz, 1.5);
    EXPECT_LT(r.flutter_frequency_hz, 3.0);
    // With the elastic axis ahead of the quarter chord there is no static divergence.
    EXPECT_FALSE(r.divergence_speed_mps.has_value());
  }
}

TEST(FlutterBoundary, CharacteristicPolynomialMatchesTheStateMatrix) {
  const sim::Scenario s = sim::LoadScenario(CasePath(1));
  for (double u : {5.0, 14.0, 30.0}) {
    const Eigen::Matrix<double, 5, 1> a = CharacteristicPolynomial(s, u);
    const Eigen::Vector4cd ev =
        Eigen::EigenSolver<Eigen::Matrix4d>(sim::LinearizeAboutEquilibrium(s, u).A).eigenvalues();
    for (int i = 0; i < 4; ++i) {
      std::complex<double> p = 0.0;
      for (int j = 4; j >= 0; --j) p = p * ev(i) + a(j);
      // The polynomial at a root vanishes relative to its terms' size a4 |λ|⁴.
      EXPECT_LT(std::abs(p), 1e-9 * a(4) * std::pow(std::abs(ev(i)), 4)) << u;
    }
  }
}

TEST(FlutterBoundary, DetectsDivergenceWhenTheElasticAxisIsAft) {
  sim::Scenario s = sim::LoadScenario(CasePath(1));
  s.airfoil.a = 0.2;  // elastic axis aft of the quarter chord: C_mαe > 0
  const FlutterResult r = FindFlutterBoundary(s, FlutterOptions{});
  ASSERT_TRUE(r.divergence_speed_mps.has_value());
  // Closed form: k_α0 = ρ U² b² l_s C_mαe.
  const sim::AirfoilParameters& p = s.airfoil;
  const double u_div = std::sqrt(0.3 / (p.air_density_kg_m3 * p.semichord_m * p.semichord_m *
                                        p.span_m * p.cm_alpha_elastic_axis()));
  EXPECT_NEAR(*r.divergence_speed_mps, u_div, 1e-8 * u_div);
}

TEST(FlutterBoundary, UncompensatedRigInertiaRaisesTheBoundaryAboveTheTestSpeeds) {
  // Calibration target (c), linear part: the rig's own moving mass felt by the airfoil moves the
  // flutter boundary above both scenario airspeeds, so an uncompensated VSDS cannot flutter.
  const sim::RigParameters rig = sim::DefaultRigParameters();
  FlutterOptions o;
  o.added_mass << rig.plunge.moving_inertia, rig.pitch.moving_inertia;
  for (int c : {1, 2}) {
    const sim::Scenario s = sim::LoadScenario(CasePath(c));
    const FlutterResult r = FindFlutterBoundary(s, o);
    ASSERT_TRUE(r.found);
    EXPECT_GT(r.flutter_speed_mps, 1.1 * s.airspeed_mps) << c;
  }
}

TEST(FlutterBoundary, InvalidOptionsAreInputErrors) {
  FlutterOptions o;
  o.speed_max_mps = 0.05;
  EXPECT_THROW(FindFlutterBoundary(sim::LoadScenario(CasePath(1)), o), InputError);
}

TEST(FlutterCli, PrintsJsonAndWritesVg) {
  const std::string vg = testing::MakeTempDir("flutter") + "/vg.csv";
  const testing::CliResult r =
      testing::RunVsds({"flutter", "--scenario", CasePath(2), "--json", "--vg", vg});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_NEAR(j.at("flutter_speed_mps").get<double>(), 16.1398, 1e-3);
  EXPECT_NEAR(j.at("flutter_frequency_hz").get<double>(), 2.5277, 1e-3);
  EXPECT_TRUE(j.at("divergence_speed_mps").is_null());
  std::ifstream in(vg);
  std::string line;
  int rows = 0;
  std::string header;
  while (std::getline(in, line)) {
    if (line[0] == '#') continue;
    if (header.empty()) {
      header = line;
    } else {
      ++rows;
    }
  }
  EXPECT_EQ(header.rfind("speed_mps,mode1_frequency_hz,mode1_damping_ratio", 0), 0u) << header;
  EXPECT_EQ(rows, FlutterOptions{}.sweep_points);
}

TEST(FlutterCli, TextReportAndBadInput) {
  testing::CliResult r = testing::RunVsds({"flutter", "--scenario", CasePath(1)});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("flutter speed 13.98"), std::string::npos) << r.out;
  const std::string bad = testing::MakeTempDir("flutter") + "/bad.json";
  testing::WriteTextFile(bad, "{\"format\": \"vsds.scenario/1\", \"name\": \"x\"}");
  r = testing::RunVsds({"flutter", "--scenario", bad});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("airspeed_mps"), std::string::npos) << r.err;
}

TEST(FlutterCli, SimulateReportsTheLimitCycleAndWritesTheTrajectory) {
  const std::string traj = testing::MakeTempDir("flutter") + "/traj.csv";
  testing::CliResult r = testing::RunVsds(
      {"flutter", "--scenario", CasePath(1), "--json", "--simulate", "40", "--trajectory", traj});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_TRUE(j.at("simulation").at("lco").get<bool>());
  EXPECT_NEAR(j.at("simulation").at("frequency_hz").get<double>(), 2.10, 0.05);
  EXPECT_NE(testing::ReadTextFile(traj).find("\nt,h_m,alpha_rad,h_dot_m_s,alpha_dot_rad_s\n"),
            std::string::npos);
  r = testing::RunVsds(
      {"flutter", "--scenario", CasePath(1), "--json", "--simulate", "40", "--uncompensated"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_FALSE(Json::parse(r.out).at("simulation").at("lco").get<bool>());
  r = testing::RunVsds({"flutter", "--scenario", CasePath(1), "--trajectory", traj});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--simulate"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vsds::analysis
