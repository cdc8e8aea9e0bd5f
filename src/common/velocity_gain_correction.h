#pragma once
// The observer's in-band velocity gain, corrected (issue 15): the velocity the loop renders the
// virtual damper (and the friction feedforward) with, made exact at the flutter band's low
// frequencies without the observer's noise.
//
// Why: the MESO (spec section 4) in its linear regime gives v̂ = (p2 s + p3) s q / D(s) with
// D = s³ + p1 s² + p2 s + p3, i.e. v̂ / v ≈ 1 + p1 ω² / p3 in the band: real, growing as ω². The
// demo's tuned MESO reads the velocity 0.18 % high at 1.8 Hz and 0.36 % at 2.5 Hz (its tuning
// bound is 0.5 % at 2-3 Hz; a tighter bound finds no gains within the standstill-noise bound).
// The damper c v̂ then realizes c (1 + p1 ω² / p3): `vsds fidelity` of a case-1 run at 1.03 x
// onset on the rig with friction, quantization and noise off measures c +0.2 % on both DOFs, and
// the linearized loop puts the onset 0.15 % (case 1) / 0.17 % (case 2) above the ideal springs'.
// The default rig's dry friction lowers the onset more than that and hid it; a feedforward that
// removes the friction's share uncovers it (the LCO amplitude then falls below the ideal's).
// The observer's position estimate q̂ has gain 1 to 1e-8 in the band, so its derivative carries
// the exact velocity there, and the correction is the complementary mix
//
//   v_c[k] = v̂[k] + LP( (q̂[k] − q̂[k−1]) / T − (v̂[k] + v̂[k−1]) / 2 )
//
// (both differences centred at k − ½, so the filtered term is the gain error alone, without the
// backward difference's half-period lag), LP a second-order Butterworth low-pass at cutoff_hz
// (bilinear, prewarped). Below the cutoff v_c follows dq̂/dt, above it v̂. With G the MESO's
// velocity response and H that of the centred difference, v_c / v = G + LP e^(−jωT/2) (H − G)
// (the filtered term's two differences are centred half a sample back); the residual complex
// error at ω is to leading order (p1 ω² / p3) |1 − LP(jω)|, about a tenth of the raw one at 2 Hz
// with a 20 Hz cutoff and mostly a small phase lead (its gain part is several times smaller;
// tests/observer_tuning/velocity_correction_test.cc checks both forms), and the encoder's
// quantization steps in dq̂/dt pass only through the second-order roll-off.
//
// The one implementation: the runtime's loop (runtime/loop.h) runs it, the linearized VSDS loop
// (synthesis/vsds_loop.h) models it with the same coefficients. Plain data, Eigen-free.
//
// Real-time safe: no allocation, no exception. NaN in gives NaN out (the loop's estimate check
// trips on it); Configure() restarts the filter: the first Correct() after it starts
// from the estimate it is given (no transient).
#include <cmath>

namespace vsds {

// The low-pass LP as a biquad y = b0 x + s1, s1' = b1 x − a1 y + s2, s2' = b2 x − a2 y.
struct BiquadCoefficients {
  double b0 = 0, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
};

// Second-order Butterworth low-pass at cutoff_hz, bilinear with prewarping, at rate_hz.
inline BiquadCoefficients ButterworthLowPass(double cutoff_hz, double rate_hz) noexcept {
  const double kPi = 3.14159265358979323846;
  const double w = std::tan(kPi * cutoff_hz / rate_hz);
  const double w2 = w * w, r2 = std::sqrt(2.0) * w;
  const double a0 = 1.0 + r2 + w2;
  return {w2 / a0, 2.0 * w2 / a0, w2 / a0, 2.0 * (w2 - 1.0) / a0, (1.0 - r2 + w2) / a0};
}

class VelocityGainCorrection {
 public:
  // cutoff_hz <= 0: off (Correct returns v̂). Otherwise 0 < cutoff_hz < rate_hz / 4.
  void Configure(double cutoff_hz, double rate_hz) noexcept {
    enabled_ = cutoff_hz > 0 && rate_hz > 0;
    rate_hz_ = rate_hz;
    started_ = false;
    if (enabled_) c_ = ButterworthLowPass(cutoff_hz, rate_hz);
  }
  bool enabled() const noexcept { return enabled_; }
  // The corrected velocity of this period from the observer's q̂[k], v̂[k].
  double Correct(double q_hat, double v_hat) noexcept {
    if (!enabled_) return v_hat;
    if (!started_) {
      q_prev_ = q_hat;
      v_prev_ = v_hat;
      s1_ = s2_ = 0.0;
      started_ = true;
    }
    const double x = (q_hat - q_prev_) * rate_hz_ - 0.5 * (v_hat + v_prev_);
    q_prev_ = q_hat;
    v_prev_ = v_hat;
    // Direct form II transposed.
    const double y = c_.b0 * x + s1_;
    s1_ = c_.b1 * x - c_.a1 * y + s2_;
    s2_ = c_.b2 * x - c_.a2 * y;
    return v_hat + y;
  }

 private:
  bool enabled_ = false, started_ = false;
  double rate_hz_ = 0.0;
  BiquadCoefficients c_;
  double s1_ = 0, s2_ = 0;
  double q_prev_ = 0, v_prev_ = 0;
};

}  // namespace vsds
