#include "analysis/flutter_json.h"

namespace vsds::analysis {

Json FlutterResultToJson(const FlutterResult& r) {
  Json j;
  j["flutter_speed_mps"] = r.found ? Json(r.flutter_speed_mps) : Json(nullptr);
  j["flutter_frequency_hz"] = r.found ? Json(r.flutter_frequency_hz) : Json(nullptr);
  j["divergence_speed_mps"] = OptionalNumberToJson(r.divergence_speed_mps);
  j["speed_range_mps"] = {r.speed_min_mps, r.speed_max_mps};
  j["method"] = "eigenvalue sweep of the linearized 4x4 system with bisection refinement";
  return j;
}

FlutterResult FlutterResultFromJson(const JsonReader& r) {
  FlutterResult f;
  const std::optional<double> speed = r.GetOptionalDouble("flutter_speed_mps");
  const std::optional<double> frequency = r.GetOptionalDouble("flutter_frequency_hz");
  if (speed.has_value() != frequency.has_value()) {
    r.Fail("flutter_frequency_hz", "must be null exactly when flutter_speed_mps is");
  }
  f.found = speed.has_value();
  f.flutter_speed_mps = speed.value_or(0.0);
  f.flutter_frequency_hz = frequency.value_or(0.0);
  f.divergence_speed_mps = r.GetOptionalDouble("divergence_speed_mps");
  const Eigen::VectorXd range = r.GetVector("speed_range_mps");
  if (range.size() != 2) r.Fail("speed_range_mps", "expected [min, max]");
  f.speed_min_mps = range(0);
  f.speed_max_mps = range(1);
  return f;
}

}  // namespace vsds::analysis
