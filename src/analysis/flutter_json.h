#pragma once
// The JSON of a flutter boundary (interfaces.md: `vsds flutter --json`, and the demo's
// results.json "scenarios[i].flutter"): its one writer and its one reader, the same key names.
// Kept out of flutter.h so that the boundary's users need not include the JSON header.
#include <string>

#include "analysis/flutter.h"
#include "common/json_io.h"

namespace vsds::analysis {

// {"flutter_speed_mps", "flutter_frequency_hz": numbers or null (not found),
//  "divergence_speed_mps": a number or null, "speed_range_mps": [min, max], "method": text}.
Json FlutterResultToJson(const FlutterResult& result);
// The boundary's numbers; the V-g sweep and the evaluation count are not in the JSON (empty, 0).
// InputError naming the key path for a missing key, a speed without its frequency or the reverse.
FlutterResult FlutterResultFromJson(const JsonReader& r);

}  // namespace vsds::analysis
