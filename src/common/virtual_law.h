#pragma once
// The virtual spring-damper of one DOF (system.md section 1), the one type every stage uses: the
// scenario's law, the law a controller config may carry, the law the runtime loop evaluates.
//
//   F = c q̇ + k(q) q,   k(q) = Σ_i k_i q^i  (stiffness_poly = [k0, k1, k2, ...])
//
// Units: plunge N/m·m^-i and kg/s, pitch N·m/rad·rad^-i and kg·m²/s. Fixed-size storage so that
// evaluation in the real-time loop never allocates; at most kMaxTerms coefficients (a cubic
// hardening law needs 3). No JSON here: the reader/writer of the `{"stiffness_poly", "damping"}`
// block is common/concepts_json.h.
#include <string>
#include <vector>

namespace vsds {

struct VirtualLaw {
  static constexpr int kMaxTerms = 8;
  double stiffness_poly[kMaxTerms] = {0};  // [k0, k1, ...]; entries >= terms are 0
  int terms = 0;                           // coefficients in use
  double damping = 0;                      // c

  // Throws InputError naming `what` for no or more than kMaxTerms coefficients, non-finite
  // values, or a negative damping.
  static VirtualLaw FromCoefficients(const std::vector<double>& stiffness_poly, double damping,
                                     const std::string& what);
  std::vector<double> Coefficients() const;  // the stiffness_poly in use, as a vector

  // k(q) by Horner's rule. Real-time safe.
  double Stiffness(double q) const noexcept {
    double k = 0;
    for (int i = terms - 1; i >= 0; --i) k = k * q + stiffness_poly[i];
    return k;
  }
  double Force(double q, double q_dot) const noexcept { return damping * q_dot + Stiffness(q) * q; }
  double LinearStiffness() const noexcept { return terms > 0 ? stiffness_poly[0] : 0.0; }
  // Same coefficients (exactly) and damping.
  bool operator==(const VirtualLaw& other) const noexcept;
  bool operator!=(const VirtualLaw& other) const noexcept { return !(*this == other); }
};

}  // namespace vsds
