#include "synthesis/uie_lqg.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "common/error.h"
#include "common/json_io.h"
#include "config/controller_config.h"
#include "synthesis/design.h"
#include "testing/cli_runner.h"
#include "testing/test_paths.h"

namespace vsds::synthesis {
namespace {

using Eigen::MatrixXd;

// Gains from two independent Riccati implementations (ours, SciPy's) agree to the conditioning
// of the equations times rounding; the LQI CAREs of the drive models have condition estimates up
// to ~1e11 (pitch), i.e. a relative change of 1e-16 × 1e11 in X is possible. 1e-7 relative is
// comfortably above that and far below any design-relevant difference.
constexpr double kGainRelTol = 1e-7;

struct Case {
  std::string name;
  StateSpaceModel model;
  DofWeights w;
  Json continuous, discrete;
};

std::vector<Case> LoadCases() {
  const Json j =
      ReadJsonFile(vsds::testing::SourceDir() + "/tests/synthesis/reference/gains_reference.json");
  std::vector<Case> out;
  for (const Json& c : j.at("cases")) {
    Case k;
    k.name = c.at("name").get<std::string>();
    k.model.name = k.name;
    k.model.A = MatrixFromJson(c.at("A"), k.name);
    k.model.B = MatrixFromJson(c.at("B"), k.name);
    k.model.C = MatrixFromJson(c.at("C"), k.name);
    k.model.D = MatrixXd::Zero(k.model.C.rows(), k.model.B.cols());
    const Json& w = c.at("weights");
    k.w.lqi_output_weight = MatrixFromJson(w.at("Wy"), "Wy");
    k.w.lqi_integral_weight = MatrixFromJson(w.at("Wi"), "Wi");
    k.w.lqi_input_weight = MatrixFromJson(w.at("Wu"), "Wu");
    k.w.kalman_process_noise = MatrixFromJson(w.at("Wp"), "Wp");
    k.w.kalman_measurement_noise = MatrixFromJson(w.at("Vm"), "Vm");
    k.w.uie_state_weight = MatrixFromJson(w.at("Ws"), "Ws");
    k.w.uie_output_weight = MatrixFromJson(w.at("Vs"), "Vs");
    k.w.filter_time_constant_s = j.at("filter_time_constant_s").get<double>();
    k.continuous = c.at("continuous");
    k.discrete = c.at("discrete_dare");
    out.push_back(k);
  }
  return out;
}

void ExpectClose(const MatrixXd& ours, const Json& ref, const std::string& what) {
  const MatrixXd r = MatrixFromJson(ref, what);
  ASSERT_EQ(ours.rows(), r.rows()) << what;
  ASSERT_EQ(ours.cols(), r.cols()) << what;
  EXPECT_LE((ours - r).norm(), kGainRelTol * r.norm())
      << what << "\nours " << ours << "\nref  " << r;
}

TEST(Gains, ContinuousMatchScipyReference) {
  const auto cases = LoadCases();
  ASSERT_GE(cases.size(), 5u);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const config::GainSet g = ContinuousGains(c.model, c.w, {}, nullptr);
    ExpectClose(g.Kx, c.continuous["Kx"], c.name + " Kx");
    ExpectClose(g.Kw, c.continuous["Kw"], c.name + " Kw");
    ExpectClose(g.L, c.continuous["L"], c.name + " L");
    ExpectClose(g.Kd, c.continuous["Kd"], c.name + " Kd");
    ExpectClose(g.Kr, c.continuous["Kr"], c.name + " Kr");
  }
}

TEST(Gains, DiscreteDareMatchScipyReference) {
  for (const Case& c : LoadCases()) {
    SCOPED_TRACE(c.name);
    const config::GainSet cont = ContinuousGains(c.model, c.w, {}, nullptr);
    const config::GainSet g =
        DiscreteGains(c.model, cont, c.w, 1e-4, config::Discretization::kDare, {}, nullptr);
    ExpectClose(g.Kx, c.discrete["Kx"], c.name + " Kx");
    ExpectClose(g.Kw, c.discrete["Kw"], c.name + " Kw");
    ExpectClose(g.L, c.discrete["L"], c.name + " L");
    ExpectClose(g.Kd, c.discrete["Kd"], c.name + " Kd");
    ExpectClose(g.Kr, c.discrete["Kr"], c.name + " Kr");
  }
}

TEST(Gains, SampledLoopsStableForAllCasesAndMethods) {
  for (const Case& c : LoadCases()) {
    const config::GainSet cont = ContinuousGains(c.model, c.w, {}, nullptr);
    for (config::Discretization method : config::kAllDiscretizations) {
      SCOPED_TRACE(c.name + " " + config::ToString(method));
      const config::GainSet d = DiscreteGains(c.model, cont, c.w, 1e-4, method, {}, nullptr);
      const ClosedLoopSystem cl = SampledClosedLoop(c.model, d, true);
      const Eigen::VectorXcd ev = Eigen::EigenSolver<MatrixXd>(cl.A, false).eigenvalues();
      EXPECT_LT(ev.cwiseAbs().maxCoeff(), 1.0);
    }
  }
}

// K_r = (C (B K_x − A)⁻¹ B)⁻¹ gives the K_x loop unit DC gain; with integral action the whole
// loop has T(0) = 1 too (continuous and sampled).
TEST(Gains, FeedforwardGivesUnitDcGain) {
  for (const Case& c : LoadCases()) {
    if (c.model.num_inputs() != 1) continue;
    const config::GainSet g = ContinuousGains(c.model, c.w, {}, nullptr);
    const double dc =
        (c.model.C * (c.model.B * g.Kx - c.model.A).inverse() * c.model.B)(0, 0) * g.Kr(0, 0);
    EXPECT_NEAR(dc, 1.0, 1e-12) << c.name;
    const LoopReport lc = AnalyzeLoop(c.model, g, false, true, 50);
    EXPECT_NEAR(lc.dc_gain, 1.0, 1e-9) << c.name;
    const config::GainSet d =
        DiscreteGains(c.model, g, c.w, 1e-4, config::Discretization::kDare, {}, nullptr);
    const LoopReport ls = AnalyzeLoop(c.model, d, true, true, 50);
    EXPECT_NEAR(ls.dc_gain, 1.0, 1e-9) << c.name;
  }
}

// As Ts → 0 the DARE design with Ts-scaled weights tends to the continuous design.
TEST(Gains, DiscreteTendsToContinuousAtHighRates) {
  const Case c = LoadCases().front();  // plunge
  const config::GainSet cont = ContinuousGains(c.model, c.w, {}, nullptr);
  const config::GainSet d =
      DiscreteGains(c.model, cont, c.w, 1e-6, config::Discretization::kDare, {}, nullptr);
  const int n = c.model.num_states();
  // 1 MHz: first-order effects of the sampling and the 1 µs delay are ~1e-3 relative.
  EXPECT_LE((d.Kx.leftCols(n) - cont.Kx).norm(), 2e-2 * cont.Kx.norm());
  EXPECT_NEAR(d.Kw(0, 0), cont.Kw(0, 0), 2e-2 * std::abs(cont.Kw(0, 0)));
  EXPECT_NEAR(d.Kd(0, 0), cont.Kd(0, 0), 2e-2 * std::abs(cont.Kd(0, 0)));
  EXPECT_LE((d.L.topRows(n) / 1e-6 - cont.L).norm(), 2e-2 * cont.L.norm());
}

TEST(Gains, RejectsBadModelsAndWeights) {
  Case c = LoadCases().front();
  StateSpaceModel m = c.model;
  m.D(0, 0) = 1.0;
  EXPECT_THROW(ContinuousGains(m, c.w, {}, nullptr), InputError);
  DofWeights w = c.w;
  w.kalman_process_noise = MatrixXd::Identity(3, 3);
  try {
    ContinuousGains(c.model, w, {}, nullptr);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("kalman.process_noise must be 2x2"), std::string::npos)
        << e.what();
  }
  w = c.w;
  w.filter_time_constant_s = 0.0;
  EXPECT_THROW(ContinuousGains(c.model, w, {}, nullptr), InputError);
}

