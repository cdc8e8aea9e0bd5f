#pragma once
// The rig hardware interface of the runtime, shaped like ros2_control's hardware interface: a
// backend is configured and started outside the loop (may allocate, block, throw), then the loop
// calls Read() and Write() once per period (real-time safe: no allocation, no exception, no
// printing, bounded time).
//
// Backends: "sim" (in-process simulated rig), "ideal" (airfoil on perfect springs),
// "udp://HOST:PORT" (the vsds rig protocol, see udp_protocol.h and README.md), "comedi" (DAQ card,
// when built with libcomedi-dev). Tests wrap backends in fault injectors (tests/runtime).
#include <cstdint>
#include <string>

namespace vsds::runtime {

// One period's sensor reading, in the rig's raw units plus what the backend knows of the truth.
struct SensorFrame {
  uint64_t sequence = 0;  // rig measurement sequence number; advances by 1 per new sample
  double time_s = 0;      // rig time stamp of the sample
  int64_t encoder_counts[2] = {0, 0};  // [plunge, pitch] motor encoder counts
  double force_n = 0;                  // plunge transducer; perfect VSDS => c_h h' + k_h(h) h
  double torque_nm = 0;                // pitch transducer; perfect VSDS => c_a a' + k_a(a) a
  bool has_truth = false;  // simulated rigs know the noiseless state (for tracking metrics)
  // Newer samples the backend received since the previous Read() and replaced by this one (a burst
  // of queued answers drained at once): part of the sequence jump that was not lost.
  uint32_t superseded = 0;
  double truth_h_m = 0, truth_alpha_rad = 0, truth_h_dot_m_s = 0, truth_alpha_dot_rad_s = 0;
  double truth_force_n = 0, truth_torque_nm = 0;
};

// Outcome of one Read().
enum class ReadStatus : uint8_t {
  kNewSample = 0,  // a sample newer than the previous one was stored in the frame
  kNoNewSample,    // nothing new arrived this period; the frame is left unchanged
  kIoError,        // the device failed (the loop faults with kBackendIo)
};

// Outcome of one Write().
enum class WriteStatus : uint8_t { kOk = 0, kIoError };

// Drive voltages for one period, [plunge, pitch] in V.
struct DriveCommand {
  double u_v[2] = {0, 0};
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
};

}  // namespace vsds::runtime
