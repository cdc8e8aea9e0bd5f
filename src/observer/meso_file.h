#pragma once
// vsds.meso/1: tuned MESO gains, the loop rate they were tuned for and the tuning metrics.
//   {"format": "vsds.meso/1", "p1": 412.3, "p2": 6.1e4, "p3": 2.9e6, "rate_hz": 10000,
//    "metrics": {...free-form numbers and objects...}}
// `synthesize` accepts {"meso": {"file": "MESO.json"}} in place of literal p's and calls
// LoadMesoFile.
#include <string>

#include "common/json_io.h"
#include "observer/meso.h"

namespace vsds::observer {

struct MesoFile {
  MesoParams params;
  double rate_hz = 10000;         // loop rate the gains were tuned and checked at
  Json metrics = Json::object();  // what the tuner measured (written as is)
};

// Reads and validates a vsds.meso/1 file: format, p1..p3 positive numbers with p1 p2 > p3 (stable
// observer), rate_hz > 0, metrics an object when present. InputError naming the file and key.
MesoFile ReadMesoFile(const std::string& path);
// The contract's shorthand: just the gains.
MesoParams LoadMesoFile(const std::string& path);
// Writes the file atomically. Throws InputError when the params are invalid.
void SaveMesoFile(const std::string& path, const MesoFile& file);
Json MesoFileToJson(const MesoFile& file);

// The discretized observer as the runtime executes it, for the controller config's
// "meso_discrete" block: {"method", "rate_hz", "sample_time_s", "Phi" (3×3, n = 1), "gamma" (3×1),
// "table_intervals", "discrete_poles" ([[re, im], ...]), "spectral_radius"}. Throws InputError for
// invalid params or rate.
Json DiscreteMesoToJson(const MesoParams& params, double rate_hz);

}  // namespace vsds::observer