TEST(SynthesizeDof, DefaultDesignStableWithReport) {
  const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  ASSERT_EQ(d.dofs.size(), 2u);
  for (const DesignDof& dd : d.dofs) {
    SynthesisOptions o;
    o.rate_hz = d.rate_hz;
    o.points_per_decade = 60;
    const DofSynthesisSummary s = SynthesizeDof(dd.name, dd.model, dd.weights, o);
    EXPECT_TRUE(s.solved);
    EXPECT_LT(s.spectral_radius, 1.0);
    EXPECT_NEAR(s.stability_margin, 1.0 - s.spectral_radius, 1e-15);
    EXPECT_GT(s.sampled_loop.phase_margin_deg, 20.0) << s.FullReport();
    EXPECT_GT(s.sampled_loop.gain_margin_db, 3.0) << s.FullReport();
    EXPECT_TRUE(std::isfinite(s.sampled_loop.bandwidth_hz));
    EXPECT_LT(std::abs(s.sampled_loop.phase_lag_2hz_deg), 45.0);
    EXPECT_NE(s.FullReport().find("phase lag"), std::string::npos);
  }
}

TEST(SynthesizeDof, UnstableSampledLoopNamesLowestStableRateAndPoles) {
  const Design d = LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  const DesignDof& plunge = d.dofs[0].name == "plunge" ? d.dofs[0] : d.dofs[1];
  SynthesisOptions o;
  // The continuous design has a 1.3 kHz closed-loop pole; discretized by ZOH at 500 Hz (with the
  // one-sample delay it never modelled) it cannot be stable. (The "dare" method designs for the
  // delay and the rate, so it is stable by construction on an exact model.)
  o.rate_hz = 500.0;
  o.method = config::Discretization::kZoh;
  o.points_per_decade = 30;
  try {
    SynthesizeDof("plunge", plunge.model, plunge.weights, o);
    ADD_FAILURE() << "expected an unstable sampled loop";
  } catch (const ComputationError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("sampled-data closed loop at 500 Hz"), std::string::npos) << m;
    EXPECT_NE(m.find("unstable poles: z="), std::string::npos) << m;
    EXPECT_NE(m.find("lowest stable rate found:"), std::string::npos) << m;
  }
}

