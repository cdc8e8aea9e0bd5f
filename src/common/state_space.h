#pragma once
// The state-space model type shared by identification, synthesis and simulation, and its JSON form
// vsds.model/1 (see ../shared/spec/interfaces.md):
//   continuous:  x' = A x + B u,          y = C x + D u
//   discrete:    x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k],  sample time sample_time_s
// with an optional pure input delay τ = input_delay_s (u(t − τ), u[k − τ/Ts]) in front of B and D.
// JSON key "input_delay_s" (absent = 0, written only when nonzero so that delay-free files and
// their hashes are unchanged); a discrete model's delay must be a whole number of samples.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "common/json_io.h"

namespace vsds {

enum class TimeDomain { kContinuous, kDiscrete };

const char* TimeDomainName(TimeDomain d);  // "continuous" / "discrete"

struct SignalInfo {
  std::string name;  // column / signal name in the log
  std::string unit;  // physical unit, e.g. "V", "N", "N*m"
};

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
  // Free-form blocks carried through unchanged: fit percentages and identification diagnostics.
  Json fit = Json::object();
  Json identification = Json::object();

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

// vsds.model/1. ModelFromJson validates and throws InputError naming the file and key.
Json ModelToJson(const StateSpaceModel& model);
StateSpaceModel ModelFromJson(const JsonReader& reader);
StateSpaceModel LoadModel(const std::string& path);
void SaveModel(const std::string& path, const StateSpaceModel& model);  // atomic

// SHA-256 of the model's canonical JSON (what synthesize records as the source model's hash).
std::string ModelHash(const StateSpaceModel& model);

}  // namespace vsds
