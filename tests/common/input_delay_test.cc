// Input delay: the exact delayed-ZOH discretization against a fine-step simulation of the
// continuous system driven by the delayed held input, its augmented realization, and the
// "input_delay_s" key of vsds.model/1 (round trip, refusals, CLI exit status 2).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "common/error.h"
#include "common/linear_systems.h"
#include "common/state_space.h"
#include "common/state_space_json.h"
#include "testing/cli_runner.h"
#include "testing/drive_models.h"
#include "testing/test_paths.h"

namespace vsds {
namespace {

// Closed forms evaluated in double precision: a few ulps of the matrix exponential.
constexpr double kExpTol = 1e-13;
// Fine-step reference vs the two-exponential formula: the reference composes 1000 exact sub-step
// ZOH maps per sample over 400 samples (4·10^5 products of O(1) matrices), whose rounding grows
// to ~1e-11 relative; 1e-9 leaves margin while a wrong formula (e.g. Γ₀ and Γ₁ swapped, or ε
// taken as Ts − ε) is off by O(1e-1) relative.
constexpr double kFineStepRelTol = 1e-9;

TEST(DiscretizeZohDelayed, ScalarMatchesClosedForm) {
  const double a = -3.0, b = 2.0, T = 0.01, eps = 0.3 * T, tau = 2 * T + eps;
  const DelayedDiscretePair p = DiscretizeZohDelayed(Eigen::MatrixXd::Constant(1, 1, a),
                                                     Eigen::MatrixXd::Constant(1, 1, b), T, tau);
  EXPECT_EQ(p.delay_samples, 2);
  EXPECT_NEAR(p.fraction, 0.3, 1e-12);
  EXPECT_NEAR(p.Ad(0, 0), std::exp(a * T), kExpTol);
  EXPECT_NEAR(p.Bd0(0, 0), (std::exp(a * (T - eps)) - 1.0) / a * b, kExpTol);
  EXPECT_NEAR(p.Bd1(0, 0), std::exp(a * (T - eps)) * (std::exp(a * eps) - 1.0) / a * b, kExpTol);
}

TEST(DiscretizeZohDelayed, WholeSamplesAndSumProperty) {
  const StateSpaceModel m = testing::SpecPlungeDrive();
  const double T = 1e-4;
  const DiscretePair plain = DiscretizeZoh(m.A, m.B, T);
  // A delay written as 3·Ts in decimal is exactly 3 samples: no spurious ε, Γ₁ = 0.
  const DelayedDiscretePair whole = DiscretizeZohDelayed(m.A, m.B, T, 3e-4);
  EXPECT_EQ(whole.delay_samples, 3);
  EXPECT_EQ(whole.fraction, 0.0);
  EXPECT_EQ(whole.Bd1.norm(), 0.0);
  EXPECT_LT((whole.Bd0 - plain.Bd).norm(), kExpTol * plain.Bd.norm());
  // Any ε: Γ₀ + Γ₁ = the delay-free ZOH input matrix (the whole interval, split at ε).
  const DelayedDiscretePair frac = DiscretizeZohDelayed(m.A, m.B, T, 3.7e-4);
  EXPECT_EQ(frac.delay_samples, 3);
  EXPECT_NEAR(frac.fraction, 0.7, 1e-9);
  EXPECT_LT((frac.Bd0 + frac.Bd1 - plain.Bd).norm(), 1e-12 * plain.Bd.norm());
  EXPECT_LT((frac.Ad - plain.Ad).norm(), 1e-12);
  EXPECT_THROW(DiscretizeZohDelayed(m.A, m.B, T, -1e-5), InputError);
  EXPECT_THROW(DiscretizeZohDelayed(m.A, m.B, T, std::numeric_limits<double>::infinity()),
               InputError);
}

// Fine-step reference: the continuous system under u(t − τ), u held per sample, integrated by
// exact ZOH over sub-steps of Ts/1000; the delayed input of each sub-step is evaluated at its
// midpoint in continuous time (the sub-step grid contains the switching instants kTs + ε because
// ε is a multiple of Ts/1000, so the reference has no switching error).
Eigen::VectorXd FineStepOutput(const StateSpaceModel& m, const Eigen::VectorXd& u, double Ts,
                               double tau) {
  constexpr int kSub = 1000;
  const double h = Ts / kSub;
  const DiscretePair fine = DiscretizeZoh(m.A, m.B, h);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m.num_states());
  Eigen::VectorXd y(u.size());
  for (Eigen::Index k = 0; k < u.size(); ++k) {
    // u(t_k − τ) at the sample instant (right-continuous hold).
    const double tk = k * Ts - tau;
    const long jk = static_cast<long>(std::floor(tk / Ts + 1e-9));
    const double uk = jk >= 0 ? u[jk] : 0.0;
    y[k] = (m.C * x)(0) + m.D(0, 0) * uk;
    for (int s = 0; s < kSub; ++s) {
      const double t_mid = k * Ts + (s + 0.5) * h - tau;
      const long j = static_cast<long>(std::floor(t_mid / Ts));
      const double v = j >= 0 ? u[j] : 0.0;
      x = fine.Ad * x + fine.Bd * v;
    }
  }
  return y;
}

Eigen::VectorXd RandomHeldInput(int samples) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd u(samples);
  for (int k = 0; k < samples; ++k) u[k] = g(rng);
  return u;
}