TEST(SynthesizeDof, MimoModelGetsGainsAndPoles) {
  for (const Case& c : LoadCases()) {
    if (c.model.num_inputs() == 1) continue;
    SynthesisOptions o;
    o.points_per_decade = 20;
    const DofSynthesisSummary s = SynthesizeDof(c.name, c.model, c.w, o);
    EXPECT_LT(s.spectral_radius, 1.0);
    EXPECT_EQ(s.discrete.Kx.rows(), 2);
    EXPECT_TRUE(std::isnan(s.sampled_loop.bandwidth_hz));
  }
}

TEST(SynthesizeCli, WritesALoadableConfigAndReport) {
  const std::string dir = vsds::testing::MakeTempDir("synth_cli");
  const auto r = vsds::testing::RunVsds({"synthesize", "--design",
                                         vsds::testing::SourceDir() + "/data/designs/default.json",
                                         "--out", dir + "/controller.json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  for (const char* needle : {"plunge", "pitch", "gain margin", "phase margin", "bandwidth",
                             "at 2 Hz", "at 3 Hz", "spectral radius", "content hash"}) {
    EXPECT_NE(r.out.find(needle), std::string::npos) << needle;
  }
  const config::ControllerConfig c = config::LoadControllerConfig(dir + "/controller.json");
  EXPECT_EQ(c.dofs.size(), 2u);
  EXPECT_EQ(c.rate_hz, 10000.0);
  EXPECT_EQ(c.dofs.at("plunge").discretization_method, config::Discretization::kDare);
  EXPECT_EQ(c.dofs.at("plunge").model_hash.size(), 64u);
  EXPECT_TRUE(c.dofs.at("pitch").law.has_value());
  EXPECT_EQ(c.meso.p2, 20000.0);
  EXPECT_EQ(c.meso_discrete.at("sample_time_s").get<double>(), 1e-4);
}

