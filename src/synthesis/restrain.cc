#include "synthesis/restrain.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "analysis/flutter.h"
#include "common/concepts_json.h"
#include "common/error.h"
#include "common/linear_systems.h"
#include "common/read_file.h"
#include "sim/rig.h"
#include "sim/scenario.h"
#include "synthesis/vsds_loop.h"

namespace vsds::synthesis {

namespace {

constexpr const char* kDofNames[2] = {"plunge", "pitch"};

// The source airfoil (system.md section 2) when a design names none.
std::string DefaultAirfoilPath() { return DataFile("scenarios/case1.json"); }

// One candidate's verdict.
struct Verdict {
  bool ok = false;
  std::string why;  // the first condition it failed
  analysis::FlutterResult flutter;
  config::RestrainCheck::Realized realized;
};

// What check (3) needs besides the laws: the loop model with everything but the laws filled in.
struct RealizedContext {
  VsdsLoop loop;
  std::string rig_source;
};

// Check (3): the restrain laws through the linearized VSDS loop on the airspeed grid.
bool CheckRealized(const RestrainDesign& d, const RealizedContext& ctx, const VirtualLaw law[2],
                   Verdict* v) {
  VsdsLoop loop = ctx.loop;
  for (int i = 0; i < 2; ++i) loop.dof[i].law = law[i];
  const double top = d.margin * d.airspeed_max_mps;
  const int intervals = std::max(1, static_cast<int>(std::ceil(top / kRealizedGridStepMps)));
  config::RestrainCheck::Realized& r = v->realized;
  r.rig_source = ctx.rig_source;
  r.required_damping_ratio = d.min_damping_ratio;
  r.min_damping_ratio = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= intervals; ++k) {
    const double u = top * k / intervals;
    const VsdsLoopPoint p = AnalyzeVsdsLoop(loop, u);
    ++r.airspeeds_checked;
    r.spectral_radius_max = std::max(r.spectral_radius_max, p.spectral_radius);
    if (!(p.spectral_radius < 1.0)) {
      v->why = "the restrain laws as the VSDS realizes them are unstable at " + std::to_string(u) +
               " m/s (closed-loop pole at " + std::to_string(p.growth_frequency_hz) +
               " Hz growing at " + std::to_string(p.max_real_per_s) +
               " 1/s; the force loop cannot render that stiffness)";
      return false;
    }
    for (const VsdsMode& m : p.modes) {
      if (m.damping_ratio < r.min_damping_ratio) {
        r.min_damping_ratio = m.damping_ratio;
        r.min_damping_airspeed_mps = u;
      }
    }
  }
  if (r.min_damping_ratio < d.min_damping_ratio) {
    v->why = "the restrain laws as the VSDS realizes them leave an aeroelastic mode damped " +
             std::to_string(r.min_damping_ratio) + " at " +
             std::to_string(r.min_damping_airspeed_mps) + " m/s, below min_damping_ratio " +
             std::to_string(d.min_damping_ratio);
    return false;
  }
  return true;
}

// The slowest pole of the drive model, Hz: a force loop renders a spring faithfully only well
// below its drive's own dynamics.
double SlowestPoleHz(const StateSpaceModel& m) {
  const Eigen::VectorXcd poles = m.A.eigenvalues();
  double f = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < poles.size(); ++i) f = std::min(f, std::abs(poles[i]) / (2 * M_PI));
  return f;
}

