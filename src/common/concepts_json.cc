#include "common/concepts_json.h"

#include "common/error.h"

namespace vsds {

VirtualLaw ReadVirtualLaw(const JsonReader& r) {
  // Safety-relevant: a misspelt key must not silently leave a term at zero.
  r.RequireKnownKeys({"stiffness_poly", "damping"});
  const Eigen::VectorXd k = r.GetVector("stiffness_poly");
  if (k.size() == 0) {
    r.Fail("stiffness_poly", "expected at least one coefficient [k0, k1, ...], got an empty array");
  }
  if (k.size() > VirtualLaw::kMaxTerms) {
    r.Fail("stiffness_poly", "expected at most " + std::to_string(VirtualLaw::kMaxTerms) +
                                 " coefficients, got " + std::to_string(k.size()));
  }
  const double damping = r.GetDouble("damping");
  if (damping < 0.0) r.Fail("damping", "expected a damping >= 0");
  return VirtualLaw::FromCoefficients(std::vector<double>(k.data(), k.data() + k.size()), damping,
                                      r.Where());
}

Json VirtualLawToJson(const VirtualLaw& law) {
  return Json{{"stiffness_poly", law.Coefficients()}, {"damping", law.damping}};
}

Limits ReadLimits(const JsonReader& r, const Limits* defaults) {
  // Safety-relevant: a misspelt limit must be refused, never fall back to its default.
  r.RequireKnownKeys(
      {"voltage_max_v", "slew_v_per_s", "position_min", "position_max", "force_max"});
  auto positive = [&](const char* key, double fallback) {
    return defaults != nullptr && !r.Has(key) ? fallback : r.GetPositiveDouble(key);
  };
  auto number = [&](const char* key, double fallback) {
    return defaults != nullptr ? r.GetDouble(key, fallback) : r.GetDouble(key);
  };
  const Limits d = defaults != nullptr ? *defaults : Limits{};
  Limits l;
  l.voltage_max_v = positive("voltage_max_v", d.voltage_max_v);
  l.slew_v_per_s = positive("slew_v_per_s", d.slew_v_per_s);
  l.position_min = number("position_min", d.position_min);
  l.position_max = number("position_max", d.position_max);
  if (!(l.position_min < l.position_max)) {
    r.Fail("position_max", "expected position_max > position_min");
  }
  l.force_max = positive("force_max", d.force_max);
  return l;
}

Json LimitsToJson(const Limits& l) {
  return Json{{"voltage_max_v", l.voltage_max_v},
              {"slew_v_per_s", l.slew_v_per_s},
              {"position_min", l.position_min},
              {"position_max", l.position_max},
              {"force_max", l.force_max}};
}

MesoGains ReadMesoGains(const JsonReader& r) {
  MesoGains g;
  g.p1 = r.GetPositiveDouble("p1");
  g.p2 = r.GetPositiveDouble("p2");
  g.p3 = r.GetPositiveDouble("p3");
  if (!(g.p1 * g.p2 > g.p3)) {
    r.Fail("p3", "expected p1·p2 > p3 (a stable observer), got p1·p2 = " +
                     std::to_string(g.p1 * g.p2) + " and p3 = " + std::to_string(g.p3));
  }
  return g;
}

void WriteMesoGains(const MesoGains& g, Json* j) {
  (*j)["p1"] = g.p1;
  (*j)["p2"] = g.p2;
  (*j)["p3"] = g.p3;
}

}  // namespace vsds