TEST(SynthesizeCli, BadDesignIsExit2UnstableIsExit1) {
  const std::string dir = vsds::testing::MakeTempDir("synth_cli_bad");
  const std::string models = vsds::testing::SourceDir() + "/data/models/";
  const std::string dof =
      R"("model": ")" + models +
      R"(plunge.json", "lqi": {"output_weight": 0.1, "integral_weight": 10, "input_weight": 1},
      "kalman": {"process_noise": 100, "measurement_noise": 1},
      "uie": {"state_weight": 1e5, "output_weight": 1, "filter_time_constant_s": 0.01})";
  vsds::testing::WriteTextFile(
      dir + "/nolqi.json", R"({"format": "vsds.design/1", "rate_hz": 10000,
      "dofs": {"plunge": {"model": ")" +
                               models +
                               R"(plunge.json"}}, "meso": {"p1": 90, "p2": 20000, "p3": 80000}})");
  auto r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir + "/nolqi.json", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("key 'dofs.plunge.lqi'"), std::string::npos) << r.err;
  vsds::testing::WriteTextFile(
      dir + "/slow.json", R"({"format": "vsds.design/1", "rate_hz": 500, "discretization": "zoh",
      "dofs": {"plunge": {)" + dof +
                              R"(}}, "meso": {"p1": 90, "p2": 20000, "p3": 80000}})");
  r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir + "/slow.json", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.err.find("lowest stable rate"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/c.json"));
  // The same through the overrides of the command line.
  r = vsds::testing::RunVsds(
      {"synthesize", "--design", vsds::testing::SourceDir() + "/data/designs/default.json",
       "--rate-hz", "500", "--discretization", "zoh", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 1);
  EXPECT_NE(r.err.find("at 500 Hz"), std::string::npos) << r.err;
  r = vsds::testing::RunVsds({"synthesize", "--design",
                              vsds::testing::SourceDir() + "/data/designs/default.json",
                              "--discretization", "euler", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 2);
  // MESO file with the wrong rate, and a good one.
  vsds::testing::WriteTextFile(
      dir + "/meso.json",
      R"({"format": "vsds.meso/1", "p1": 80, "p2": 15000, "p3": 60000, "rate_hz": 5000, "metrics": {}})");
  vsds::testing::WriteTextFile(dir + "/mesofile.json",
                               R"({"format": "vsds.design/1", "rate_hz": 10000,
      "dofs": {"plunge": {)" + dof +
                                   R"(}}, "meso": {"file": "meso.json"}})");
  r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir + "/mesofile.json", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("tuned at rate_hz"), std::string::npos) << r.err;
  vsds::testing::WriteTextFile(
      dir + "/meso.json",
      R"({"format": "vsds.meso/1", "p1": 80, "p2": 15000, "p3": 60000, "rate_hz": 10000, "metrics": {"rms": 1}})");
  r = vsds::testing::RunVsds(
      {"synthesize", "--design", dir + "/mesofile.json", "--out", dir + "/c.json"});
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const config::ControllerConfig c = config::LoadControllerConfig(dir + "/c.json");
  EXPECT_EQ(c.meso.p1, 80.0);
  EXPECT_NE(c.meso_discrete.at("source").get<std::string>().find("meso.json"), std::string::npos);
}

}  // namespace
}  // namespace vsds::synthesis
