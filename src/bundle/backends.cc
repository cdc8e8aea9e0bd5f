#include "bundle/backends.h"

#include "bundle/ideal_backend.h"
#include "bundle/sim_backend.h"
#include "runtime/comedi_config.h"
#include "runtime/udp_rig.h"

namespace vsds::bundle {

const runtime::BackendRegistry& RunBackends() {
  static const runtime::BackendRegistry registry = [] {
    runtime::BackendRegistry r;
    r.Add(SimBackendEntry());
    r.Add(IdealBackendEntry());
    r.Add(runtime::UdpBackendEntry());
    r.Add(runtime::ComediBackendEntry());
    return r;
  }();
  return registry;
}

}  // namespace vsds::bundle
