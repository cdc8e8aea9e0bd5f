#include "runtime/encoder_cell.h"

#include <algorithm>
#include <cmath>

namespace vsds::runtime {
namespace {

constexpr double kSqrt2 = 1.4142135623730950488;
constexpr double kInvSqrt2Pi = 0.39894228040143267794;
constexpr double kFarSigmas = 20.0;  // erfc(20 / sqrt 2) = 5.5e-89: no underflow

// Standard normal density and the mass between a < b, each from the side where erfc does not
// cancel (a and b both above 0, both below, or around it).
double Density(double x) { return kInvSqrt2Pi * std::exp(-0.5 * x * x); }
double Mass(double a, double b) {
  if (a > 0) return 0.5 * (std::erfc(a / kSqrt2) - std::erfc(b / kSqrt2));
  return 0.5 * (std::erfc(-b / kSqrt2) - std::erfc(-a / kSqrt2));
}

}  // namespace

double TruncatedNormalMean(double lo, double hi, double mean, double sigma) noexcept {
  if (!(sigma > 0)) return std::clamp(mean, lo, hi);
  const double m = std::clamp(mean, lo - kFarSigmas * sigma, hi + kFarSigmas * sigma);
  const double a = (lo - m) / sigma, b = (hi - m) / sigma;
  const double z = Mass(a, b);
  if (!(z > 0)) return std::clamp(m, lo, hi);
  return std::clamp(m + sigma * (Density(a) - Density(b)) / z, lo, hi);
}

void EncoderCellEstimate::Configure(double res, EncoderQuantization how, double rate_hz) noexcept {
  res_ = res;
  offset_ = CellLowerOffsetCounts(how);
  period_s_ = 1.0 / rate_hz;
  started_ = crossed_ = false;
}

double EncoderCellEstimate::Position(int64_t count, double q_hat_prev,
                                     double q_dot_hat_prev) noexcept {
  const double lo = (double(count) + offset_) * res_, hi = lo + res_;
  const double s_q = res_ / std::sqrt(12.0);
  if (!started_) {
    started_ = true;
    count_ = count;
    sigma_ = s_q;
    return 0.5 * (lo + hi);
  }
  if (count != count_) {
    count_ = count;
    crossed_ = true;
    since_change_s_ = 0.0;
    crossing_speed_ = std::fabs(q_dot_hat_prev);
  } else {
    since_change_s_ += period_s_;
  }
  const double crossed_fraction = since_change_s_ * crossing_speed_ / res_;  // tau / tau_c
  const double r = crossed_ ? std::min(1.0, crossed_fraction) : 1.0;
  sigma_ = std::isfinite(r) ? s_q * r * r : s_q;
  const double prediction = q_hat_prev + q_dot_hat_prev * period_s_;
  if (!std::isfinite(prediction)) return 0.5 * (lo + hi);
  return TruncatedNormalMean(lo, hi, prediction, sigma_);
}

}  // namespace vsds::runtime
