#include "runtime/comedi_backend.h"

#include <comedilib.h>

#include <cmath>
#include <limits>

#include "runtime/timing.h"

namespace vsds::runtime {

struct ComediBackend::Impl {
  comedi_t* dev = nullptr;
  comedi_range* ao_range[2] = {nullptr, nullptr};
  lsampl_t ao_max[2] = {0, 0};
  comedi_range* ai_range[2] = {nullptr, nullptr};
  lsampl_t ai_max[2] = {0, 0};
  lsampl_t counter_max[2] = {0, 0};
  lsampl_t last_raw[2] = {0, 0};
  int64_t counts[2] = {0, 0};  // unwrapped
  uint64_t sequence = 0;
  int64_t t0_ns = 0;
  std::unique_ptr<NetFtClient> netft;
  NetFtSample ft;
  comedi_range* airspeed_range = nullptr;
  lsampl_t airspeed_max = 0;
  int outputs_written = -1;  // bit0 brake, bit1 tunnel stop as last written (-1: never)
};

std::vector<std::string> ComediBackend::Warnings() const {
  std::vector<std::string> w;
  if (options_.safety_outputs.subdevice < 0) {
    w.push_back(options_.device +
                ": no safety_outputs configured: a fault in which the loop cannot act zeroes the "
                "drives but cannot engage the brake or stop the tunnel");
  }
  if (options_.airspeed.subdevice < 0) {
    w.push_back(options_.device +
                ": no airspeed input configured: after a stop the airfoil stays restrained until "
                "the operator confirms the wind is off (kill -USR1 the vsds run process)");
  }
  return w;
}

ComediBackend::ComediBackend(const ComediBackendOptions& options)
    : options_(options), impl_(new Impl) {}

ComediBackend::~ComediBackend() { Stop(); }

std::string ComediBackend::Describe() const { return "comedi:" + options_.device; }

bool ComediBackend::Start(std::string* error) {
  if (!options_.IsValid(error)) return false;
  Stop();
  Impl& m = *impl_;
  m.dev = comedi_open(options_.device.c_str());
  if (m.dev == nullptr) {
    *error = options_.device + ": " + comedi_strerror(comedi_errno());
    return false;
  }
  // Out-of-range conversions give NaN (caught by the supervisor) instead of a clipped value.
  comedi_set_global_oor_behavior(COMEDI_OOR_NAN);
  for (int i = 0; i < 2; ++i) {
    const ComediChannels& ao = options_.analog_out;
    m.ao_range[i] = comedi_get_range(m.dev, ao.subdevice, ao.channels[i], ao.range);
    m.ao_max[i] = comedi_get_maxdata(m.dev, ao.subdevice, ao.channels[i]);
    const ComediChannels& enc = options_.encoders;
    m.counter_max[i] = comedi_get_maxdata(m.dev, enc.subdevice, enc.channels[i]);
    if (m.ao_range[i] == nullptr || m.ao_max[i] == 0 || m.counter_max[i] == 0) {
      *error = options_.device + ": analog output or counter channel not available: " +
               comedi_strerror(comedi_errno());
      Stop();
      return false;
    }
    if (comedi_data_read(m.dev, enc.subdevice, enc.channels[i], 0, 0, &m.last_raw[i]) < 0) {
      *error =
          options_.device + ": cannot read encoder counter: " + comedi_strerror(comedi_errno());
      Stop();
      return false;
    }
    m.counts[i] = 0;
    if (!options_.force_from_netft) {
      const ComediChannels& ai = options_.analog_in;
      m.ai_range[i] = comedi_get_range(m.dev, ai.subdevice, ai.channels[i], ai.range);
      m.ai_max[i] = comedi_get_maxdata(m.dev, ai.subdevice, ai.channels[i]);
      if (m.ai_range[i] == nullptr || m.ai_max[i] == 0) {
        *error = options_.device + ": analog input channel not available";
        Stop();
        return false;
      }
    }
  }
  if (options_.force_from_netft) {
    m.netft.reset(new NetFtClient(options_.netft));
    if (!m.netft->Start(error)) {
      Stop();
      return false;
    }
  }
  const ComediDigitalOutputs& so = options_.safety_outputs;
  if (so.subdevice >= 0 &&
      (comedi_dio_config(m.dev, so.subdevice, so.brake_channel, COMEDI_OUTPUT) < 0 ||
       comedi_dio_config(m.dev, so.subdevice, so.tunnel_stop_channel, COMEDI_OUTPUT) < 0)) {
    *error = options_.device +
             ": cannot configure the safety outputs: " + comedi_strerror(comedi_errno());
    Stop();
    return false;
  }
  const ComediAnalogInput& as = options_.airspeed;
  if (as.subdevice >= 0) {
    m.airspeed_range = comedi_get_range(m.dev, as.subdevice, as.channel, as.range);
    m.airspeed_max = comedi_get_maxdata(m.dev, as.subdevice, as.channel);
    if (m.airspeed_range == nullptr || m.airspeed_max == 0) {
      *error = options_.device + ": airspeed input channel not available";
      Stop();
      return false;
    }
  }
  m.outputs_written = -1;
  DriveCommand zero;
  if (Write(zero) != WriteStatus::kOk) {
    *error = options_.device + ": cannot write the analog outputs";
    Stop();
    return false;
  }
  m.sequence = 0;
  m.t0_ns = MonotonicNowNs();
  return true;
}

ReadStatus ComediBackend::Read(SensorFrame* frame) noexcept {
  Impl& m = *impl_;
  if (m.dev == nullptr) return ReadStatus::kIoError;
  const ComediChannels& enc = options_.encoders;
  for (int i = 0; i < 2; ++i) {
    lsampl_t raw = 0;
    if (comedi_data_read(m.dev, enc.subdevice, enc.channels[i], 0, 0, &raw) < 0) {
      return ReadStatus::kIoError;
    }
    // Counters wrap at maxdata + 1: unwrap with the signed difference modulo the counter width.
    const uint64_t modulus = uint64_t(m.counter_max[i]) + 1;
    int64_t d = int64_t((uint64_t(raw) + modulus - uint64_t(m.last_raw[i])) % modulus);
    if (d > int64_t(modulus / 2)) d -= int64_t(modulus);
    m.counts[i] += d;
    m.last_raw[i] = raw;
    frame->encoder_counts[i] = m.counts[i];
  }
  double f[2];
  if (options_.force_from_netft) {
    const ReadStatus s = m.netft->Poll(&m.ft);
    if (s == ReadStatus::kIoError) return s;
    for (int i = 0; i < 2; ++i) {
      const int a = options_.netft_axis[i];
      f[i] = options_.netft_sign[i] * (a < 3 ? m.ft.force_n[a] : m.ft.torque_nm[a - 3]);
    }
  } else {
    const ComediChannels& ai = options_.analog_in;
    for (int i = 0; i < 2; ++i) {
      lsampl_t raw = 0;
      if (comedi_data_read(m.dev, ai.subdevice, ai.channels[i], ai.range, ai.aref, &raw) < 0) {
        return ReadStatus::kIoError;
      }
      const double v = comedi_to_phys(raw, m.ai_range[i], m.ai_max[i]);
      f[i] = options_.per_volt[i] * (v - options_.offset_v[i]);
    }
  }
  frame->force_n = f[0];
  frame->torque_nm = f[1];
  frame->sequence = ++m.sequence;
  frame->time_s = double(MonotonicNowNs() - m.t0_ns) * 1e-9;
  frame->has_truth = false;
  frame->airspeed_mps = std::numeric_limits<double>::quiet_NaN();
  const ComediAnalogInput& as = options_.airspeed;
  if (as.subdevice >= 0) {
    lsampl_t raw = 0;
    if (comedi_data_read(m.dev, as.subdevice, as.channel, as.range, as.aref, &raw) < 0) {
      return ReadStatus::kIoError;
    }
    // Out of range gives NaN (COMEDI_OOR_NAN): the hold then continues, never a false "wind off".
    frame->airspeed_mps =
        as.per_volt * (comedi_to_phys(raw, m.airspeed_range, m.airspeed_max) - as.offset_v);
  }
  return ReadStatus::kNewSample;
}

WriteStatus ComediBackend::Write(const DriveCommand& command) noexcept {
  Impl& m = *impl_;
  if (m.dev == nullptr) return WriteStatus::kIoError;
  const ComediChannels& ao = options_.analog_out;
  for (int i = 0; i < 2; ++i) {
    const double u = command.u_v[i];
    if (!std::isfinite(u)) return WriteStatus::kIoError;  // never convert NaN to a code
    const lsampl_t code = comedi_from_phys(u, m.ao_range[i], m.ao_max[i]);
    if (comedi_data_write(m.dev, ao.subdevice, ao.channels[i], ao.range, ao.aref, code) != 1) {
      return WriteStatus::kIoError;
    }
  }
  // The digital outputs only when they change: one syscall per edge, not per period.
  const ComediDigitalOutputs& so = options_.safety_outputs;
  const int want = (command.brake ? 1 : 0) | (command.tunnel_stop ? 2 : 0);
  if (so.subdevice >= 0 && want != m.outputs_written) {
    const unsigned on = so.active_high ? 1u : 0u, off = 1u - on;
    if (comedi_dio_write(m.dev, so.subdevice, so.brake_channel, command.brake ? on : off) < 0 ||
        comedi_dio_write(m.dev, so.subdevice, so.tunnel_stop_channel,
                         command.tunnel_stop ? on : off) < 0) {
      return WriteStatus::kIoError;
    }
    m.outputs_written = want;
  }
  return WriteStatus::kOk;
}

void ComediBackend::Stop() noexcept {
  Impl& m = *impl_;
  if (m.dev != nullptr) {
    const ComediChannels& ao = options_.analog_out;
    for (int i = 0; i < 2; ++i) {
      if (m.ao_range[i] != nullptr) {
        comedi_data_write(m.dev, ao.subdevice, ao.channels[i], ao.range, ao.aref,
                          comedi_from_phys(0.0, m.ao_range[i], m.ao_max[i]));
      }
    }
    comedi_close(m.dev);
    m.dev = nullptr;
  }
  if (m.netft) {
    m.netft->Stop();
    m.netft.reset();
  }
}

std::unique_ptr<RigBackend> MakeComediBackend(const ComediBackendOptions& options) {
  return std::make_unique<ComediBackend>(options);
}

}  // namespace vsds::runtime
