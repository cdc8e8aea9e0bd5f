#include "common/state_space.h"

#include <cmath>

#include "common/error.h"
#include "common/hash.h"

namespace vsds {

const char* TimeDomainName(TimeDomain d) {
  return d == TimeDomain::kContinuous ? "continuous" : "discrete";
}

bool IsWholeNumberOfSamples(double delay_s, double sample_time_s) {
  const double samples = delay_s / sample_time_s;
  return std::abs(samples - std::round(samples)) <= kWholeSampleTolerance * std::max(1.0, samples);
}

namespace {
std::string Shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}
}  // namespace

std::string StateSpaceModel::Validate() const {
  const Eigen::Index n = A.rows();
  if (n == 0 || A.cols() != n) return "A must be square and non-empty, got " + Shape(A);
  if (B.rows() != n || B.cols() == 0) {
    return "B must have " + std::to_string(n) + " rows (one per state), got " + Shape(B);
  }
  if (C.cols() != n || C.rows() == 0) {
    return "C must have " + std::to_string(n) + " columns (one per state), got " + Shape(C);
  }
  if (D.rows() != C.rows() || D.cols() != B.cols()) {
    return "D must be " + std::to_string(C.rows()) + "x" + std::to_string(B.cols()) +
           " (outputs x inputs), got " + Shape(D);
  }
  if (!inputs.empty() && static_cast<Eigen::Index>(inputs.size()) != B.cols()) {
    return "the input channel list has " + std::to_string(inputs.size()) + " entries for " +
           std::to_string(B.cols()) + " inputs";
  }
  if (!outputs.empty() && static_cast<Eigen::Index>(outputs.size()) != C.rows()) {
    return "the output channel list has " + std::to_string(outputs.size()) + " entries for " +
           std::to_string(C.rows()) + " outputs";
  }
  if (!A.allFinite() || !B.allFinite() || !C.allFinite() || !D.allFinite()) {
    return "matrices must be finite";
  }
  if (time_domain == TimeDomain::kDiscrete &&
      !(sample_time_s > 0.0 && std::isfinite(sample_time_s))) {
    return "a discrete model needs sample_time_s > 0";
  }
  if (!(input_delay_s >= 0.0 && std::isfinite(input_delay_s))) {
    return "input_delay_s must be a finite number >= 0";
  }
  if (time_domain == TimeDomain::kDiscrete && input_delay_s > 0.0 &&
      !IsWholeNumberOfSamples(input_delay_s, sample_time_s)) {
    return "input_delay_s of a discrete model must be a whole number of samples (sample_time_s " +
           std::to_string(sample_time_s) + " s)";
  }
  return "";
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
  j["fit"] = m.fit;
  j["identification"] = m.identification;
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
  if (r.Has("fit")) m.fit = r.Child("fit").Raw();
  if (r.Has("identification")) m.identification = r.Child("identification").Raw();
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

std::string ModelHash(const StateSpaceModel& model) { return Sha256Hex(ModelToJson(model).dump()); }

}  // namespace vsds
