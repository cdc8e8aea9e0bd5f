#include "bundle/ideal_backend.h"

#include <cmath>
#include <memory>

#include "bundle/sim_backend.h"

namespace vsds::bundle {

IdealRigBackend::IdealRigBackend(const sim::Scenario& scenario, const sim::RigParameters& rig,
                                 double duration_s, double rate_hz)
    : scenario_(scenario),
      duration_s_(duration_s),
      rate_hz_(rate_hz),
      m_per_count_(rig.plunge.q_per_count()),
      rad_per_count_(rig.pitch.q_per_count()),
      quantization_{rig.plunge.encoder_quantization, rig.pitch.encoder_quantization} {}

bool IdealRigBackend::Start(std::string*) {
  trajectory_ = sim::SimulateIdealSprings(scenario_, duration_s_, rate_hz_);
  k_ = 0;
  wind_off_ = false;
  return !trajectory_.t.empty();
}

runtime::ReadStatus IdealRigBackend::Read(SensorFrame* f) noexcept {
  const size_t k = k_ < trajectory_.t.size() ? k_ : trajectory_.t.size() - 1;
  const sim::AirfoilState x(trajectory_.h[k], trajectory_.alpha[k], trajectory_.h_dot[k],
                            trajectory_.alpha_dot[k]);
  const Eigen::Vector2d force = sim::VirtualForce(scenario_, x);
  f->sequence = k + 1;
  f->time_s = trajectory_.t[k];
  f->encoder_counts[0] = QuantizeToCount(x[0], m_per_count_, quantization_[0]);
  f->encoder_counts[1] = QuantizeToCount(x[1], rad_per_count_, quantization_[1]);
  f->force_n = force[0];
  f->torque_nm = force[1];
  f->has_truth = true;
  f->truth_h_m = x[0];
  f->truth_alpha_rad = x[1];
  f->truth_h_dot_m_s = x[2];
  f->truth_alpha_dot_rad_s = x[3];
  f->truth_force_n = force[0];
  f->truth_torque_nm = force[1];
  // No tunnel model: the physical springs hold the airfoil whatever the wind does, so the wind
  // reads off from the interlock on and the stop sequence ends after its two blends.
  f->airspeed_mps = wind_off_ ? 0.0 : scenario_.airspeed_mps;
  return k_ < trajectory_.t.size() ? runtime::ReadStatus::kNewSample
                                   : runtime::ReadStatus::kNoNewSample;
}

runtime::WriteStatus IdealRigBackend::Write(const runtime::DriveCommand& c) noexcept {
  if (c.tunnel_stop) wind_off_ = true;
  ++k_;
  return runtime::WriteStatus::kOk;
}

runtime::BackendEntry IdealBackendEntry() {
  return {"ideal", "ideal",
          "the airfoil on the scenario's perfect virtual springs (the reference a physical spring "
          "gives; commands are ignored)",
          [](const runtime::BackendRequest& r) -> std::unique_ptr<runtime::RigBackend> {
            return std::make_unique<IdealRigBackend>(sim::LoadScenario(r.scenario_path),
                                                     RigParametersFor(r), r.max_run_time_s + 1.0,
                                                     r.rate_hz);
          }};
}

}  // namespace vsds::bundle