TEST(DelayAugmentedDiscrete, MatchesFineStepSimulation) {
  const double Ts = 1e-4;
  const Eigen::VectorXd u = RandomHeldInput(400);
  for (double tau : {0.0, 3.7e-4 /* 3.7 samples */, 0.25e-4, 2e-4}) {
    StateSpaceModel m = testing::SpecPlungeDrive();
    m.input_delay_s = tau;
    const StateSpaceModel aug = DelayAugmentedDiscrete(m, Ts);
    EXPECT_EQ(aug.num_states(), 2 + DelayStates(tau, Ts)) << tau;
    EXPECT_EQ(aug.input_delay_s, 0.0);
    const Eigen::VectorXd y_aug =
        SimulateDiscrete(aug.A, aug.B, aug.C, aug.D, Eigen::VectorXd::Zero(aug.num_states()), u)
            .col(0);
    const Eigen::VectorXd y_ref = FineStepOutput(m, u, Ts, tau);
    EXPECT_LT((y_aug - y_ref).norm(), kFineStepRelTol * y_ref.norm()) << "tau " << tau;
    // The delay-free model is visibly different (the test can fail).
    if (tau > 0) {
      StateSpaceModel m0 = testing::SpecPlungeDrive();
      const StateSpaceModel a0 = DelayAugmentedDiscrete(m0, Ts);
      const Eigen::VectorXd y0 =
          SimulateDiscrete(a0.A, a0.B, a0.C, a0.D, Eigen::VectorXd::Zero(2), u).col(0);
      EXPECT_GT((y0 - y_ref).norm(), 1e-3 * y_ref.norm()) << tau;
    }
  }
}

TEST(DelayAugmentedDiscrete, FeedthroughActsOnTheDelayedInput) {
  const double Ts = 1e-4;
  const Eigen::VectorXd u = RandomHeldInput(300);
  StateSpaceModel m = testing::SpecPlungeDrive();
  m.D(0, 0) = 0.8;
  for (double tau : {1.5e-4, 2e-4}) {
    m.input_delay_s = tau;
    const StateSpaceModel aug = DelayAugmentedDiscrete(m, Ts);
    const Eigen::VectorXd y_aug =
        SimulateDiscrete(aug.A, aug.B, aug.C, aug.D, Eigen::VectorXd::Zero(aug.num_states()), u)
            .col(0);
    const Eigen::VectorXd y_ref = FineStepOutput(m, u, Ts, tau);
    EXPECT_LT((y_aug - y_ref).norm(), kFineStepRelTol * y_ref.norm()) << "tau " << tau;
  }
}

