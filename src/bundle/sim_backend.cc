#include "bundle/sim_backend.h"

#include <memory>

namespace vsds::bundle {

SimRigBackend::SimRigBackend(const sim::RigParameters& rig, const sim::Scenario& scenario,
                             const sim::RigOptions& options)
    : rig_(rig, scenario, options) {}

bool SimRigBackend::Start(std::string*) {
  rig_.Reset();
  return true;
}

runtime::ReadStatus SimRigBackend::Read(SensorFrame* f) noexcept {
  *f = rig_.measurement();  // the rig produces the runtime's frame type, truth included
  return runtime::ReadStatus::kNewSample;
}

std::optional<runtime::EndStopReport> SimRigBackend::end_stops() const {
  const sim::EndStopStats& st = rig_.end_stop_stats();
  runtime::EndStopReport e;
  for (int i = 0; i < 2; ++i) {
    e.impacts[i] = st.impacts[i];
    e.peak_force[i] = st.peak_force[i];
  }
  return e;
}

runtime::WriteStatus SimRigBackend::Write(const runtime::DriveCommand& c) noexcept {
  // The simulated rig has no brake mechanism: the brake output is an event (the run log's brake
  // column and the summary's stop block). The interlock spins the simulated tunnel down.
  if (c.tunnel_stop) rig_.RequestWindOff();
  rig_.Step(c.u_v[0], c.u_v[1]);
  return runtime::WriteStatus::kOk;
}

sim::RigParameters RigParametersFor(const runtime::BackendRequest& r) {
  return r.rig_params_path.empty() ? sim::DefaultRigParameters()
                                   : sim::LoadRigParameters(r.rig_params_path);
}

runtime::BackendEntry SimBackendEntry() {
  return {"sim", "sim",
          "the bundled simulated rig in process (vsds.rig/1 from --rig-params, default "
          "data/rig/default.json)",
          [](const runtime::BackendRequest& r) -> std::unique_ptr<runtime::RigBackend> {
            sim::RigOptions ro;
            ro.rate_hz = r.rate_hz;
            ro.seed = r.seed;
            return std::make_unique<SimRigBackend>(RigParametersFor(r),
                                                   sim::LoadScenario(r.scenario_path), ro);
          }};
}

}  // namespace vsds::bundle
