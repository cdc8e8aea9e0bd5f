#pragma once
// Flutter-test scenarios (vsds.scenario/1, ../shared/spec/interfaces.md) and the nonlinear 2-DOF
// typical-section airfoil model of system.md section 2 (the dimensionally corrected equations):
//
//   M(α) q̈ + F_c(α, α̇) + F_s = F_aero,        q = [h, α],  h positive down, α positive nose up
//   M(α)  = [[m_w, m_w r_α cos α], [m_w r_α cos α, I_α]]
//   F_c   = [-m_w r_α α̇² sin α, 0]
//   F_aero = [-F_l, F_m],  α_eff = α + ḣ/U + (0.5 - a) b α̇/U
//   F_l = ρ U² b l_s C_lα α_eff,   F_m = ρ U² b² l_s C_mαe α_eff,  C_mαe = (0.5 + a) C_lα + 2 C_mα
//
// F_s is the force/torque the supports exert on the airfoil (ideal springs: F_s = c q̇ + k(q) q).
// All functions here are allocation-free and usable from real-time code.
#include <Eigen/Dense>
#include <string>

#include "common/virtual_law.h"

namespace vsds::sim {

using vsds::VirtualLaw;

// Airfoil section parameters (scenario "airfoil" block; names as in the JSON).
struct AirfoilParameters {
  double a = 0.0;                  // elastic-axis position in semichords aft of mid-chord (-1..1)
  double semichord_m = 0.0;        // b
  double span_m = 0.0;             // l_s
  double r_alpha_m = 0.0;          // CG offset aft of the elastic axis, metres
  double air_density_kg_m3 = 0.0;  // ρ
  double mass_kg = 0.0;            // m_w (all mass moving in plunge with the airfoil)
  double inertia_kg_m2 = 0.0;      // I_α about the elastic axis
  double cl_alpha = 0.0;           // lift-curve slope per rad
  double cm_alpha = 0.0;           // moment-curve slope per rad about the quarter chord

  // C_mαe = (0.5 + a) C_lα + 2 C_mα: moment slope about the elastic axis (per b).
  double cm_alpha_elastic_axis() const { return (0.5 + a) * cl_alpha + 2.0 * cm_alpha; }
};

struct InitialState {
  double h_m = 0.0;
  double alpha_rad = 0.0;
  double h_dot_m_s = 0.0;
  double alpha_dot_rad_s = 0.0;
};

// vsds.scenario/1.
struct Scenario {
  std::string name;
  double airspeed_mps = 0.0;
  AirfoilParameters airfoil;
  VirtualLaw plunge;  // "virtual.plunge" (common/virtual_law.h)
  VirtualLaw pitch;   // "virtual.pitch"
  InitialState initial;
  std::string source_path;  // the file it was loaded from ("" when built in code)
};

// Loads and validates a scenario; InputError naming the file and key on any problem (missing or
// ill-typed keys, non-positive masses/lengths/density, negative airspeed, |a| > 1, empty
// polynomial).
Scenario LoadScenario(const std::string& path);

// Airfoil state x = [h, α, ḣ, α̇].
using AirfoilState = Eigen::Vector4d;

// M(α) + diag(added_mass): the airfoil's mass matrix, plus mass/inertia moving rigidly with each
// DOF on the support side (the rig's own inertia when it is not compensated).
Eigen::Matrix2d MassMatrix(const AirfoilParameters& p, double alpha_rad,
                           const Eigen::Vector2d& added_mass = Eigen::Vector2d::Zero());

// F_c: the centripetal term of the plunge equation (moved to the left-hand side).
Eigen::Vector2d CentripetalForce(const AirfoilParameters& p, const AirfoilState& x);

// F_aero = [-F_l, F_m] at airspeed U (quasi-steady). U must be > 0; at U = 0 returns zero.
Eigen::Vector2d AeroForce(const AirfoilParameters& p, double airspeed_mps, const AirfoilState& x);

// Ideal virtual spring-damper force F_s = c q̇ + k(q) q of the scenario.
Eigen::Vector2d VirtualForce(const Scenario& s, const AirfoilState& x);

// ẋ of the airfoil held by support forces `support_force` (N, N·m) with `added_mass` moving with it
// and extra generalized forces `extra_force` on the right-hand side.
AirfoilState AirfoilDerivative(const AirfoilParameters& p, double airspeed_mps,
                               const AirfoilState& x, const Eigen::Vector2d& support_force,
                               const Eigen::Vector2d& added_mass = Eigen::Vector2d::Zero());

// The same with cos α and sin α supplied by the caller (the simulated rig gets them cheaply by
// rotating the values of the step's start state; they must belong to x(1)).
AirfoilState AirfoilDerivative(const AirfoilParameters& p, double airspeed_mps,
                               const AirfoilState& x, double cos_alpha, double sin_alpha,
                               const Eigen::Vector2d& support_force,
                               const Eigen::Vector2d& added_mass);

// Total mechanical energy of the airfoil on the scenario's virtual springs (kinetic ½q̇ᵀMq̇ plus the
// potential ∫k(q)q dq of the polynomial laws). Conserved when aerodynamics and damping are off.
double MechanicalEnergy(const Scenario& s, const AirfoilState& x);

// Linearization of the ideal-spring airfoil about the equilibrium x = 0 at airspeed U:
//   ẋ = A x,  A = [[0, I], [-M⁻¹K, -M⁻¹C]],  M q̈ + C q̇ + K q = 0 with
//   M = M(0) + diag(added_mass), K = diag(k_h0, k_α0) - K_aero(U), C = diag(c_h, c_α) - C_aero(U).
struct LinearizedAirfoil {
  Eigen::Matrix2d M, C, K;  // second-order form
  Eigen::Matrix4d A;        // first-order form
};
LinearizedAirfoil LinearizeAboutEquilibrium(
    const Scenario& s, double airspeed_mps,
    const Eigen::Vector2d& added_mass = Eigen::Vector2d::Zero());

}  // namespace vsds::sim