Verdict Check(const RestrainDesign& d, const sim::Scenario& airfoil, const VirtualLaw law[2],
              const RestrainDof* dofs[2], const RealizedContext& ctx) {
  Verdict v;
  const double inertia[2] = {airfoil.airfoil.mass_kg, airfoil.airfoil.inertia_kg_m2};
  for (int i = 0; i < 2; ++i) {
    const double f_r = std::sqrt(std::max(0.0, law[i].LinearStiffness()) / inertia[i]) / (2 * M_PI);
    const double f_max = SlowestPoleHz(dofs[i]->model) / d.bandwidth_ratio;
    if (f_r > f_max) {
      v.why = std::string(kDofNames[i]) + ": restrain frequency " + std::to_string(f_r) +
              " Hz is above 1/" + std::to_string(d.bandwidth_ratio) +
              " of the drive's slowest pole (" + std::to_string(f_max) + " Hz)";
      return v;
    }
    const Limits& l = dofs[i]->limits;
    const double q_max = std::max(std::fabs(l.position_min), std::fabs(l.position_max));
    const double hold = std::fabs(law[i].Stiffness(q_max) * q_max);
    const double dc = std::fabs(DcGain(dofs[i]->model)(0, 0));
    if (hold > dc * l.voltage_max_v) {
      v.why = std::string(kDofNames[i]) + ": holding the envelope edge takes " +
              std::to_string(hold) + ", more than the drive's " + std::to_string(dc) + " x " +
              std::to_string(l.voltage_max_v) + " V";
      return v;
    }
    if (hold > l.force_max) {
      v.why = std::string(kDofNames[i]) + ": holding the envelope edge takes " +
              std::to_string(hold) + ", beyond force_max " + std::to_string(l.force_max);
      return v;
    }
  }
  sim::Scenario s = airfoil;
  s.plunge = law[0];
  s.pitch = law[1];
  analysis::FlutterOptions fo;
  fo.speed_max_mps = std::max(fo.speed_max_mps, 2 * d.margin * d.airspeed_max_mps);
  v.flutter = analysis::FindFlutterBoundary(s, fo);
  const double need = d.margin * d.airspeed_max_mps;
  if (v.flutter.found && v.flutter.flutter_speed_mps <= need) {
    v.why = "the restrained airfoil flutters at " + std::to_string(v.flutter.flutter_speed_mps) +
            " m/s, not above " + std::to_string(need) + " m/s";
    return v;
  }
  if (v.flutter.divergence_speed_mps && *v.flutter.divergence_speed_mps <= need) {
    v.why = "the restrained airfoil diverges at " +
            std::to_string(*v.flutter.divergence_speed_mps) + " m/s, not above " +
            std::to_string(need) + " m/s";
    return v;
  }
  v.ok = CheckRealized(d, ctx, law, &v);
  return v;
}

VirtualLaw LawFor(double inertia, double frequency_hz, double zeta, const std::string& what) {
  const double w = 2 * M_PI * frequency_hz;
  return VirtualLaw::FromCoefficients({inertia * w * w}, 2 * zeta * inertia * w, what);
}

}  // namespace

