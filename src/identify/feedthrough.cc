#include "identify/internal/feedthrough.h"

#include <boost/math/distributions/chi_squared.hpp>
#include <limits>

#include "common/error.h"

namespace vsds::identify {

FeedthroughScore ScoreTestOfFeedthrough(const std::vector<FeedthroughRecord>& records, int outputs,
                                        int lags) {
  VSDS_CHECK(!records.empty() && outputs > 0 && lags >= 0, "ScoreTestOfFeedthrough: arguments");
  const Eigen::Index K0 = records.front().fitted.cols(), q = records.front().d_columns.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(K0, K0), XtJ = Eigen::MatrixXd::Zero(K0, q);
  for (const FeedthroughRecord& rec : records) {
    VSDS_CHECK(rec.fitted.cols() == K0 && rec.d_columns.cols() == q &&
                   rec.fitted.rows() == rec.residuals.size() &&
                   rec.d_columns.rows() == rec.residuals.size() &&
                   rec.residuals.size() % outputs == 0,
               "ScoreTestOfFeedthrough: shapes");
    M.noalias() += rec.fitted.transpose() * rec.fitted;
    XtJ.noalias() += rec.fitted.transpose() * rec.d_columns;
  }
  const Eigen::MatrixXd beta =
      Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(M).solve(XtJ);
  // Autocovariances of g_t, uncentred: their mean is 0 under D = 0, the hypothesis the variance
  // is estimated under (the conservative form: a large D inflates V and lowers LM, never raises
  // it spuriously; the centred form put a D into DaISy flutter's order-8 model, which then
  // validates several points lower).
  Eigen::VectorXd score = Eigen::VectorXd::Zero(q);
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(q, q);
  for (const FeedthroughRecord& rec : records) {
    const Eigen::Index T = rec.residuals.size() / outputs;
    const Eigen::MatrixXd jp = rec.d_columns - rec.fitted * beta;
    // g (T x q): row t = Σ_o J⊥[t·p + o, :] r[t·p + o].
    Eigen::MatrixXd g = Eigen::MatrixXd::Zero(T, q);
    for (Eigen::Index t = 0; t < T; ++t) {
      for (int o = 0; o < outputs; ++o) {
        const Eigen::Index row = t * outputs + o;
        g.row(t) += rec.residuals[row] * jp.row(row);
      }
    }
    score += g.colwise().sum().transpose();
    V.noalias() += g.transpose() * g;
    for (int l = 1; l <= lags && l < T; ++l) {
      const Eigen::MatrixXd gamma = g.bottomRows(T - l).transpose() * g.topRows(T - l);
      V += (1.0 - l / (lags + 1.0)) * (gamma + gamma.transpose());
    }
  }
  // V is positive semi-definite (Bartlett weights); its rank counts the elements of D the inputs
  // excite (an input that is zero, or a copy of another, adds none).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(V);
  FeedthroughScore r;
  if (es.info() != Eigen::Success || !V.allFinite()) {
    r.statistic = std::numeric_limits<double>::infinity();
    r.degrees_of_freedom = static_cast<int>(q);
    return r;
  }
  const Eigen::VectorXd& lambda = es.eigenvalues();
  const double floor = lambda.size() ? lambda.maxCoeff() * q * 1e-12 : 0.0;
  const Eigen::VectorXd proj = es.eigenvectors().transpose() * score;
  for (Eigen::Index k = 0; k < lambda.size(); ++k) {
    if (!(lambda[k] > floor)) continue;
    r.statistic += proj[k] * proj[k] / lambda[k];
    ++r.degrees_of_freedom;
  }
  return r;
}

double FeedthroughThreshold(int degrees_of_freedom) {
  VSDS_CHECK(degrees_of_freedom > 0, "FeedthroughThreshold: degrees of freedom");
  return boost::math::quantile(boost::math::chi_squared(degrees_of_freedom), 0.999);
}

Eigen::MatrixXd FeedthroughColumns(const Eigen::Ref<const Eigen::MatrixXd>& u, int outputs) {
  const Eigen::Index T = u.rows(), m = u.cols();
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(T * outputs, m * outputs);
  for (Eigen::Index t = 0; t < T; ++t) {
    for (Eigen::Index k = 0; k < m; ++k) {
      for (int o = 0; o < outputs; ++o) j(t * outputs + o, k * outputs + o) = u(t, k);
    }
  }
  return j;
}

std::string FeedthroughUntestable(const IdentifyOptions& o, const std::string& structure_reason) {
  if (!o.refine) return "no refinement (--no-refine)";
  if (o.estimate_input_delay) return "input delay estimated (not supported together with D)";
  if (!structure_reason.empty()) return structure_reason;
  if (o.refinement.robust_loss != RobustLoss::kNone)
    return "robust loss (the test is least squares)";
  if (o.noise_model != NoiseModel::kOutputError)
    return "prediction-error fit (the test is of the output-error fit's sensitivities)";
  return "";
}

}  // namespace vsds::identify
