#include "control/dof_controller.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include "common/error.h"
#include "common/linear_systems.h"
#include "synthesis/design.h"
#include "synthesis/uie_lqg.h"
#include "testing/alloc_counter.h"
#include "testing/test_paths.h"

namespace vsds::control {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
constexpr double kPi = 3.14159265358979323846;

struct Fixture {
  StateSpaceModel model;
  config::DofConfig dof;
};

Fixture Plunge(config::Discretization method = config::Discretization::kDare) {
  const synthesis::Design d =
      synthesis::LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  for (const synthesis::DesignDof& dd : d.dofs) {
    if (dd.name != "plunge") continue;
    synthesis::SynthesisOptions o;
    o.rate_hz = d.rate_hz;
    o.method = method;
    o.points_per_decade = 20;
    const synthesis::DofSynthesisSummary s =
        synthesis::SynthesizeDof(dd.name, dd.model, dd.weights, o);
    Fixture f;
    f.model = dd.model;
    f.dof.name = "plunge";
    f.dof.continuous = s.continuous;
    f.dof.discrete = s.discrete;
    f.dof.discretization_method = method;
    return f;
  }
  ADD_FAILURE() << "no plunge DOF in the default design";
  return {};
}

// The plant as the rig presents it: ZOH at Ts, the command of sample k acts during sample k+1;
// d_in is an input disturbance (friction, inertia: what the UIE is for).
struct PlantSim {
  DiscretePair zoh;
  MatrixXd C;
  VectorXd x;
  double u_applied = 0.0;
  PlantSim(const StateSpaceModel& m, double Ts)
      : zoh(DiscretizeZoh(m.A, m.B, Ts)), C(m.C), x(VectorXd::Zero(m.num_states())) {}
  double y() const { return (C * x)(0); }
  void Advance(double u_next, double d_in) {
    x = zoh.Ad * x + zoh.Bd * (u_applied + d_in);
    u_applied = u_next;
  }
};

// The controller run sample by sample reproduces the sampled-data closed loop that synthesize
// verified (same delay convention): one model of timing, checked once.
TEST(DofController, MatchesTheVerifiedSampledClosedLoop) {
  for (bool uie : {true, false}) {
    for (config::Discretization method :
         {config::Discretization::kDare, config::Discretization::kTustin}) {
      const Fixture f = Plunge(method);
      DofController ctrl(f.dof, uie);
      const double Ts = ctrl.sample_time_s();
      PlantSim plant(f.model, Ts);
      const synthesis::ClosedLoopSystem cl =
          synthesis::SampledClosedLoop(f.model, f.dof.discrete, uie);
      VectorXd s = VectorXd::Zero(cl.A.rows());
      double worst = 0.0, scale = 0.0;
      for (int k = 0; k < 4000; ++k) {
        const double r = 5.0 * std::sin(2 * kPi * 3.0 * k * Ts) + (k > 100 ? 2.0 : 0.0);
        const double y = plant.y();
        const double u = ctrl.Step(r, y);
        plant.Advance(u, 0.0);
        const double y_cl = (cl.C * s)(0);
        s = cl.A * s + cl.B * r;
        worst = std::max(worst, std::abs(y - y_cl));
        scale = std::max(scale, std::abs(y_cl));
      }
      // Two evaluations of the same linear recursion in different orders: rounding only.
      EXPECT_LE(worst, 1e-10 * scale) << config::ToString(method) << (uie ? " uie" : " lqg");
    }
  }
}

TEST(DofController, TracksAStepWithIntegralAction) {
  const Fixture f = Plunge();
  DofController ctrl(f.dof, true);
  PlantSim plant(f.model, ctrl.sample_time_s());
  for (int k = 0; k < 20000; ++k) plant.Advance(ctrl.Step(10.0, plant.y()), 0.0);
  EXPECT_NEAR(plant.y(), 10.0, 1e-6);
  EXPECT_NEAR(ctrl.output_estimate(), plant.y(), 1e-6);
}

// A constant input disturbance d0 is what the UIE estimates: at steady state d̂_e = d0 and the
// observer's innovation vanishes.
TEST(DofController, UieEstimatesAConstantInputDisturbance) {
  const Fixture f = Plunge();
  DofController ctrl(f.dof, true);
  PlantSim plant(f.model, ctrl.sample_time_s());
  const double d0 = 0.7;  // V
  for (int k = 0; k < 40000; ++k) plant.Advance(ctrl.Step(3.0, plant.y()), d0);
  EXPECT_NEAR(ctrl.disturbance_estimate(), d0, 1e-4);
  EXPECT_NEAR(plant.y(), 3.0, 1e-4);
}

// Under a 2 Hz input disturbance (friction/inertia the models miss) the UIE-LQG tracks a 3 Hz
// force reference better than the standard LQG: the point of the UIE (system.md section 6).
TEST(DofController, UieTracksBetterThanLqgUnderInputDisturbance) {
  const Fixture f = Plunge();
  double rms[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    DofController ctrl(f.dof, i == 0);
    const double Ts = ctrl.sample_time_s();
    PlantSim plant(f.model, Ts);
    double sum = 0.0;
    int count = 0;
    for (int k = 0; k < 30000; ++k) {
      const double t = k * Ts;
      const double r = 10.0 * std::sin(2 * kPi * 3.0 * t);
      const double e = r - plant.y();
      if (t > 1.0) {
        sum += e * e;
        ++count;
      }
      plant.Advance(ctrl.Step(r, plant.y()), 0.5 * std::sin(2 * kPi * 2.0 * t) + 0.2);
    }
    rms[i] = std::sqrt(sum / count);
  }
  EXPECT_LT(rms[0], 0.5 * rms[1]) << "UIE " << rms[0] << " LQG " << rms[1];
}

TEST(DofController, ResetRestartsAndBadSamplesAreIgnored) {
  const Fixture f = Plunge();
  DofController ctrl(f.dof, true);
  double first[50], second[50];
  for (int k = 0; k < 50; ++k) first[k] = ctrl.Step(1.0, 0.01 * k);
  ctrl.Reset();
  EXPECT_EQ(ctrl.disturbance_estimate(), 0.0);
  for (int k = 0; k < 50; ++k) {
    if (k == 20) {
      EXPECT_EQ(ctrl.Step(std::numeric_limits<double>::quiet_NaN(), 0.0), 0.0);
      EXPECT_EQ(ctrl.Step(1.0, std::numeric_limits<double>::infinity()), 0.0);
    }
    second[k] = ctrl.Step(1.0, 0.01 * k);
  }
  for (int k = 0; k < 50; ++k) EXPECT_EQ(first[k], second[k]) << k;
}

TEST(DofController, StepAndResetAllocateNothing) {
  const Fixture f = Plunge();
  DofController ctrl(f.dof, true);
  double acc = 0.0;
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 1000; ++k) acc += ctrl.Step(1.0, 0.001 * k);
    ctrl.Reset();
    acc += ctrl.disturbance_estimate() + ctrl.output_estimate();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

// A plant model with an input delay gives a larger discrete design state ([x; 5 input states]
// for 0.37 ms at 10 kHz): sizes are still fixed at construction and Step allocates nothing.
TEST(DofController, DelayAugmentedStateIsAllocationFree) {
  const synthesis::Design d =
      synthesis::LoadDesign(vsds::testing::SourceDir() + "/data/designs/default.json");
  const synthesis::DesignDof& dd = d.dofs[0].name == "plunge" ? d.dofs[0] : d.dofs[1];
  StateSpaceModel delayed = dd.model;
  delayed.input_delay_s = 0.37e-3;
  synthesis::DofWeights w = dd.weights;
  w.uie_state_weight *= 1e-2;  // what 0.47 ms of total dead time supports (synthesis README)
  synthesis::SynthesisOptions o;
  o.rate_hz = d.rate_hz;
  o.points_per_decade = 20;
  const synthesis::DofSynthesisSummary s = synthesis::SynthesizeDof("plunge", delayed, w, o);
  config::DofConfig dof;
  dof.name = "plunge";
  dof.continuous = s.continuous;
  dof.discrete = s.discrete;
  DofController ctrl(dof, true);
  EXPECT_EQ(ctrl.num_states(), 7);
  double acc = 0.0;
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 1000; ++k) acc += ctrl.Step(1.0, 0.001 * k);
    ctrl.Reset();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

TEST(DofController, RefusesNonSisoAndInconsistentGainSets) {
  Fixture f = Plunge();
  config::DofConfig bad = f.dof;
  bad.discrete.B = MatrixXd::Zero(bad.discrete.A.rows(), 2);
  EXPECT_THROW(DofController(bad, true), InputError);
  bad = f.dof;
  bad.discrete.L = MatrixXd::Zero(1, 1);
  EXPECT_THROW(DofController(bad, true), InputError);
  bad = f.dof;
  bad.discrete.sample_time_s = 0.0;
  EXPECT_THROW(DofController(bad, false), InputError);
}

// The friction feedforward of data/rig/default.json's plunge chain as `vsds synthesize` would
// emit it (1 / the drive's DC gain of 4.12 N/V; smoothing 5 mm/s).
config::FrictionCompensation PlungeFriction(const StateSpaceModel& model) {
  config::FrictionCompensation c;
  c.model.coulomb = 0.8;
  c.model.breakaway = 1.2;
  c.model.stribeck_velocity = 0.01;
  c.model.smoothing_velocity = 5e-3;
  c.volts_per_unit = 1.0 / DcGain(model)(0, 0);
  c.max_voltage_v = c.model.breakaway * c.volts_per_unit;
  c.source = "test";
  return c;
}

// u = u_c − d̂_e + u_ff with u_ff = −F̂_dry(v)/G: the gains' part is the controller without the
// feedforward sample for sample (the feedforward is outside the observer: ẑ follows u_c), and the
// feedforward is the closed form. Under standard LQG there is none (the source's comparison).
TEST(DofController, FrictionFeedforwardAddsTheDryFrictionThroughTheDriveGain) {
  const Fixture f = Plunge();
  config::DofConfig with = f.dof;
  with.friction_compensation = PlungeFriction(f.model);
  DofController a(f.dof, true), b(with, true), lqg(with, false);
  EXPECT_TRUE(b.has_friction_compensation());
  EXPECT_FALSE(lqg.has_friction_compensation());
  DofController lqg_plain(f.dof, false);
  const double gain = DcGain(f.model)(0, 0);
  for (int k = 0; k < 400; ++k) {
    const double v = 0.05 * std::sin(2 * kPi * 2.0 * k * 1e-4 * 10);  // crosses zero 3 times
    const double r = std::sin(0.01 * k), y = 0.9 * std::sin(0.01 * k - 0.1);
    const double ua = a.Step(r, y, v), ub = b.Step(r, y, v);
    const FrictionModel& m = with.friction_compensation->model;
    // 1e-12 V: the sum's rounding at |u| of a few volts.
    EXPECT_NEAR(ub - ua, -m.DryForce(v) / gain, 1e-12) << k;
    EXPECT_NEAR(b.friction_feedforward(), -m.DryForce(v) / gain, 1e-15);
    EXPECT_EQ(lqg.Step(r, y, v), lqg_plain.Step(r, y, v));
  }
  // At rest and with an unknown velocity: no feedforward, the command is the gains' alone.
  EXPECT_EQ(b.Step(0.3, 0.2, 0.0), a.Step(0.3, 0.2, 0.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double u_nan = b.Step(0.3, 0.2, nan);
  EXPECT_EQ(u_nan, a.Step(0.3, 0.2, nan));
  EXPECT_TRUE(std::isfinite(u_nan));
  EXPECT_EQ(b.friction_feedforward(), 0.0);
  // Bounded: never more than F_S / G, however fast.
  b.Step(0.3, 0.2, 1e9);
  EXPECT_LE(std::abs(b.friction_feedforward()), 1.2 / gain * (1 + 1e-12));
}

TEST(DofController, FrictionFeedforwardStepAllocatesNothingAndBadCompensationIsRefused) {
  const Fixture f = Plunge();
  config::DofConfig with = f.dof;
  with.friction_compensation = PlungeFriction(f.model);
  DofController ctrl(with, true);
  double acc = 0.0;
  uint64_t allocations = 0;
  {
    vsds::testing::AllocationCounter counter;
    for (int k = 0; k < 1000; ++k) acc += ctrl.Step(1.0, 0.001 * k, 0.01 * std::sin(0.01 * k));
    ctrl.Reset();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(acc));
  config::DofConfig bad = with;
  bad.friction_compensation->model.breakaway = 0.5;  // below the Coulomb level
  EXPECT_THROW(DofController(bad, true), InputError);
  bad = with;
  bad.friction_compensation->model.smoothing_velocity = 0.0;
  EXPECT_THROW(DofController(bad, true), InputError);
}

}  // namespace
}  // namespace vsds::control