RestrainDesign ReadRestrainDesign(const JsonReader& r, const std::string& design_path) {
  r.RequireKnownKeys({"airfoil", "airspeed_max_mps", "margin", "wind_off_mps", "damping_ratio",
                      "frequencies_hz", "bandwidth_ratio", "plunge", "pitch", "rig",
                      "min_damping_ratio"});
  RestrainDesign d;
  d.airfoil_path = r.Has("airfoil") ? ResolveRelativeTo(design_path, r.GetString("airfoil"))
                                    : DefaultAirfoilPath();
  d.airspeed_max_mps = r.GetDouble("airspeed_max_mps");
  if (!(d.airspeed_max_mps >= 0) || !std::isfinite(d.airspeed_max_mps))
    r.Fail("airspeed_max_mps", "expected the campaign's highest airspeed, >= 0 m/s");
  d.margin = r.GetDouble("margin", d.margin);
  if (!(d.margin >= 1) || d.margin > 10) r.Fail("margin", "expected a margin in [1, 10]");
  d.wind_off_mps = r.GetDouble("wind_off_mps", d.wind_off_mps);
  if (!(d.wind_off_mps >= 0) || !(d.wind_off_mps < 5))
    r.Fail("wind_off_mps", "expected an airspeed in [0, 5) m/s");
  d.bandwidth_ratio = r.GetDouble("bandwidth_ratio", d.bandwidth_ratio);
  if (!(d.bandwidth_ratio >= 2) || d.bandwidth_ratio > 100)
    r.Fail("bandwidth_ratio", "expected a ratio in [2, 100]");
  if (r.Has("damping_ratio")) {
    if (r.Raw().at("damping_ratio").is_array()) {
      const Eigen::VectorXd z = r.GetVector("damping_ratio");
      if (z.size() == 0) r.Fail("damping_ratio", "expected at least one damping ratio");
      d.damping_ratios.assign(z.data(), z.data() + z.size());
    } else {
      d.damping_ratios = {r.GetDouble("damping_ratio")};
    }
  }
  for (double z : d.damping_ratios) {
    if (!(z > 0) || z > 2) r.Fail("damping_ratio", "expected damping ratios in (0, 2]");
  }
  if (r.Has("frequencies_hz")) {
    const Eigen::VectorXd f = r.GetVector("frequencies_hz");
    if (f.size() == 0) r.Fail("frequencies_hz", "expected at least one frequency");
    d.frequencies_hz.assign(f.data(), f.data() + f.size());
    for (double x : d.frequencies_hz) {
      if (!(x > 0) || x > 50) r.Fail("frequencies_hz", "expected frequencies in (0, 50] Hz");
    }
    std::sort(d.frequencies_hz.begin(), d.frequencies_hz.end());
  }
  for (int i = 0; i < 2; ++i) {
    if (r.Has(kDofNames[i])) d.law[i] = ReadVirtualLaw(r.Child(kDofNames[i]));
  }
  d.rig_path = r.Has("rig") ? ResolveRelativeTo(design_path, r.GetString("rig"))
                            : sim::DefaultRigParametersPath();
  d.min_damping_ratio = r.GetDouble("min_damping_ratio", d.min_damping_ratio);
  if (!(d.min_damping_ratio >= 0) || !(d.min_damping_ratio < 1))
    r.Fail("min_damping_ratio", "expected a damping ratio in [0, 1)");
  return d;
}

