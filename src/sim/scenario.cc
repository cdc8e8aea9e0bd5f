#include "sim/scenario.h"

#include <cmath>

#include "common/concepts_json.h"
#include "common/error.h"

namespace vsds::sim {

namespace {

double Positive(const JsonReader& r, const std::string& key) { return r.GetPositiveDouble(key); }

}  // namespace

Scenario LoadScenario(const std::string& path) {
  Json storage;
  const JsonReader root = JsonReader::FromFile(path, &storage);
  root.RequireFormat("vsds.scenario", {1});
  Scenario s;
  s.source_path = path;
  s.name = root.GetString("name");
  s.airspeed_mps = root.GetDouble("airspeed_mps");
  if (s.airspeed_mps < 0.0) root.Fail("airspeed_mps", "expected an airspeed >= 0 m/s");
  const JsonReader af = root.Child("airfoil");
  AirfoilParameters& p = s.airfoil;
  p.a = af.GetDouble("a");
  if (std::abs(p.a) > 1.0) af.Fail("a", "expected the elastic-axis position in semichords, -1..1");
  p.semichord_m = Positive(af, "semichord_m");
  p.span_m = Positive(af, "span_m");
  p.r_alpha_m = af.GetDouble("r_alpha_m");
  if (std::abs(p.r_alpha_m) >= 2.0 * p.semichord_m) {
    af.Fail("r_alpha_m", "expected a CG offset (metres) inside the chord");
  }
  p.air_density_kg_m3 = Positive(af, "air_density_kg_m3");
  p.mass_kg = Positive(af, "mass_kg");
  p.inertia_kg_m2 = Positive(af, "inertia_kg_m2");
  if (p.mass_kg * p.r_alpha_m * p.r_alpha_m >= p.inertia_kg_m2) {
    af.Fail("inertia_kg_m2", "expected I_alpha > m_w r_alpha^2 (positive-definite mass matrix)");
  }
  p.cl_alpha = af.GetDouble("cl_alpha");
  p.cm_alpha = af.GetDouble("cm_alpha");
  const JsonReader v = root.Child("virtual");
  s.plunge = ReadVirtualLaw(v.Child("plunge"));
  s.pitch = ReadVirtualLaw(v.Child("pitch"));
  if (root.Has("initial")) {
    const JsonReader in = root.Child("initial");
    s.initial.h_m = in.GetDouble("h_m", 0.0);
    s.initial.alpha_rad = in.GetDouble("alpha_rad", 0.0);
    s.initial.h_dot_m_s = in.GetDouble("h_dot_m_s", 0.0);
    s.initial.alpha_dot_rad_s = in.GetDouble("alpha_dot_rad_s", 0.0);
  }
  return s;
}

Eigen::Matrix2d MassMatrix(const AirfoilParameters& p, double alpha_rad,
                           const Eigen::Vector2d& added_mass) {
  const double coupling = p.mass_kg * p.r_alpha_m * std::cos(alpha_rad);
  Eigen::Matrix2d m;
  m << p.mass_kg + added_mass(0), coupling, coupling, p.inertia_kg_m2 + added_mass(1);
  return m;
}

Eigen::Vector2d CentripetalForce(const AirfoilParameters& p, const AirfoilState& x) {
  return Eigen::Vector2d(-p.mass_kg * p.r_alpha_m * x(3) * x(3) * std::sin(x(1)), 0.0);
}

Eigen::Vector2d AeroForce(const AirfoilParameters& p, double u, const AirfoilState& x) {
  if (!(u > 0.0)) return Eigen::Vector2d::Zero();
  const double b = p.semichord_m;
  const double alpha_eff = x(1) + x(2) / u + (0.5 - p.a) * b * x(3) / u;
  const double q_dyn = p.air_density_kg_m3 * u * u * b * p.span_m;  // ρ U² b l_s
  const double lift = q_dyn * p.cl_alpha * alpha_eff;
  const double moment = q_dyn * b * p.cm_alpha_elastic_axis() * alpha_eff;
  return Eigen::Vector2d(-lift, moment);
}

Eigen::Vector2d VirtualForce(const Scenario& s, const AirfoilState& x) {
  return Eigen::Vector2d(s.plunge.Force(x(0), x(2)), s.pitch.Force(x(1), x(3)));
}

AirfoilState AirfoilDerivative(const AirfoilParameters& p, double u, const AirfoilState& x,
                               const Eigen::Vector2d& support_force,
                               const Eigen::Vector2d& added_mass) {
  return AirfoilDerivative(p, u, x, std::cos(x(1)), std::sin(x(1)), support_force, added_mass);
}

AirfoilState AirfoilDerivative(const AirfoilParameters& p, double u, const AirfoilState& x,
                               double c, double s, const Eigen::Vector2d& support_force,
                               const Eigen::Vector2d& added_mass) {
  // Same terms as MassMatrix and CentripetalForce, inlined.
  const double m_r = p.mass_kg * p.r_alpha_m;
  const double m00 = p.mass_kg + added_mass(0), m11 = p.inertia_kg_m2 + added_mass(1);
  const double m01 = m_r * c;
  const Eigen::Vector2d rhs =
      AeroForce(p, u, x) - support_force - Eigen::Vector2d(-m_r * x(3) * x(3) * s, 0.0);
  // 2x2 solve by Cramer's rule: M is symmetric positive definite (I_α > m_w r_α², checked on load).
  const double det = m00 * m11 - m01 * m01;
  AirfoilState dx;
  dx(0) = x(2);
  dx(1) = x(3);
  dx(2) = (m11 * rhs(0) - m01 * rhs(1)) / det;
  dx(3) = (m00 * rhs(1) - m01 * rhs(0)) / det;
  return dx;
}

namespace {
// ∫₀^q k(s) s ds = Σ k_i q^(i+2)/(i+2).
double PotentialEnergy(const VirtualLaw& law, double q) {
  double e = 0.0;
  double qp = q * q;
  for (int i = 0; i < law.terms; ++i) {
    e += law.stiffness_poly[i] * qp / static_cast<double>(i + 2);
    qp *= q;
  }
  return e;
}
}  // namespace

double MechanicalEnergy(const Scenario& s, const AirfoilState& x) {
  const Eigen::Vector2d qd = x.tail<2>();
  const double kinetic = 0.5 * qd.dot(MassMatrix(s.airfoil, x(1)) * qd);
  return kinetic + PotentialEnergy(s.plunge, x(0)) + PotentialEnergy(s.pitch, x(1));
}

LinearizedAirfoil LinearizeAboutEquilibrium(const Scenario& s, double u,
                                            const Eigen::Vector2d& added_mass) {
  const AirfoilParameters& p = s.airfoil;
  LinearizedAirfoil lin;
  lin.M = MassMatrix(p, 0.0, added_mass);
  lin.K << s.plunge.LinearStiffness(), 0.0, 0.0, s.pitch.LinearStiffness();
  lin.C << s.plunge.damping, 0.0, 0.0, s.pitch.damping;
  if (u > 0.0) {
    const double b = p.semichord_m;
    const double q_dyn = p.air_density_kg_m3 * u * u * b * p.span_m;
    const double lift_slope = q_dyn * p.cl_alpha;                       // ∂F_l/∂α_eff
    const double moment_slope = q_dyn * b * p.cm_alpha_elastic_axis();  // ∂F_m/∂α_eff
    // ∂α_eff/∂[α, ḣ, α̇] = [1, 1/U, (0.5 - a) b / U]; F_aero = [-F_l, F_m] moves to the left.
    lin.K(0, 1) += lift_slope;
    lin.K(1, 1) -= moment_slope;
    lin.C(0, 0) += lift_slope / u;
    lin.C(0, 1) += lift_slope * (0.5 - p.a) * b / u;
    lin.C(1, 0) -= moment_slope / u;
    lin.C(1, 1) -= moment_slope * (0.5 - p.a) * b / u;
  }
  const Eigen::Matrix2d m_inv = lin.M.inverse();
  lin.A.setZero();
  lin.A.topRightCorner<2, 2>().setIdentity();
  lin.A.bottomLeftCorner<2, 2>() = -m_inv * lin.K;
  lin.A.bottomRightCorner<2, 2>() = -m_inv * lin.C;
  return lin;
}

}  // namespace vsds::sim
