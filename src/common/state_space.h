#pragma once
// The state-space model type shared by identification, synthesis, simulation and the real-time
// code (its JSON form vsds.model/1, see ../shared/spec/interfaces.md, is common/state_space_json.h,
// so this header pulls in no JSON library):
//   continuous:  x' = A x + B u,          y = C x + D u
//   discrete:    x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k],  sample time sample_time_s
// with an optional pure input delay τ = input_delay_s (u(t − τ), u[k − τ/Ts]) in front of B and D.
// A discrete model's delay must be a whole number of samples.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

namespace vsds {

enum class TimeDomain { kContinuous, kDiscrete };

const char* TimeDomainName(TimeDomain d);  // "continuous" / "discrete"

struct SignalInfo {
  std::string name;  // column / signal name in the log
  std::string unit;  // physical unit, e.g. "V", "N", "N*m"
};

// The model file's free-form "fit" and "identification" blocks (common/state_space_json.h).
struct ModelNotes;

struct StateSpaceModel {
  std::string name = "model";
  TimeDomain time_domain = TimeDomain::kContinuous;
  // Sample time of a discrete model in seconds; 0 for continuous models.
  double sample_time_s = 0.0;
  Eigen::MatrixXd A, B, C, D;
  // Pure input delay in seconds (dead time between the input and its action on the state and the
  // feedthrough), >= 0. common/linear_systems.h discretizes it exactly (DiscretizeZohDelayed,
  // DelayAugmentedDiscrete).
  double input_delay_s = 0.0;
  SignalInfo input{"u", "V"};
  SignalInfo output{"y", ""};
  // MIMO models: every channel (written as JSON arrays under "input"/"output"; `input`/`output`
  // then hold the first channel). Empty for SISO models, whose file keeps the single objects.
  std::vector<SignalInfo> inputs, outputs;
  // Free-form blocks carried through unchanged: fit percentages and identification diagnostics
  // (read and set with ModelFit / ModelIdentification / SetModelNotes, common/state_space_json.h).
  // Immutable and shared, so a copy of the model copies a pointer; null: both blocks empty.
  std::shared_ptr<const ModelNotes> notes;

  int num_states() const { return static_cast<int>(A.rows()); }
  int num_inputs() const { return static_cast<int>(B.cols()); }
  int num_outputs() const { return static_cast<int>(C.rows()); }

  // Empty string when consistent; otherwise what is wrong (shapes, finiteness, sample time).
  std::string Validate() const;
};

// Relative tolerance of "a whole number of samples" for discrete delays: 1e-9 covers the rounding
// of a delay written as d·Ts in decimal, far below any physical sub-sample delay.
constexpr double kWholeSampleTolerance = 1e-9;
bool IsWholeNumberOfSamples(double delay_s, double sample_time_s);

// SHA-256 of the model's canonical JSON, vsds.model/1, without its free-form notes (what
// synthesize records as the source model's hash; defined with the JSON form in
// state_space_json.cc): the dynamics, channels, delay and time domain, so identifying the same
// record twice gives the same hash, and so the same controller content hash.
std::string ModelHash(const StateSpaceModel& model);

}  // namespace vsds
