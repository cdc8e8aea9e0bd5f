#include "matfile/export.h"

#include <string>

#include "common/error.h"
#include "common/json_io.h"
#include "common/state_space.h"
#include "common/text.h"
#include "config/controller_config.h"

namespace vsds::matfile {

ExportResult ExportToMat(const std::string& in_path, const std::string& out_path,
                         MatVersion version) {
  Json doc = ReadJsonFile(in_path);
  const std::string format = doc.is_object() && doc.contains("format") && doc["format"].is_string()
                                 ? doc["format"].get<std::string>()
                                 : std::string();
  ExportResult r;
  r.format = format;
  if (format.rfind("vsds.model/", 0) == 0) {
    const StateSpaceModel m = LoadModel(in_path);
    doc["Ts"] = m.time_domain == TimeDomain::kDiscrete ? m.sample_time_s : 0.0;
    r.kind = "model";
  } else if (format.rfind("vsds.controller/", 0) == 0) {
    (void)config::LoadControllerConfig(in_path);
    r.kind = "controller";
  } else {
    throw InputError(
        in_path + ": key 'format': expected vsds.model/1 or vsds.controller/1, got " +
        (format.empty() ? std::string("none") : "'" + EscapeText(format, false) + "'"));
  }
  r.variable = r.kind;
  WriteJsonMat(out_path, version, r.variable, doc);
  return r;
}

}  // namespace vsds::matfile