RestrainResult DesignRestrain(const RestrainDesign& d, const std::vector<RestrainDof>& dofs,
                              const RestrainLoop& loop) {
  const RestrainDof* by_dof[2] = {nullptr, nullptr};
  for (const RestrainDof& x : dofs) {
    for (int i = 0; i < 2; ++i) {
      if (x.name == kDofNames[i]) by_dof[i] = &x;
    }
  }
  if (by_dof[0] == nullptr || by_dof[1] == nullptr) {
    throw InputError("synthesize: the restrain law needs both DOFs (plunge and pitch)");
  }
  const sim::Scenario airfoil = sim::LoadScenario(d.airfoil_path);
  const Json airfoil_json = ReadJsonFile(d.airfoil_path).at("airfoil");
  const double inertia[2] = {airfoil.airfoil.mass_kg, airfoil.airfoil.inertia_kg_m2};
  RealizedContext ctx;
  ctx.rig_source = d.rig_path.empty() ? sim::DefaultRigParametersPath() : d.rig_path;
  const sim::RigParameters rig = sim::LoadRigParameters(ctx.rig_source);
  const sim::DriveChainParameters* chains[2] = {&rig.plunge, &rig.pitch};
  ctx.loop.airfoil = airfoil;
  ctx.loop.meso = loop.meso;
  ctx.loop.rate_hz = loop.rate_hz;
  ctx.loop.velocity_gain_correction_hz = loop.velocity_gain_correction_hz;
  for (int i = 0; i < 2; ++i) {
    if (by_dof[i]->gains.A.size() == 0) {
      throw InputError(std::string("synthesize: restrain: the ") + kDofNames[i] +
                       " DOF has no discrete gains to check the realized restrain law with");
    }
    VsdsLoopDof& x = ctx.loop.dof[i];
    // The design's view of the force path: its plant and the one-sample computation delay the
    // gains were designed with; the rig file adds only what the design cannot see.
    x.drive = by_dof[i]->design_plant;
    x.io_delay_samples = 1;
    x.moving_inertia = chains[i]->moving_inertia;
    x.viscous_friction = chains[i]->friction.viscous;
    x.gains = by_dof[i]->gains;
  }

  RestrainResult res;
  // The first candidate's failure (often the softest law's ideal-spring flutter) and the realized
  // loop's nearest miss (stable, with the highest least damping; else the last unstable one): the
  // second says what the force loop could not do.
  std::string best_why, realized_why;
  double realized_score = -std::numeric_limits<double>::infinity();
  bool found = false;
  Verdict chosen;
  auto try_laws = [&](const VirtualLaw laws[2]) {
    ++res.candidates_tried;
    Verdict v = Check(d, airfoil, laws, by_dof, ctx);
    if (!v.ok) {
      if (best_why.empty()) best_why = v.why;
      if (v.realized.airspeeds_checked > 0) {
        const double score =
            v.realized.spectral_radius_max < 1.0 ? v.realized.min_damping_ratio : -1.0;
        if (score >= realized_score) {
          realized_score = score;
          realized_why = v.why;
        }
      }
      return false;
    }
    res.law[0] = laws[0];
    res.law[1] = laws[1];
    chosen = v;
    return true;
  };
  if (d.law[0] || d.law[1]) {
    if (!d.law[0] || !d.law[1]) {
      throw InputError("synthesize: restrain: give explicit laws for both DOFs or for neither");
    }
    const VirtualLaw laws[2] = {*d.law[0], *d.law[1]};
    found = try_laws(laws);
  } else {
    // Each damping ratio in turn; softest first: pitch frequency, then plunge frequency, ascending.
    const auto search = [&] {
      for (double z : d.damping_ratios) {
        for (double fa : d.frequencies_hz) {
          for (double fh : d.frequencies_hz) {
            const VirtualLaw laws[2] = {LawFor(inertia[0], fh, z, "restrain plunge"),
                                        LawFor(inertia[1], fa, z, "restrain pitch")};
            if (try_laws(laws)) return true;
          }
        }
      }
      return false;
    };
    found = search();
  }
  if (!found) {
    throw InputError("synthesize: restrain: no restrain law passes its check (" +
                     std::to_string(res.candidates_tried) + " tried; first failure: " + best_why +
                     (realized_why.empty() || realized_why == best_why
                          ? std::string()
                          : "; the realized loop's nearest miss: " + realized_why) +
                     "); lower airspeed_max_mps or allow other frequencies_hz");
  }
  config::RestrainCheck& c = res.check;
  c.airspeed_max_mps = d.airspeed_max_mps;
  c.margin = d.margin;
  c.checked_up_to_mps = d.margin * d.airspeed_max_mps;
  if (chosen.flutter.found) c.flutter_speed_mps = chosen.flutter.flutter_speed_mps;
  c.divergence_speed_mps = chosen.flutter.divergence_speed_mps;
  c.sweep_max_mps = chosen.flutter.speed_max_mps;
  c.wind_off_mps = d.wind_off_mps;
  c.airfoil = airfoil_json;
  c.airfoil_source = d.airfoil_path;
  c.realized = chosen.realized;
  return res;
}

std::string RestrainResult::BriefReport() const {
  std::ostringstream o;
  o << "restrain: plunge k " << law[0].LinearStiffness() << " N/m, c " << law[0].damping
    << " kg/s; pitch k " << law[1].LinearStiffness() << " N m/rad, c " << law[1].damping
    << " kg m^2/s; no flutter or divergence up to " << check.checked_up_to_mps << " m/s";
  if (check.flutter_speed_mps) o << " (flutter at " << *check.flutter_speed_mps << " m/s)";
  if (check.realized) {
    o << "; as the VSDS realizes it: stable, aeroelastic damping >= "
      << check.realized->min_damping_ratio << " (at " << check.realized->min_damping_airspeed_mps
      << " m/s; required " << check.realized->required_damping_ratio << ")";
  }
  return o.str();
}

}  // namespace vsds::synthesis
