#include "runtime/comedi_config.h"

#include <cmath>

#include "common/error.h"
#include "common/json_io.h"

namespace vsds::runtime {

bool ComediBackendOptions::IsValid(std::string* error) const {
  if (device.empty()) {
    *error = "comedi: device is required";
    return false;
  }
  if (analog_out.subdevice < 0 || encoders.subdevice < 0 ||
      (!force_from_netft && analog_in.subdevice < 0)) {
    *error = "comedi: analog_out, encoders and the force source need a subdevice";
    return false;
  }
  if (!(plunge_m_per_count > 0) || !(pitch_rad_per_count > 0)) {
    *error = "comedi: encoder scale factors must be > 0";
    return false;
  }
  if (safety_outputs.subdevice >= 0 &&
      (safety_outputs.brake_channel < 0 || safety_outputs.tunnel_stop_channel < 0 ||
       safety_outputs.brake_channel == safety_outputs.tunnel_stop_channel)) {
    *error = "comedi: safety_outputs need two distinct channels >= 0";
    return false;
  }
  if (airspeed.subdevice >= 0 && (!std::isfinite(airspeed.per_volt) || airspeed.per_volt == 0 ||
                                  !std::isfinite(airspeed.offset_v))) {
    *error = "comedi: airspeed mps_per_volt must be finite and nonzero, offset_v finite";
    return false;
  }
  if (force_from_netft) return netft.IsValid(error);
  for (int i = 0; i < 2; ++i) {
    if (!std::isfinite(per_volt[i]) || per_volt[i] == 0 || !std::isfinite(offset_v[i])) {
      *error = "comedi: force per_volt must be finite and nonzero, offset_v finite";
      return false;
    }
  }
  return true;
}

namespace {
int Aref(const JsonReader& r) {
  const std::string aref = r.GetString("aref", "ground");
  if (aref == "ground") return 0;
  if (aref == "common") return 1;
  if (aref == "diff") return 2;
  r.Fail("aref", "expected \"ground\", \"common\" or \"diff\"");
}

int Index(const JsonReader& r, const std::string& key) {
  const int v = r.GetInt(key);
  if (v < 0) r.Fail(key, "expected an index >= 0");
  return v;
}

void ReadSafetyOutputs(const JsonReader& r, ComediDigitalOutputs* o) {
  r.RequireKnownKeys({"subdevice", "brake_channel", "tunnel_stop_channel", "active_high"});
  o->subdevice = Index(r, "subdevice");
  o->brake_channel = Index(r, "brake_channel");
  o->tunnel_stop_channel = Index(r, "tunnel_stop_channel");
  o->active_high = r.GetBool("active_high", true);
}

void ReadAirspeed(const JsonReader& r, ComediAnalogInput* a) {
  r.RequireKnownKeys({"subdevice", "channel", "range", "aref", "mps_per_volt", "offset_v"});
  a->subdevice = Index(r, "subdevice");
  a->channel = Index(r, "channel");
  a->range = r.GetInt("range", 0);
  a->aref = Aref(r);
  a->per_volt = r.GetDouble("mps_per_volt");
  if (!(a->per_volt != 0) || !std::isfinite(a->per_volt))
    r.Fail("mps_per_volt", "expected a nonzero finite scale (m/s per V)");
  a->offset_v = r.GetDouble("offset_v", 0.0);
}

void ReadChannels(const JsonReader& r, ComediChannels* c) {
  c->subdevice = r.GetInt("subdevice");
  if (c->subdevice < 0) r.Fail("subdevice", "expected a subdevice index >= 0");
  const Eigen::VectorXd ch = r.GetVector("channels");
  if (ch.size() != 2) r.Fail("channels", "expected [plunge, pitch] (2 channel indices)");
  for (int i = 0; i < 2; ++i) {
    if (ch[i] < 0 || ch[i] != std::floor(ch[i]))
      r.Fail("channels", "expected channel indices >= 0");
    c->channels[i] = int(ch[i]);
  }
  c->range = r.GetInt("range", 0);
  c->aref = Aref(r);
}

int AxisIndex(const JsonReader& r, const std::string& key, const std::string& def) {
  static const char* kAxes[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
  const std::string a = r.GetString(key, def);
  for (int i = 0; i < 6; ++i)
    if (a == kAxes[i]) return i;
  r.Fail(key, "expected one of Fx, Fy, Fz, Tx, Ty, Tz");
}
}  // namespace

ComediBackendOptions LoadComediConfig(const std::string& path) {
  Json storage;
  const JsonReader root = JsonReader::FromFile(path, &storage);
  root.RequireFormat("vsds.comedi", {1});
  ComediBackendOptions o;
  o.device = root.GetString("device", o.device);
  ReadChannels(root.Child("analog_out"), &o.analog_out);
  const JsonReader enc = root.Child("encoders");
  ReadChannels(enc, &o.encoders);
  o.plunge_m_per_count = enc.GetPositiveDouble("plunge_m_per_count");
  o.pitch_rad_per_count = enc.GetPositiveDouble("pitch_rad_per_count");
  const JsonReader force = root.Child("force");
  const std::string source = force.GetString("source");
  if (source == "analog_in") {
    ReadChannels(force, &o.analog_in);
    const Eigen::VectorXd pv = force.GetVector("per_volt");
    if (pv.size() != 2 || pv[0] == 0 || pv[1] == 0)
      force.Fail("per_volt", "expected [N per V, N m per V], both nonzero");
    o.per_volt[0] = pv[0];
    o.per_volt[1] = pv[1];
    if (force.Has("offset_v")) {
      const Eigen::VectorXd off = force.GetVector("offset_v");
      if (off.size() != 2) force.Fail("offset_v", "expected [plunge, pitch] offsets in V");
      o.offset_v[0] = off[0];
      o.offset_v[1] = off[1];
    }
  } else if (source == "netft") {
    o.force_from_netft = true;
    o.netft.host = force.GetString("host");
    o.netft.port = force.GetInt("port", netft::kDefaultPort);
    o.netft.counts_per_force = force.GetPositiveDouble("counts_per_force");
    o.netft.counts_per_torque = force.GetPositiveDouble("counts_per_torque");
    o.netft_axis[0] = AxisIndex(force, "plunge_axis", "Fz");
    o.netft_axis[1] = AxisIndex(force, "pitch_axis", "Ty");
    o.netft_sign[0] = force.GetDouble("plunge_sign", 1);
    o.netft_sign[1] = force.GetDouble("pitch_sign", 1);
  } else {
    force.Fail("source", "expected \"analog_in\" or \"netft\"");
  }
  if (root.Has("safety_outputs"))
    ReadSafetyOutputs(root.Child("safety_outputs"), &o.safety_outputs);
  if (root.Has("airspeed")) ReadAirspeed(root.Child("airspeed"), &o.airspeed);
  std::string error;
  if (!o.IsValid(&error)) throw InputError(path + ": " + error);
  return o;
}

BackendEntry ComediBackendEntry() {
  return {
      "comedi:", "comedi:CONFIG.json",
      "a DAQ card through Comedi (vsds.comedi/1): analog outputs, encoder counters, force from "
      "analog inputs or a Net F/T; needs libcomedi-dev at build time",
      [](const BackendRequest& r) {
        return MakeComediBackend(LoadComediConfig(r.spec.substr(std::string("comedi:").size())));
      }};
}

#if !defined(VSDS_HAVE_COMEDI)
std::unique_ptr<RigBackend> MakeComediBackend(const ComediBackendOptions&) {
  throw InputError("--rig comedi:...: this vsds was built without libcomedi-dev");
}
#endif

}  // namespace vsds::runtime
