#pragma once
// The bundled pieces behind the runtime's interfaces: the simulated rig and the ideal-spring
// reference as RigBackends, MESO as the StateEstimator, the UIE-LQG / LQG DofController as the
// ForceController. Each adapter is as real-time safe as what it wraps (all of them are).
#include <memory>
#include <string>

#include "config/controller_config.h"
#include "control/dof_controller.h"
#include "observer/meso.h"
#include "runtime/control_law.h"
#include "runtime/rig_backend.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::runtime {

// `--rig sim`: the in-process simulated rig, stepped once per Write().
class SimRigBackend : public RigBackend {
 public:
  SimRigBackend(const sim::RigParameters& rig, const sim::Scenario& scenario,
                const sim::RigOptions& options);
  std::string Describe() const override { return "sim"; }
  bool Start(std::string* error) override;  // Reset(): t = 0, the scenario's initial state
  ReadStatus Read(SensorFrame* frame) noexcept override;
  WriteStatus Write(const DriveCommand& command) noexcept override;
  void Stop() noexcept override {}
  double plunge_m_per_count() const noexcept override { return rig_.plunge_m_per_count(); }
  double pitch_rad_per_count() const noexcept override { return rig_.pitch_rad_per_count(); }
  const sim::SimulatedRig& rig() const { return rig_; }

 private:
  sim::SimulatedRig rig_;
};

// `--rig ideal`: the airfoil on perfect springs (sim::SimulateIdealSprings, computed in Start()),
// read through the same encoders as the simulated rig; the "measured" force is the exact virtual
// law on the true state. Commands are ignored: this is the reference a physical spring gives.
class IdealRigBackend : public RigBackend {
 public:
  IdealRigBackend(const sim::Scenario& scenario, const sim::RigParameters& rig, double duration_s,
                  double rate_hz);
  std::string Describe() const override { return "ideal"; }
  bool Start(std::string* error) override;
  ReadStatus Read(SensorFrame* frame) noexcept override;
  WriteStatus Write(const DriveCommand& command) noexcept override;
  void Stop() noexcept override {}
  double plunge_m_per_count() const noexcept override { return m_per_count_; }
  double pitch_rad_per_count() const noexcept override { return rad_per_count_; }

 private:
  sim::Scenario scenario_;
  double duration_s_, rate_hz_;
  double m_per_count_, rad_per_count_;
  sim::Trajectory trajectory_;
  size_t k_ = 0;
};

class MesoEstimator : public StateEstimator {
 public:
  MesoEstimator(const observer::MesoParams& params, double rate_hz) : meso_(params, rate_hz) {}
  void Reset(const double q[2]) noexcept override { meso_.Reset(Eigen::Vector2d(q[0], q[1])); }
  void Step(const double q[2]) noexcept override { meso_.Step(Eigen::Vector2d(q[0], q[1])); }
  void Estimate(double q_hat[2], double q_dot_hat[2]) const noexcept override {
    const Eigen::Vector2d p = meso_.position(), v = meso_.velocity();
    q_hat[0] = p[0];
    q_hat[1] = p[1];
    q_dot_hat[0] = v[0];
    q_dot_hat[1] = v[1];
  }

 private:
  observer::DiscreteMeso meso_;
};

class UieLqgController : public ForceController {
 public:
  UieLqgController(const config::DofConfig& dof, bool use_uie) : c_(dof, use_uie) {}
  void Reset() noexcept override { c_.Reset(); }
  double Step(double reference, double measured) noexcept override {
    return c_.Step(reference, measured);
  }
  double disturbance_estimate() const noexcept override { return c_.disturbance_estimate(); }
  double output_estimate() const noexcept override { return c_.output_estimate(); }

 private:
  control::DofController c_;
};

// The virtual law a run uses for one DOF: the config's when it gives one, else the scenario's.
VirtualLaw LawFor(const config::DofConfig& dof, const sim::VirtualLaw& scenario_law,
                  const std::string& what);

}  // namespace vsds::runtime
