#pragma once
// The state-space model type shared by identification, synthesis and simulation, and its JSON form
// vsds.model/1 (see ../shared/spec/interfaces.md):
//   continuous:  x' = A x + B u,          y = C x + D u
//   discrete:    x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k],  sample time sample_time_s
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

// vsds.model/1. ModelFromJson validates and throws InputError naming the file and key.
Json ModelToJson(const StateSpaceModel& model);
StateSpaceModel ModelFromJson(const JsonReader& reader);
StateSpaceModel LoadModel(const std::string& path);
void SaveModel(const std::string& path, const StateSpaceModel& model);  // atomic

// SHA-256 of the model's canonical JSON (what synthesize records as the source model's hash).
std::string ModelHash(const StateSpaceModel& model);

}  // namespace vsds
