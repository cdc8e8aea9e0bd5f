#pragma once
// `--rig ideal`: the airfoil on perfect springs (sim::SimulateIdealSprings, computed in Start()),
// read through the same encoders as the simulated rig; the "measured" force is the exact virtual
// law on the true state. Commands are ignored: this is the reference a physical spring gives.
#include <string>

#include "runtime/backend_registry.h"
#include "runtime/rig_backend.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::bundle {

class IdealRigBackend : public runtime::RigBackend {
 public:
  IdealRigBackend(const sim::Scenario& scenario, const sim::RigParameters& rig, double duration_s,
                  double rate_hz);
  std::string Describe() const override { return "ideal"; }
  bool Start(std::string* error) override;
  runtime::ReadStatus Read(SensorFrame* frame) noexcept override;
  runtime::WriteStatus Write(const runtime::DriveCommand& command) noexcept override;
  void Stop() noexcept override {}
  double plunge_m_per_count() const noexcept override { return m_per_count_; }
  double pitch_rad_per_count() const noexcept override { return rad_per_count_; }
  EncoderQuantization encoder_quantization(int dof) const noexcept override {
    return quantization_[dof == 0 ? 0 : 1];
  }

 private:
  sim::Scenario scenario_;
  double duration_s_, rate_hz_;
  double m_per_count_, rad_per_count_;
  EncoderQuantization quantization_[2];  // the simulated rig's encoders (the same counts)
  sim::Trajectory trajectory_;
  size_t k_ = 0;
  bool wind_off_ = false;  // the interlock was asserted
};

// The registry entry: precomputes the request's max_run_time_s (+ 1 s) of the scenario.
runtime::BackendEntry IdealBackendEntry();

}  // namespace vsds::bundle
