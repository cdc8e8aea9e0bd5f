#include "common/state_space_json.h"

#include "common/error.h"
#include "common/hash.h"

namespace vsds {

namespace {
const Json& EmptyObject() {
  static const Json kEmpty = Json::object();
  return kEmpty;
}
}  // namespace

const Json& ModelFit(const StateSpaceModel& m) { return m.notes ? m.notes->fit : EmptyObject(); }

const Json& ModelIdentification(const StateSpaceModel& m) {
  return m.notes ? m.notes->identification : EmptyObject();
}

void SetModelNotes(StateSpaceModel* m, Json fit, Json identification) {
  m->notes =
      std::make_shared<const ModelNotes>(ModelNotes{std::move(fit), std::move(identification)});
}

Json ModelToJson(const StateSpaceModel& m) {
  const std::string problem = m.Validate();
  VSDS_CHECK(problem.empty(), "ModelToJson on an invalid model: " + problem);
  Json j;
  j["format"] = "vsds.model/1";
  j["name"] = m.name;
  j["time_domain"] = TimeDomainName(m.time_domain);
  if (m.time_domain == TimeDomain::kDiscrete) j["sample_time_s"] = m.sample_time_s;
  auto channels = [](const SignalInfo& one, const std::vector<SignalInfo>& all) {
    if (all.size() <= 1) return Json{{"name", one.name}, {"unit", one.unit}};
    Json a = Json::array();
    for (const auto& c : all) a.push_back({{"name", c.name}, {"unit", c.unit}});
    return a;
  };
  j["input"] = channels(m.input, m.inputs);
  j["output"] = channels(m.output, m.outputs);
  j["A"] = MatrixToJson(m.A);
  j["B"] = MatrixToJson(m.B);
  j["C"] = MatrixToJson(m.C);
  j["D"] = MatrixToJson(m.D);
  if (m.input_delay_s != 0.0) j["input_delay_s"] = m.input_delay_s;
  j["fit"] = ModelFit(m);
  j["identification"] = ModelIdentification(m);
  return j;
}

StateSpaceModel ModelFromJson(const JsonReader& r) {
  r.RequireFormat("vsds.model", {1});
  StateSpaceModel m;
  m.name = r.GetString("name", "model");
  const std::string domain = r.GetString("time_domain");
  if (domain == "continuous") {
    m.time_domain = TimeDomain::kContinuous;
  } else if (domain == "discrete") {
    m.time_domain = TimeDomain::kDiscrete;
    m.sample_time_s = r.GetPositiveDouble("sample_time_s");
  } else {
    r.Fail("time_domain", "expected \"continuous\" or \"discrete\", got \"" + domain + "\"");
  }
  // One object (SISO) or an array of objects, one per channel (MIMO).
  auto read_channels = [&](const char* key, const char* default_name, SignalInfo* one,
                           std::vector<SignalInfo>* all) {
    if (!r.Has(key)) return;
    const Json& node = r.Raw()[key];
    if (node.is_array()) {
      for (size_t i = 0; i < node.size(); ++i) {
        const std::string path = std::string(key) + "[" + std::to_string(i) + "]";
        if (!node[i].is_object()) r.Fail(path, "expected an object {\"name\", \"unit\"}");
        const JsonReader c(node[i], r.source(), path);
        all->push_back({c.GetString("name", default_name), c.GetString("unit", "")});
      }
      if (all->empty()) r.Fail(key, "expected at least one channel");
      *one = all->front();
    } else {
      const JsonReader c = r.Child(key);
      *one = {c.GetString("name", default_name), c.GetString("unit", "")};
    }
  };
  read_channels("input", "u", &m.input, &m.inputs);
  read_channels("output", "y", &m.output, &m.outputs);
  m.A = r.GetMatrix("A");
  m.B = r.GetMatrix("B");
  m.C = r.GetMatrix("C");
  if (r.Has("D")) {
    m.D = r.GetMatrix("D");
  } else {
    m.D = Eigen::MatrixXd::Zero(m.C.rows(), m.B.cols());
  }
  if (r.Has("input_delay_s")) {
    m.input_delay_s = r.GetDouble("input_delay_s");
    if (!(m.input_delay_s >= 0.0)) r.Fail("input_delay_s", "expected a delay in seconds >= 0");
    if (m.time_domain == TimeDomain::kDiscrete &&
        !IsWholeNumberOfSamples(m.input_delay_s, m.sample_time_s)) {
      r.Fail("input_delay_s", "a discrete model's delay must be a whole number of samples of " +
                                  std::to_string(m.sample_time_s) + " s");
    }
  }
  if (r.Has("fit") || r.Has("identification")) {
    SetModelNotes(&m, r.Has("fit") ? r.Child("fit").Raw() : Json::object(),
                  r.Has("identification") ? r.Child("identification").Raw() : Json::object());
  }
  const std::string problem = m.Validate();
  if (!problem.empty()) throw InputError(r.Where() + ": inconsistent model: " + problem);
  return m;
}

StateSpaceModel LoadModel(const std::string& path) {
  Json storage;
  return ModelFromJson(JsonReader::FromFile(path, &storage));
}

void SaveModel(const std::string& path, const StateSpaceModel& model) {
  WriteJsonFileAtomically(path, ModelToJson(model));
}

std::string ModelHash(const StateSpaceModel& model) {
  Json j = ModelToJson(model);
  // The notes are diagnostics (fit percentages, the identification's starts and its wall-clock
  // timings), not the model: with them, identifying the same record twice gave two hashes.
  j.erase("fit");
  j.erase("identification");
  return Sha256Hex(j.dump());
}

}  // namespace vsds
