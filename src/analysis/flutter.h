#pragma once
// Linear flutter and divergence boundaries of a scenario's airfoil on its virtual springs (linear
// parts k_0, c), from the linearization about equilibrium (sim::LinearizeAboutEquilibrium):
//  * flutter: the airspeed where a complex eigenvalue pair of the 4x4 state matrix crosses into
//    the right half-plane (a Hopf point), found by an eigenvalue sweep and bisection;
//  * divergence: the airspeed where a real eigenvalue crosses zero, i.e. det K(U) = 0.
// A second, independent algorithm (Hurwitz determinant of the quartic characteristic polynomial
// det(M s² + C s + K)) is provided for cross-checking.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "sim/scenario.h"

namespace vsds::analysis {

struct FlutterOptions {
  double speed_min_mps = 0.1;   // sweep start (> 0: the quasi-steady terms divide by U)
  double speed_max_mps = 60.0;  // sweep end: 4x the source's test speeds
  int sweep_points = 600;       // coarse grid (0.1 m/s spacing): brackets every crossing
  // Bisection stops when the bracket is below this relative width: far below the 1e-3 agreement
  // asked of the two algorithms and the resolution any tunnel can set.
  double relative_tolerance = 1e-10;
  // Extra mass / inertia moving with each DOF (e.g. an uncompensated rig's moving parts).
  Eigen::Vector2d added_mass = Eigen::Vector2d::Zero();

  bool IsValid(std::string* error) const;
};

// One row of the V-g / V-f data: the four eigenvalues at one airspeed, tracked across speeds.
struct VgPoint {
  double speed_mps = 0.0;
  Eigen::Vector4cd eigenvalues;  // continuity-ordered across the sweep
};

struct FlutterResult {
  bool found = false;  // false: no flutter in the swept range
  double flutter_speed_mps = 0.0;
  double flutter_frequency_hz = 0.0;  // |Im λ|/2π of the crossing pair at the boundary
  std::optional<double> divergence_speed_mps;
  double speed_min_mps = 0.0, speed_max_mps = 0.0;
  int eigen_evaluations = 0;
  std::vector<VgPoint> vg;  // the sweep

  std::string BriefReport() const;
  // JSON per interfaces.md: {"flutter_speed_mps", "flutter_frequency_hz", "divergence_speed_mps"}.
  std::string ToJson() const;
};

// Throws InputError for invalid options.
FlutterResult FindFlutterBoundary(const sim::Scenario& scenario, const FlutterOptions& options);

// V-g / V-f CSV: speed_mps, then per tracked mode i: frequency_hz, damping_ratio, real, imag.
// Written atomically.
void WriteVgCsv(const std::string& path, const FlutterResult& result);

// Coefficients [a0, a1, a2, a3, a4] of det(M s² + C s + K) at airspeed U (expanded by hand: no
// eigenvalues, no matrix inverse).
Eigen::Matrix<double, 5, 1> CharacteristicPolynomial(
    const sim::Scenario& scenario, double airspeed_mps,
    const Eigen::Vector2d& added_mass = Eigen::Vector2d::Zero());

// The independent algorithm: the lowest root of the Hurwitz determinant
// Δ3 = a3 a2 a1 − a4 a1² − a3² a0 in the swept range, by bisection; frequency √(a1/a3).
struct HurwitzBoundary {
  bool found = false;
  double flutter_speed_mps = 0.0;
  double flutter_frequency_hz = 0.0;
};
HurwitzBoundary HurwitzFlutterBoundary(const sim::Scenario& scenario,
                                       const FlutterOptions& options);

}  // namespace vsds::analysis
