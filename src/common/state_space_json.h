#pragma once
// vsds.model/1, the JSON form of common/state_space.h's StateSpaceModel (see
// ../shared/spec/interfaces.md), and the model file's free-form blocks. Apart from the type header
// so that code that only computes with models (the real-time observer and rig, the linear-system
// helpers) includes no JSON library.
// JSON key "input_delay_s" (absent = 0, written only when nonzero so that delay-free files and
// their hashes are unchanged); a discrete model's delay must be a whole number of samples.
#include <string>

#include "common/json_io.h"
#include "common/state_space.h"

namespace vsds {

// The "fit" (fit percentages) and "identification" (diagnostics) blocks of a model file, carried
// through unchanged; written as empty objects when a model has none.
struct ModelNotes {
  Json fit = Json::object();
  Json identification = Json::object();
};

const Json& ModelFit(const StateSpaceModel& model);             // {} when the model has none
const Json& ModelIdentification(const StateSpaceModel& model);  // {} when the model has none
void SetModelNotes(StateSpaceModel* model, Json fit, Json identification);

// ModelFromJson validates and throws InputError naming the file and key.
Json ModelToJson(const StateSpaceModel& model);
StateSpaceModel ModelFromJson(const JsonReader& reader);
StateSpaceModel LoadModel(const std::string& path);
void SaveModel(const std::string& path, const StateSpaceModel& model);  // atomic

}  // namespace vsds
