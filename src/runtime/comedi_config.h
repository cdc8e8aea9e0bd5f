#pragma once
// Configuration of the Comedi DAQ backend (`vsds.comedi/1`), loadable and checked without the
// hardware or libcomedi; the backend itself (comedi_backend.h) is built only with libcomedi-dev.
//
// { "format": "vsds.comedi/1", "device": "/dev/comedi0",
//   "analog_out": {"subdevice": 1, "channels": [0, 1], "range": 0},
//   "encoders":   {"subdevice": 4, "channels": [0, 1],
//                  "plunge_m_per_count": 4.148e-6, "pitch_rad_per_count": 6.283e-4},
//   "force": {"source": "analog_in", "subdevice": 0, "channels": [0, 1], "range": 0,
//             "aref": "ground"|"common"|"diff", "per_volt": [40.0, 2.0], "offset_v": [0, 0]}
//        or {"source": "netft", "host": "192.168.1.1", "port": 49152, "counts_per_force": 1e6,
//            "counts_per_torque": 1e6, "plunge_axis": "Fz", "pitch_axis": "Ty",
//            "plunge_sign": 1, "pitch_sign": 1},
//   "safety_outputs": {"subdevice": 2, "brake_channel": 0, "tunnel_stop_channel": 1,
//                      "active_high": true},                              (optional, see below)
//   "airspeed": {"subdevice": 0, "channel": 4, "range": 0, "aref": "ground",
//                "mps_per_volt": 10.0, "offset_v": 0.0} }                   (optional)
// Channel arrays are [plunge, pitch]. safety_outputs are digital outputs (comedi_dio_write) for the
// airfoil's brake and the tunnel interlock (runtime/safety.h); without them a zero-and-brake fault
// can only zero the drives, which the backend's Warnings() say. airspeed is an analog input
// (pitot transducer or the tunnel controller's speed output); without it a restrained airfoil is
// released only when the operator confirms the wind is off.
#include <memory>
#include <string>

#include "runtime/backend_registry.h"
#include "runtime/netft.h"

namespace vsds::runtime {

struct ComediChannels {
  int subdevice = -1;
  int channels[2] = {0, 1};
  int range = 0;
  int aref = 0;  // AREF_GROUND = 0, AREF_COMMON = 1, AREF_DIFF = 2 (comedi.h values)
};

struct ComediDigitalOutputs {
  int subdevice = -1;  // -1: none configured
  int brake_channel = 0;
  int tunnel_stop_channel = 1;
  bool active_high = true;  // the asserted level
};

struct ComediAnalogInput {
  int subdevice = -1;  // -1: none configured
  int channel = 0;
  int range = 0;
  int aref = 0;
  double per_volt = 1;  // m/s per V
  double offset_v = 0;
};

struct ComediBackendOptions {
  std::string device = "/dev/comedi0";
  ComediChannels analog_out;  // drive voltages
  ComediChannels encoders;    // counter subdevice, counts read with comedi_data_read
  double plunge_m_per_count = 0;
  double pitch_rad_per_count = 0;
  bool force_from_netft = false;
  ComediChannels analog_in;     // force/torque amplifier outputs (when not Net F/T)
  double per_volt[2] = {1, 1};  // N per V, N m per V
  double offset_v[2] = {0, 0};
  NetFtOptions netft;          // when force_from_netft
  int netft_axis[2] = {2, 4};  // indices into Fx Fy Fz Tx Ty Tz for [plunge, pitch]
  double netft_sign[2] = {1, 1};
  ComediDigitalOutputs safety_outputs;  // brake and tunnel interlock
  ComediAnalogInput airspeed;           // the tunnel's airspeed signal
  bool IsValid(std::string* error) const;
};

// Loads `vsds.comedi/1`; InputError naming the file and key.
ComediBackendOptions LoadComediConfig(const std::string& path);

// The ComediBackend of comedi_backend.h; InputError when this vsds was built without
// libcomedi-dev.
std::unique_ptr<RigBackend> MakeComediBackend(const ComediBackendOptions& options);

// `--rig comedi:CONFIG.json` (backend_registry.h): MakeComediBackend on the loaded config. Listed
// whether or not libcomedi-dev was found (the factory says so when it was not).
BackendEntry ComediBackendEntry();

}  // namespace vsds::runtime
