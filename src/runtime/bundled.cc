#include "runtime/bundled.h"

#include <cmath>
#include <vector>

namespace vsds::runtime {

SimRigBackend::SimRigBackend(const sim::RigParameters& rig, const sim::Scenario& scenario,
                             const sim::RigOptions& options)
    : rig_(rig, scenario, options) {}

bool SimRigBackend::Start(std::string*) {
  rig_.Reset();
  return true;
}

ReadStatus SimRigBackend::Read(SensorFrame* f) noexcept {
  const sim::RigMeasurement& m = rig_.measurement();
  const sim::RigTruth& t = rig_.truth();
  f->sequence = m.sequence;
  f->time_s = m.time_s;
  f->encoder_counts[0] = m.encoder_counts[0];
  f->encoder_counts[1] = m.encoder_counts[1];
  f->force_n = m.force_n;
  f->torque_nm = m.torque_nm;
  f->has_truth = true;
  f->truth_h_m = t.h_m;
  f->truth_alpha_rad = t.alpha_rad;
  f->truth_h_dot_m_s = t.h_dot_m_s;
  f->truth_alpha_dot_rad_s = t.alpha_dot_rad_s;
  f->truth_force_n = t.force_n;
  f->truth_torque_nm = t.torque_nm;
  return ReadStatus::kNewSample;
}

WriteStatus SimRigBackend::Write(const DriveCommand& c) noexcept {
  rig_.Step(c.u_v[0], c.u_v[1]);
  return WriteStatus::kOk;
}

IdealRigBackend::IdealRigBackend(const sim::Scenario& scenario, const sim::RigParameters& rig,
                                 double duration_s, double rate_hz)
    : scenario_(scenario),
      duration_s_(duration_s),
      rate_hz_(rate_hz),
      m_per_count_(rig.plunge.q_per_count()),
      rad_per_count_(rig.pitch.q_per_count()) {}

bool IdealRigBackend::Start(std::string*) {
  trajectory_ = sim::SimulateIdealSprings(scenario_, duration_s_, rate_hz_);
  k_ = 0;
  return !trajectory_.t.empty();
}

ReadStatus IdealRigBackend::Read(SensorFrame* f) noexcept {
  const size_t k = k_ < trajectory_.t.size() ? k_ : trajectory_.t.size() - 1;
  const sim::AirfoilState x(trajectory_.h[k], trajectory_.alpha[k], trajectory_.h_dot[k],
                            trajectory_.alpha_dot[k]);
  const Eigen::Vector2d force = sim::VirtualForce(scenario_, x);
  f->sequence = k + 1;
  f->time_s = trajectory_.t[k];
  f->encoder_counts[0] = int64_t(std::floor(x[0] / m_per_count_));
  f->encoder_counts[1] = int64_t(std::floor(x[1] / rad_per_count_));
  f->force_n = force[0];
  f->torque_nm = force[1];
  f->has_truth = true;
  f->truth_h_m = x[0];
  f->truth_alpha_rad = x[1];
  f->truth_h_dot_m_s = x[2];
  f->truth_alpha_dot_rad_s = x[3];
  f->truth_force_n = force[0];
  f->truth_torque_nm = force[1];
  return k_ < trajectory_.t.size() ? ReadStatus::kNewSample : ReadStatus::kNoNewSample;
}

WriteStatus IdealRigBackend::Write(const DriveCommand&) noexcept {
  ++k_;
  return WriteStatus::kOk;
}

VirtualLaw LawFor(const config::DofConfig& dof, const sim::VirtualLaw& scenario_law,
                  const std::string& what) {
  if (dof.law.given) {
    return VirtualLaw::FromCoefficients(dof.law.stiffness_poly, dof.law.damping,
                                        what + " (controller config law)");
  }
  std::vector<double> poly(scenario_law.stiffness_poly.data(),
                           scenario_law.stiffness_poly.data() + scenario_law.stiffness_poly.size());
  return VirtualLaw::FromCoefficients(poly, scenario_law.damping, what + " (scenario law)");
}

}  // namespace vsds::runtime
