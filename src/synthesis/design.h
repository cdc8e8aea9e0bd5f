#pragma once
// The design file vsds.design/1 (interfaces.md) and the whole-config synthesis behind
// `vsds synthesize`: per DOF the UIE-LQG gains (uie_lqg.h), then one vsds.controller/1 config.
#include <optional>
#include <string>
#include <vector>

#include "common/state_space.h"
#include "config/controller_config.h"
#include "config/discretization.h"
#include "synthesis/friction.h"
#include "synthesis/rejection.h"
#include "synthesis/restrain.h"
#include "synthesis/synthesis_report.h"
#include "synthesis/uie_lqg.h"

namespace vsds::synthesis {

struct DesignDof {
  std::string name;        // "plunge" | "pitch"
  std::string model_path;  // as resolved (relative paths are relative to the design file)
  StateSpaceModel model;
  DofWeights weights;
  Limits limits;                  // common/limits.h; DefaultLimits(name) for omitted keys
  std::optional<VirtualLaw> law;  // "virtual" (optional: the scenario may supply it)
  // The DOF's own "disturbance_rejection" (rejection.h); replaces the design-level one.
  RejectionDesign rejection;
  LiveBounds live_bounds;  // "live_bounds"; DefaultLiveBounds(limits) when omitted
};

struct Design {
  std::string path;
  double rate_hz = 0.0;
  // "discretization" key; default DARE on the ZOH plant.
  config::Discretization method = config::Discretization::kDare;
  // "model_delay_includes_computation_delay": the models' input_delay_s were identified from logs
  // recorded by this loop (like `vsds chirp` logs: u[k] is logged at the instant it is commanded
  // and acts one period later), so the identified delay already contains the one-sample
  // computation delay that the DARE design adds; synthesize then removes one period from it
  // instead of counting it twice. Default false: a model's delay is the plant's own.
  bool model_delay_includes_computation_delay = false;
  std::vector<DesignDof> dofs;
  MesoGains meso;
  std::string meso_source = "design";  // "design" or the MESO file's path
  double meso_file_rate_hz = 0.0;      // rate the MESO file was tuned at (0: literal p's)
  // "encoder_interpolation": "none" (default) or "cell", what the MESO is fed from the encoder
  // counts (runtime/encoder_cell.h), copied into the controller config.
  EncoderInterpolation encoder_interpolation = EncoderInterpolation::kNone;
  // "velocity_gain_correction_hz": cutoff of the runtime's correction of the MESO's in-band
  // velocity gain (common/velocity_gain_correction.h), copied into the controller config; 0: off.
  double velocity_gain_correction_hz = 0.0;
  Json meso_metrics = Json::object();
  // "restrain" (restrain.h); absent: the source airfoil, checked for no wind only (a run with
  // wind is then refused until the design names its campaign's airspeed_max_mps).
  RestrainDesign restrain;
  // "disturbance_rejection" (rejection.h) for every DOF without its own; absent: the weights as
  // given, no band requirement.
  RejectionDesign rejection;
  // "friction_compensation": {"file": FRICTION.json} (friction.h; path relative to the design
  // file): the dry-friction feedforward of every DOF the estimate covers. Absent: none.
  std::optional<FrictionEstimate> friction;
  Json raw;
};

// Throws InputError naming the file and key (models and MESO files too).
Design LoadDesign(const std::string& path);

// Changes the loop rate after loading; InputError when the design's MESO file was tuned at a
// different rate (its p's are rate-specific).
void OverrideRate(Design* design, double rate_hz);

// The model a DOF is designed on. With model_delay_includes_computation_delay the model was
// identified from a log of this loop: one period of its delay is the computation delay the design
// adds itself. Up to half a period shorter than that rounds to no extra delay (the estimate of a
// pure one-sample delay scatters around it); shorter still means the model was not identified
// that way (InputError).
StateSpaceModel DesignPlant(const Design& design, const DesignDof& dof, double rate_hz);

// `options.rate_hz` and `options.method` are taken from the design.
SynthesisResult Synthesize(const Design& design, SynthesisOptions options = {});

}  // namespace vsds::synthesis
