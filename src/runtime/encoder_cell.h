#pragma once
// The position the loop feeds its observer from an encoder count: the count's value (kNone), or a
// sub-count estimate inside the cell of positions the count stands for (kCell).
//
// Why: a count says only that the position lies in its cell (common/encoder_quantization.h: one
// count wide, where depends on floor or round). At the flutter mode's few-count amplitudes below
// onset the staircase the observer sees is a biased measurement, and on the default simulated rig
// most of the subcritical frequency gap to the ideal springs goes with exact encoders
// (tests/bench/subcritical_fid.py). The observer's own one-step prediction
// p = q_hat + q_dot_hat T carries what the count lacks, but fed back clamped into the cell it
// sticks: at a turn inside a cell the prediction runs on to the far edge and is held there until
// the count changes, the estimate overshoots every extreme by up to a count, and the realized mode
// comes out too fast.
//
// The estimate: the mean of the position given the cell and a Gaussian prior N(p, sigma^2) on it,
// i.e. the mean of that Gaussian truncated to the cell. sigma is the prediction's uncertainty:
//   * at a count change the position is at the crossed edge, known to a sample: sigma = 0, and the
//     estimate is the prediction clamped into the cell;
//   * from then on the unmodelled acceleration makes the prediction error grow quadratically in
//     the time tau since the change, sigma = s_q (tau / tau_c)^2, until after tau_c, the time the
//     motion takes to cross one count at the speed |q_dot_hat| it had at the change, a count's
//     worth of prediction says no more than the count itself: sigma = s_q = res / sqrt(12), the
//     standard deviation of a position uniform in the cell (the quantization error's), and stays.
// Before the first change sigma = s_q (nothing is known within the cell). sigma -> infinity would
// give the cell's centre (the unbiased count), sigma = 0 the clamped prediction. The estimate
// always lies in the cell: the observer can never be told a position the encoder rules out.
//
// Known cost: between count changes the observer is fed (nearly) its own prediction, so it is
// corrected less often than by the counts: its estimate lags the motion by about a millisecond at
// 0.97 x onset and its velocity is noisier (more residual motion below flutter, an earlier onset).
// An estimate independent of the observer (the speed from the times between count changes) was
// tried and was worse. Hence an option, off in every committed design.
//
// Real-time safe: no allocation, no exception; a non-finite prediction gives the cell's centre
// (the observer's own NaN still trips the loop's estimate check).
#include <cstdint>

#include "common/encoder_quantization.h"

namespace vsds::runtime {

// Mean of N(mean, sigma^2) truncated to [lo, hi] (lo < hi); sigma = 0: mean clamped into it. A
// mean more than 20 sigma outside is taken at 20 sigma (the result is then within sigma / 20 of
// the near edge, as the exact one). Always in [lo, hi].
double TruncatedNormalMean(double lo, double hi, double mean, double sigma) noexcept;

// One DOF's sub-count estimate (the rule above).
class EncoderCellEstimate {
 public:
  // res > 0: m or rad per count; rate_hz: the loop's.
  void Configure(double res, EncoderQuantization how, double rate_hz) noexcept;
  // The position for this period's count, from the observer's estimate after the previous period
  // (ignored at the first call, which starts at the cell's centre).
  double Position(int64_t count, double q_hat_prev, double q_dot_hat_prev) noexcept;
  // The prediction's standard deviation the last Position() used (m or rad).
  double sigma() const noexcept { return sigma_; }

 private:
  double res_ = 1.0, offset_ = 0.0, period_s_ = 1e-4;
  bool started_ = false, crossed_ = false;
  int64_t count_ = 0;
  double since_change_s_ = 0.0, crossing_speed_ = 0.0, sigma_ = 0.0;
};

}  // namespace vsds::runtime