TEST(DelayAugmentedDiscrete, DiscreteModelsNeedWholeSamples) {
  StateSpaceModel m = testing::SpecPlungeDrive();
  const double Ts = 1e-4;
  StateSpaceModel d = ToDiscreteZoh(m, Ts);
  d.input_delay_s = 2e-4;
  const StateSpaceModel aug = DelayAugmentedDiscrete(d, Ts);
  EXPECT_EQ(aug.num_states(), 4);
  // A pure two-sample shift of the delay-free discrete model's output.
  const Eigen::VectorXd u = RandomHeldInput(50);
  const Eigen::VectorXd y =
      SimulateDiscrete(aug.A, aug.B, aug.C, aug.D, Eigen::VectorXd::Zero(4), u).col(0);
  const Eigen::VectorXd y0 =
      SimulateDiscrete(d.A, d.B, d.C, d.D, Eigen::VectorXd::Zero(2), u).col(0);
  EXPECT_LT((y.tail(48) - y0.head(48)).norm(), 1e-12 * y0.norm());
  d.input_delay_s = 2.5e-4;
  EXPECT_FALSE(d.Validate().empty());
  try {
    DelayAugmentedDiscrete(d, Ts);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input_delay_s"), std::string::npos) << e.what();
  }
}

std::string ErrorOf(const Json& j) {
  try {
    ModelFromJson(JsonReader(j, "model.json"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ModelInputDelay, JsonRoundTripAndHashOfDelayFreeModelsUnchanged) {
  StateSpaceModel m = testing::SpecPlungeDrive();
  const Json plain = ModelToJson(m);
  EXPECT_FALSE(plain.contains("input_delay_s"));  // existing files and hashes unchanged
  EXPECT_EQ(ModelFromJson(JsonReader(plain, "m.json")).input_delay_s, 0.0);
  m.input_delay_s = 3.7e-4;
  const Json j = ModelToJson(m);
  ASSERT_TRUE(j.contains("input_delay_s"));
  const StateSpaceModel back = ModelFromJson(JsonReader(j, "m.json"));
  EXPECT_EQ(back.input_delay_s, 3.7e-4);
  EXPECT_NE(ModelHash(back), ModelHash(testing::SpecPlungeDrive()));
  const std::string dir = testing::MakeTempDir("delay_model");
  SaveModel(dir + "/m.json", m);
  EXPECT_EQ(LoadModel(dir + "/m.json").input_delay_s, 3.7e-4);
}

TEST(ModelInputDelay, BadValuesNameTheKey) {
  const Json good = ModelToJson(testing::SpecPlungeDrive());
  Json v = good;
  v["input_delay_s"] = -1e-4;
  EXPECT_NE(ErrorOf(v).find("model.json: key 'input_delay_s': expected a delay in seconds >= 0"),
            std::string::npos)
      << ErrorOf(v);
  v["input_delay_s"] = "0.3 ms";
  EXPECT_NE(ErrorOf(v).find("model.json: key 'input_delay_s': expected a number"),
            std::string::npos)
      << ErrorOf(v);
  v["input_delay_s"] = std::numeric_limits<double>::infinity();
  EXPECT_NE(ErrorOf(v).find("model.json: key 'input_delay_s': expected a finite number"),
            std::string::npos)
      << ErrorOf(v);
  v = good;
  v["time_domain"] = "discrete";
  v["sample_time_s"] = 1e-4;
  v["input_delay_s"] = 2.5e-4;
  EXPECT_NE(ErrorOf(v).find("model.json: key 'input_delay_s': a discrete model's delay must be a "
                            "whole number of samples"),
            std::string::npos)
      << ErrorOf(v);
  v["input_delay_s"] = 3e-4;
  EXPECT_EQ(ErrorOf(v), "");
}

TEST(ModelInputDelay, CliRefusesBadDelayWithExitStatus2) {
  const std::string dir = testing::MakeTempDir("delay_cli");
  Json model = ModelToJson(testing::SpecPlungeDrive());
  model["input_delay_s"] = -0.001;
  WriteJsonFileAtomically(dir + "/plunge.json", model);
  Json design = ReadJsonFile(testing::SourceDir() + "/data/designs/default.json");
  design["dofs"]["plunge"]["model"] = "plunge.json";
  design["dofs"]["pitch"]["model"] = testing::SourceDir() + "/data/models/pitch.json";
  WriteJsonFileAtomically(dir + "/design.json", design);
  const testing::CliResult r =
      testing::RunVsds({"synthesize", "--design", dir + "/design.json", "--out", dir + "/c.json"});
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("plunge.json: key 'input_delay_s'"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vsds
