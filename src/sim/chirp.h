#pragma once
// The chirp identification experiment: airfoil restrained, one drive excited with a sine sweep,
// drive voltage u and transducer reading y logged at the loop rate. The log is the CSV that
// `vsds identify` reads (interfaces.md): `# key: value` metadata, then `t,u,y`.
#include <map>
#include <string>
#include <vector>

#include "common/state_space.h"
#include "sim/rig.h"

namespace vsds::sim {

enum class Dof { kPlunge, kPitch };
const char* DofName(Dof d);  // "plunge" / "pitch"
// "plunge" | "pitch"; anything else → InputError naming `what`.
Dof ParseDof(const std::string& name, const std::string& what);

enum class Sweep { kLog, kLinear };

struct ChirpOptions {
  Dof dof = Dof::kPlunge;
  // Peak drive voltage; 0 means the rig file's chirp_amplitude_v for the DOF (chosen so the
  // force stays within the range the VSDS later works in).
  double amplitude_v = 0.0;
  // Default sweep covers the drive band: both drive models resonate at 50-70 Hz.
  double f0_hz = 1.0;
  double f1_hz = 100.0;
  // Logarithmic spends equal time per decade, so the slow end is not starved of cycles.
  Sweep sweep = Sweep::kLog;
  double duration_s = 20.0;  // long enough for ~20 cycles in the lowest octave at 1 Hz
  double rate_hz = 10000.0;  // the loop rate: the rig's one-sample delay is then 0.1 ms
  uint64_t seed = 1;         // noise seed (deterministic)

  bool IsValid(std::string* error) const;
};

struct ChirpLog {
  std::vector<double> t, u, y;                  // s, V (commanded), N or N·m (transducer)
  std::vector<double> y_true;                   // noiseless internal force (diagnostic column)
  std::map<std::string, std::string> metadata;  // written as `# key: value`
};

struct ChirpSummary {
  bool ran = false;
  size_t samples = 0;
  double u_rms_v = 0.0, y_rms = 0.0;
  double saturated_fraction = 0.0;  // fraction of samples at the voltage limit
  // Fit percent of the rig's true drive model (ZOH at the log rate, with the rig's I/O delay,
  // zero initial state) against the logged y: the ceiling an identified order-2 model can reach
  // on this log; an independent check of the calibration that needs no identifier.
  double true_model_fit_percent = 0.0;
  std::string BriefReport() const;
};

// Runs the experiment on a simulated rig. Throws InputError when options are invalid.
ChirpLog RunChirp(const RigParameters& rig, const ChirpOptions& options, ChirpSummary* summary);

// 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖).
// vsds::FitPercent (common/linear_systems.h) on std::vector data.
double FitPercent(const std::vector<double>& y, const std::vector<double>& y_hat);

// Simulates a continuous SISO model under ZOH at rate_hz from zero state with `delay` samples of
// input delay (the rig's I/O delay) plus the model's own input_delay_s (exact delayed ZOH).
std::vector<double> SimulateModelOnInput(const StateSpaceModel& model, const std::vector<double>& u,
                                         double rate_hz, int delay);

// Writes the log atomically (t,u,y,y_true; 10 significant digits).
void WriteChirpLog(const std::string& path, const ChirpLog& log);

// A restrained airfoil needs no scenario, but the rig is built from one: the source airfoil at
// zero airspeed, q ≡ 0.
Scenario RestrainedScenario();

}  // namespace vsds::sim
