#pragma once
// Comedi DAQ backend: drive voltages on analog outputs, motor encoders on counter channels, force
// and torque from analog inputs or an ATI Net F/T. Built only when libcomedi-dev is found
// (VSDS_HAVE_COMEDI); compile-tested in CI, no hardware test here.
#include <memory>
#include <string>
#include <vector>

#include "runtime/comedi_config.h"
#include "runtime/rig_backend.h"

namespace vsds::runtime {

class ComediBackend : public RigBackend {
 public:
  explicit ComediBackend(const ComediBackendOptions& options);
  ~ComediBackend() override;
  std::string Describe() const override;
  bool Start(std::string* error) override;
  ReadStatus Read(SensorFrame* frame) noexcept override;
  WriteStatus Write(const DriveCommand& command) noexcept override;
  void Stop() noexcept override;
  std::vector<std::string> Warnings() const override;
  double plunge_m_per_count() const noexcept override { return options_.plunge_m_per_count; }
  double pitch_rad_per_count() const noexcept override { return options_.pitch_rad_per_count; }

 private:
  struct Impl;
  ComediBackendOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vsds::runtime
