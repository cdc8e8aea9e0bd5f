#include "observer/meso_file.h"

#include "common/concepts_json.h"
#include "common/error.h"

namespace vsds::observer {

MesoFile ReadMesoFile(const std::string& path) {
  Json storage;
  const JsonReader r = JsonReader::FromFile(path, &storage);
  r.RequireFormat("vsds.meso", {1});
  MesoFile f;
  f.params = ReadMesoGains(r);
  f.rate_hz = r.GetPositiveDouble("rate_hz");
  if (r.Has("metrics")) f.metrics = r.Child("metrics").Raw();
  return f;
}

MesoParams LoadMesoFile(const std::string& path) { return ReadMesoFile(path).params; }

Json MesoFileToJson(const MesoFile& f) {
  Json j;
  j["format"] = "vsds.meso/1";
  WriteMesoGains(f.params, &j);
  j["rate_hz"] = f.rate_hz;
  j["metrics"] = f.metrics.is_null() ? Json::object() : f.metrics;
  return j;
}

Json DiscreteMesoToJson(const MesoParams& params, double rate_hz) {
  const DiscreteMeso meso(params, rate_hz);  // validates
  Json j;
  j["method"] =
      "exact discretization (expm) with first-order hold of the measurement; normalization n held "
      "at its midpoint value, tabulated on n in [0, 1]";
  j["rate_hz"] = rate_hz;
  j["sample_time_s"] = 1.0 / rate_hz;
  j["Phi"] = MatrixToJson(ExactTransition(params, 1.0, rate_hz));
  j["gamma"] = MatrixToJson(ExactSlopeInput(params, 1.0, rate_hz));
  j["table_intervals"] = kTransitionTableIntervals;
  const Eigen::Vector3cd z = DiscreteLinearizedPoles(params, rate_hz);
  Json poles = Json::array();
  for (int i = 0; i < 3; ++i) poles.push_back({z[i].real(), z[i].imag()});
  j["discrete_poles"] = poles;
  j["spectral_radius"] = z.cwiseAbs().maxCoeff();
  return j;
}

void SaveMesoFile(const std::string& path, const MesoFile& f) {
  std::string why;
  if (!f.params.IsValid(&why)) throw InputError(path + ": " + why);
  if (!(f.rate_hz > 0.0)) throw InputError(path + ": rate_hz must be > 0");
  WriteJsonFileAtomically(path, MesoFileToJson(f));
}

}  // namespace vsds::observer
