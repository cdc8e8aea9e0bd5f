#pragma once
// `--rig sim`: the in-process simulated rig (sim/rig.h) as a runtime backend, stepped once per
// Write(). Read() and Write() are as real-time safe as the rig (no allocation, no exception).
#include <string>

#include "runtime/backend_registry.h"
#include "runtime/rig_backend.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::bundle {

class SimRigBackend : public runtime::RigBackend {
 public:
  SimRigBackend(const sim::RigParameters& rig, const sim::Scenario& scenario,
                const sim::RigOptions& options);
  std::string Describe() const override { return "sim"; }
  bool Start(std::string* error) override;  // Reset(): t = 0, the scenario's initial state
  runtime::ReadStatus Read(SensorFrame* frame) noexcept override;
  runtime::WriteStatus Write(const runtime::DriveCommand& command) noexcept override;
  void Stop() noexcept override {}
  double plunge_m_per_count() const noexcept override { return rig_.plunge_m_per_count(); }
  double pitch_rad_per_count() const noexcept override { return rig_.pitch_rad_per_count(); }
  EncoderQuantization encoder_quantization(int dof) const noexcept override {
    return rig_.encoder_quantization(dof);
  }
  const sim::SimulatedRig& rig() const { return rig_; }
  std::optional<runtime::EndStopReport> end_stops() const override;

 private:
  sim::SimulatedRig rig_;
};

// The rig parameters a request names (its rig_params_path, or the committed default).
sim::RigParameters RigParametersFor(const runtime::BackendRequest& request);

// The registry entry: loads the request's scenario and rig parameters, seeds the noise.
runtime::BackendEntry SimBackendEntry();

}  // namespace vsds::bundle
