#pragma once
// Internal. The feedthrough decided by the data, for SISO and MIMO alike: the score
// (Lagrange-multiplier) test of D = 0 at the D = 0 output-error optimum, and the decision that
// refits with D when the data demand it (IdentifyOptions::test_feedthrough).
//
// At the D = 0 optimum the residuals r are orthogonal to X, the sensitivities of the simulated
// outputs to what that fit adjusts (the model's coordinates and every record's x0). The D columns
// of the sensitivities, J_D (∂ŷ/∂D_ij = u_j on output i, zero on the others), are projected off X,
// J⊥ = J_D − X (X'X)⁺ X'J_D, and the score is S = J⊥' r, one entry per element of D. Its variance
// is the long-run covariance V of the per-sample contributions g_t = Σ_o J⊥[t, o]' r[t, o]
// (Bartlett kernel over `lags` lags, Newey & West 1987): an output-error model's residual is the
// coloured disturbance, not white noise, and the white-noise form would overstate the evidence by
// the residual's correlation time. LM = S' V⁺ S is χ²(rank V) distributed under D = 0; with one
// input and one output it is S² / V.
// V is taken under D = 0 (the residuals of the D = 0 fit, uncentred): conservative, since a D
// that dominates the residual inflates V too, so the statistic saturates (about N / (3 + lags)
// for one element of D and a white input) instead of growing with D. The centred form, or V of
// the residuals after a one-step estimate of D, removes that cap but is the more liberal: it put
// a D into DaISy flutter's order-8 model (statistic 21.9 against 10.05 here), which then validates
// 5 points lower on its validation half (52.8 → 47.9 %). With many elements of D and a short
// record (a 4x4 model, threshold 39.3, below ~1 100 samples at the default 25 lags) the cap can
// sit below the threshold; --fit-d then decides.
#include <Eigen/Dense>
#include <string>
#include <utility>
#include <vector>

#include "identify/identify.h"

namespace vsds::identify {

// The score statistic and its degrees of freedom (rank of V; 0: no input excites a feedthrough).
struct FeedthroughScore {
  double statistic = 0;
  int degrees_of_freedom = 0;
};

// The sensitivities of one record at the D = 0 optimum, rows t·p + o (sample t, output o):
// `fitted` (X: the columns the D = 0 fit adjusts, the same columns in every record, zero where a
// column does not act on this record), `d_columns` (J_D: one column per element of D) and the
// residuals, all in the (weighted) units the fit minimized.
struct FeedthroughRecord {
  Eigen::MatrixXd fitted, d_columns;
  Eigen::VectorXd residuals;
};

FeedthroughScore ScoreTestOfFeedthrough(const std::vector<FeedthroughRecord>& records, int outputs,
                                        int lags);

// The 99.9 % quantile of χ²(dof): a feedthrough is added to a model that has none in one fit of a
// thousand.
double FeedthroughThreshold(int degrees_of_freedom);

// J_D of one record: ∂ŷ_o/∂D_oj = u_j (sample t, row t·p + o), column j·p + o (D column-major).
Eigen::MatrixXd FeedthroughColumns(const Eigen::Ref<const Eigen::MatrixXd>& u, int outputs);

// Why the score test cannot apply to a D = 0 fit with these options (empty: it can). D then stays
// 0. `structure_reason` is the fitted structure's own (for example a fractional input delay).
std::string FeedthroughUntestable(const IdentifyOptions& o, const std::string& structure_reason);

// One order's fit with the feedthrough as the options say: forced, or the D = 0 fit `fit(false)`
// tested by the score test (`score(candidate)`) and refitted by `fit(true)` when the data demand
// it; `structure_reason(candidate)` says why its structure cannot be tested (empty: it can).
// Candidate has .summary (IdentifySummary).
template <class Candidate, class Fit, class Reason, class Score>
Candidate DecideFeedthrough(const IdentifyOptions& o, const Fit& fit,
                            const Reason& structure_reason, const Score& score) {
  Candidate c = fit(o.fit_d);
  FeedthroughDecision d;
  d.fitted = o.fit_d;
  if (o.fit_d || !o.test_feedthrough) {
    d.mode = o.fit_d ? "forced (--fit-d)" : "forced D = 0 (--no-fit-d)";
    c.summary.feedthrough = d;
    return c;
  }
  d.mode = "score test";
  d.not_tested_reason = FeedthroughUntestable(o, structure_reason(c));
  // A D = 0 fit exact to rounding (noise-free data, fit above 99.9999 % on every output) leaves
  // nothing for D to explain; its score would be a ratio of rounding errors.
  constexpr double kExactFitPercent = 99.9999;
  if (d.not_tested_reason.empty() && c.summary.estimation_percent > kExactFitPercent)
    d.not_tested_reason = "the D = 0 fit is exact to rounding";
  FeedthroughScore s;
  if (d.not_tested_reason.empty()) {
    s = score(c);
    if (s.degrees_of_freedom == 0) d.not_tested_reason = "no input excites a feedthrough";
  }
  if (!d.not_tested_reason.empty()) {
    c.summary.feedthrough = d;
    return c;
  }
  d.tested = true;
  d.score_statistic = s.statistic;
  d.degrees_of_freedom = s.degrees_of_freedom;
  d.threshold = FeedthroughThreshold(s.degrees_of_freedom);
  d.estimation_percent_without_d = c.summary.estimation_percent;
  if (d.score_statistic > d.threshold && o.time_domain == TimeDomain::kContinuous) {
    d.kept_zero_note =
        "significant, but a continuous-time drive model keeps D = 0 (synthesis needs it): an "
        "unmodelled input delay looks like a feedthrough, try --input-delay auto; --fit-d fits D";
  } else if (d.score_statistic > d.threshold) {
    c = fit(true);
    d.fitted = true;
  }
  c.summary.feedthrough = d;
  return c;
}

}  // namespace vsds::identify
