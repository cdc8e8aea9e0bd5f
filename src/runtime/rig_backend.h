#pragma once
// The rig hardware interface of the runtime, shaped like ros2_control's hardware interface: a
// backend is configured and started outside the loop (may allocate, block, throw), then the loop
// calls Read() and Write() once per period (real-time safe: no allocation, no exception, no
// printing, bounded time).
//
// Backends are registered by name in a BackendRegistry (backend_registry.h); the runtime knows
// nothing else of them. Tests wrap backends in fault injectors (tests/runtime).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/encoder_quantization.h"
#include "common/sensor_frame.h"

namespace vsds::runtime {

// One period's sensor reading (common/sensor_frame.h: the same type the simulated rig produces).
using vsds::SensorFrame;

// Outcome of one Read().
enum class ReadStatus : uint8_t {
  kNewSample = 0,  // a sample newer than the previous one was stored in the frame
  kNoNewSample,    // nothing new arrived this period; the frame is left unchanged
  kIoError,        // the device failed (the loop faults with kBackendIo)
};

// Outcome of one Write().
enum class WriteStatus : uint8_t { kOk = 0, kIoError };

// Contact with the rig's hard end stops over a run, as a backend knows it (the simulated rig's
// contact model, sim/end_stops.h; on hardware, limit switches its backend reads).
struct EndStopReport {
  uint64_t impacts[2] = {0, 0};       // [plunge, pitch]: entries into contact
  double peak_force[2] = {0.0, 0.0};  // largest contact force: N (plunge), N·m (pitch)
};

// Drive voltages for one period, [plunge, pitch] in V, and the rig's safety outputs (digital
// outputs on hardware, events on a simulated rig): the mechanical brake and the tunnel interlock.
struct DriveCommand {
  double u_v[2] = {0, 0};
  bool brake = false;        // engage the airfoil's mechanical brake (the loop cannot act)
  bool tunnel_stop = false;  // ask the tunnel to take the wind off (every stop and fault)
};

class RigBackend {
 public:
  virtual ~RigBackend() = default;

  // NOT real-time safe. A one-line description for logs ("sim", "udp://127.0.0.1:5555").
  virtual std::string Describe() const = 0;
  // NOT real-time safe. Opens the device / connects and waits for the first sample. Returns false
  // with a reason when the rig cannot be reached; may block up to the backend's start timeout.
  virtual bool Start(std::string* error) = 0;
  // Real-time safe. Stores the newest sample in *frame (see ReadStatus). Never blocks longer than
  // the backend's configured read timeout (zero in real-time mode).
  virtual ReadStatus Read(SensorFrame* frame) noexcept = 0;
  // Real-time safe. Applies the voltages for the coming period. A lock-step simulated rig advances
  // one period here.
  virtual WriteStatus Write(const DriveCommand& command) noexcept = 0;
  // NOT real-time safe. Writes zero volts and releases the device. Idempotent.
  virtual void Stop() noexcept = 0;

  // Scale factors of the encoder counts (constant after Start()).
  virtual double plunge_m_per_count() const noexcept = 0;
  virtual double pitch_rad_per_count() const noexcept = 0;
  // How DOF dof's (0 plunge, 1 pitch) encoder quantizes: the cell of positions a count stands for
  // (common/encoder_quantization.h; the loop's sub-count estimate needs it). Default floor: what a
  // quadrature counter reports (the edges passed), the Comedi and UDP backends' case; a backend
  // whose counts are rounded says so.
  virtual EncoderQuantization encoder_quantization(int dof) const noexcept {
    (void)dof;
    return EncoderQuantization::kFloor;
  }

  // NOT real-time safe (allocates). The backend's own counters for the run summary, under the key
  // `diagnostics_key()` ("" = none): e.g. the UDP link's datagram counters.
  virtual std::string diagnostics_key() const { return ""; }
  virtual std::vector<std::pair<std::string, uint64_t>> Diagnostics() const { return {}; }
  // NOT real-time safe. Set-up warnings the operator should see (e.g. a key file others can read).
  virtual std::vector<std::string> Warnings() const { return {}; }
  // NOT real-time safe. End-stop contacts so far; none when the backend cannot know them.
  virtual std::optional<EndStopReport> end_stops() const { return std::nullopt; }
};

}  // namespace vsds::runtime
