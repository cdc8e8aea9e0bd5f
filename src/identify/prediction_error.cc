#include "identify/internal/prediction_error.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <type_traits>

#include "common/error.h"
#include "identify/internal/pipeline.h"
#include "identify/internal/refine.h"
#include "riccati/riccati.h"

namespace vsds::identify {

namespace {

double SpectralRadius(const Eigen::MatrixXd& M) {
  if (M.size() == 0) return 0.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(M, false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

// The predictor recursion from x0 on one record: innovations e = y − ŷ into *e.
void PredictorInnovations(const DiscretizedModel& dm, const Eigen::VectorXd& K,
                          const Eigen::VectorXd& x0, const StructureInputs& in,
                          const Eigen::VectorXd& y, Eigen::VectorXd* e) {
  const Eigen::Index N = y.size();
  e->resize(N);
  Eigen::VectorXd x = x0, xn(x0.size());
  const bool frac = in.u1_ptr() != nullptr;
  for (Eigen::Index k = 0; k < N; ++k) {
    const double ek = y[k] - dm.C.row(0).dot(x) - dm.D(0, 0) * in.ud()[k];
    (*e)[k] = ek;
    xn.noalias() = dm.Ad * x + dm.Bd.col(0) * in.u()[k] + K * ek;
    if (frac) xn += dm.Bd1.col(0) * in.u1_ptr()[k];
    x.swap(xn);
  }
}

// Least-squares predictor state: the innovations are affine in x0, e = e(0) − O x0 with
// O_k = C (Ad − K C)^k, so x0 fits the free response of (Ad − K C, C) to e(0).
Eigen::VectorXd PredictorInitialState(const DiscretizedModel& dm, const Eigen::VectorXd& K,
                                      const StructureInputs& in, const Eigen::VectorXd& u,
                                      const Eigen::VectorXd& y) {
  const Eigen::Index n = dm.n;
  Eigen::VectorXd e0;
  PredictorInnovations(dm, K, Eigen::VectorXd::Zero(n), in, y, &e0);
  const Eigen::MatrixXd Ap = dm.Ad - K * dm.C;
  return EstimateInitialState(Ap, Eigen::MatrixXd::Zero(n, 1), dm.C, Eigen::MatrixXd::Zero(1, 1), u,
                              e0);
}

// Residuals r = ŷ − y = −e of one record (Ceres' sign convention) with the exact Jacobians of the
// predictor recursion. Parameter blocks: θ (p), K (n), x0 (n).
class PredictionCost : public ceres::CostFunction {
 public:
  PredictionCost(const ModelStructure& s, const StructureInputs* in, const Eigen::VectorXd* y)
      : s_(s), in_(in), y_(y) {
    set_num_residuals(static_cast<int>(y->size()));
    mutable_parameter_block_sizes()->push_back(s.num_params());
    mutable_parameter_block_sizes()->push_back(s.order);
    mutable_parameter_block_sizes()->push_back(s.order);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const DiscretizedModel dm = Discretize(s_, parameters[0]);
    if (!dm.AllFinite()) return false;
    const int n = s_.order;
    const Eigen::Map<const Eigen::VectorXd> K(parameters[1], n);
    // A predictor at or beyond the stability bound is refused as a step.
    if (!(SpectralRadius(dm.Ad - K * dm.C) < kMaxPredictorRadius)) return false;
    return WithOrder(n, [&](auto order) {
      return Recursion<decltype(order)::value>(dm, K, parameters, residuals, jacobians);
    });
  }

 private:
  // The predictor recursion and its sensitivities for order N = s_.order (refine.h WithOrder)
  // over the nonzeros of Ad and of the parameter derivatives (refine.h DiscretizationSparsity),
  // in fixed-size buffers: no allocation per sample. Every column of S is propagated (through
  // K e the numerator and feedthrough reach the state too); ∂Ad x, ∂Bd u and ∂Bd1 u1 only enter
  // the dynamic parameters' columns.
  template <int N>
  bool Recursion(const DiscretizedModel& dm, const Eigen::Map<const Eigen::VectorXd>& K,
                 double const* const* parameters, double* residuals, double** jacobians) const {
    // S's row stride: the most parameters a structure of order N has (2N + D + the delay
    // fraction), fixed so the loops over it have a fixed trip count; its columns beyond p stay 0.
    constexpr int n = N, PS = 2 * N + 2;
    static_assert(PS <= kMaxModelParams, "S holds every parameter");
    const int p = s_.num_params();
    double* J_theta = jacobians != nullptr ? jacobians[0] : nullptr;
    double* J_k = jacobians != nullptr ? jacobians[1] : nullptr;
    double* J_x = jacobians != nullptr ? jacobians[2] : nullptr;
    const bool frac = in_->u1_ptr() != nullptr;
    const Eigen::Index samples = y_->size();
    const DiscretizationSparsity sp = ComputeSparsity(dm);
    const double* C = dm.C.data();
    const double* Bd = dm.Bd.data();
    const double* Bd1 = frac ? dm.Bd1.data() : nullptr;
    const double D = dm.D(0, 0);
    std::array<double, N> x{}, xn{};
    std::array<double, N * PS> s_now{}, s_next{};  // ∂x̂/∂θ, n x PS row-major
    std::array<double, PS> g{};                    // ∂ŷ/∂θ of the current sample
    std::array<double, N * N> sk_now{}, sk_next{}, sx_now{}, sx_next{};  // ∂x̂/∂K, ∂x̂/∂x0
    double *S = s_now.data(), *Sn = s_next.data(), *Sk = sk_now.data(), *Skn = sk_next.data();
    double *Sx = sx_now.data(), *Sxn = sx_next.data();
    for (int i = 0; i < n; ++i) {
      x[i] = parameters[2][i];
      Sx[i * n + i] = 1.0;
    }
    // g = C M (1 x cols) into out.
    // (Summed in a local row: through `out` the compiler must assume it aliases M.)
    const auto c_times = [&](auto cols_c, const double* M, double* out) {
      constexpr int cols = decltype(cols_c)::value;
      double row[cols] = {};
      for (int i = 0; i < n; ++i) {
        for (int c = 0; c < cols; ++c) row[c] += C[i] * M[i * cols + c];
      }
      std::copy(row, row + cols, out);
    };
    for (Eigen::Index t = 0; t < samples; ++t) {
      const double ut = in_->u()[t], udt = in_->ud()[t], u1t = frac ? in_->u1_ptr()[t] : 0.0;
      double cx = 0.0;
      for (int i = 0; i < n; ++i) cx += C[i] * x[i];
      const double r = cx + D * udt - (*y_)[t];
      residuals[t] = r;
      const double e = -r;
      if (J_theta != nullptr) {
        c_times(std::integral_constant<int, PS>(), S, g.data());
        for (int k = 0; k < p; ++k) {
          double v = sp.dD[k] * udt;
          for (int e = sp.dc_begin[k]; e < sp.dc_begin[k + 1]; ++e)
            v += sp.dc_value[e] * x[sp.dc_j[e]];
          g[k] += v;
        }
        std::copy(g.begin(), g.begin() + p, J_theta + t * p);
        // S⁺ = Ad S + ∂Ad x + ∂Bd u (+ ∂Bd1 u1) + K ∂e, ∂e = −g.
        TimesAd<N, PS>(sp, S, Sn);
        for (size_t kk = 0; kk < sp.dynamic.size(); ++kk) {
          const int k = sp.dynamic[kk];
          for (int i = 0; i < n; ++i) {
            double v = dm.dBd[k](i) * ut;
            if (frac && dm.dBd1[k].size() > 0) v += dm.dBd1[k](i) * u1t;
            Sn[i * PS + k] += v;
          }
          // ∂Ad x row by row in a register (the entries come row by row, ComputeSparsity).
          const std::vector<DiscretizationSparsity::Entry>& dA = sp.dA[kk];
          for (size_t e = 0; e < dA.size();) {
            const int i = dA[e].i;
            double v = Sn[i * PS + k];
            for (; e < dA.size() && dA[e].i == i; ++e) v += dA[e].value * x[dA[e].j];
            Sn[i * PS + k] = v;
          }
        }
        for (int i = 0; i < n; ++i) {
          const double Ki = K[i];  // (K points into Ceres's parameters: loaded once, not per k)
          for (int k = 0; k < PS; ++k) Sn[i * PS + k] -= Ki * g[k];
        }
        std::swap(S, Sn);
      }
      if (J_k != nullptr) {
        double* gk = J_k + t * n;
        c_times(std::integral_constant<int, N>(), Sk, gk);
        TimesAd<N, N>(sp, Sk, Skn);
        for (int i = 0; i < n; ++i) {
          const double Ki = K[i];
          for (int j = 0; j < n; ++j) Skn[i * n + j] -= Ki * gk[j];
          Skn[i * n + i] += e;  // ∂(K e)/∂K_i = e·e_i
        }
        std::swap(Sk, Skn);
      }
      if (J_x != nullptr) {
        double* gx = J_x + t * n;
        c_times(std::integral_constant<int, N>(), Sx, gx);
        TimesAd<N, N>(sp, Sx, Sxn);
        for (int i = 0; i < n; ++i) {
          const double Ki = K[i];
          for (int j = 0; j < n; ++j) Sxn[i * n + j] -= Ki * gx[j];
        }
        std::swap(Sx, Sxn);
      }
      for (int i = 0; i < n; ++i) {
        double v = Bd[i] * ut + K[i] * e;
        if (frac) v += Bd1[i] * u1t;
        for (int k = sp.row_begin[i]; k < sp.row_begin[i + 1]; ++k)
          v += sp.a_value[k] * x[sp.a_col[k]];
        xn[i] = v;
      }
      x = xn;
    }
    // An overflowed recursion is a refused step.
    if (!Eigen::Map<const Eigen::VectorXd>(residuals, samples).allFinite()) return false;
    for (auto [J, cols] : {std::pair<double*, int>{J_theta, p}, {J_k, n}, {J_x, n}}) {
      if (J != nullptr && !Eigen::Map<const Eigen::VectorXd>(J, samples * cols).allFinite())
        return false;
    }
    return true;
  }

  ModelStructure s_;
  const StructureInputs* in_;
  const Eigen::VectorXd* y_;
};

}  // namespace

Eigen::VectorXd KalmanPredictorGain(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& C,
                                    const Eigen::MatrixXd& Q, double r, Eigen::MatrixXd* P) {
  // The filter equation is the control DARE of the dual system (Adᵀ, Cᵀ) with weights Q and r.
  riccati::RiccatiProblem dual;
  dual.A = Ad.transpose();
  dual.B = C.transpose();
  dual.Q = 0.5 * (Q + Q.transpose());
  dual.R = Eigen::MatrixXd::Constant(1, 1, r);
  riccati::RiccatiSummary s;
  try {
    s = riccati::SolveDare(dual);
  } catch (const ComputationError&) {
    return {};  // no stabilizing solution: this start gives no stable predictor
  }
  const Eigen::VectorXd K = s.K.transpose();  // (r + C X Cᵀ)⁻¹ C X Adᵀ, transposed
  if (!K.allFinite()) return {};
  if (P != nullptr) *P = s.X;
  return K;
}

Eigen::VectorXd PredictStructure(const ModelStructure& s, const Eigen::VectorXd& theta,
                                 const Eigen::VectorXd& K, const Eigen::VectorXd& x0,
                                 const Eigen::VectorXd& u, const Eigen::VectorXd& y) {
  const DiscretizedModel dm = Discretize(s, theta.data());
  const StructureInputs in = InputsFor(s, u);
  Eigen::VectorXd e;
  PredictorInnovations(dm, K, x0, in, y, &e);
  return y - e;
}

Eigen::VectorXd EstimatePredictorInitialState(const ModelStructure& s, const Eigen::VectorXd& theta,
                                              const Eigen::VectorXd& K, const Eigen::VectorXd& u,
                                              const Eigen::VectorXd& y) {
  const DiscretizedModel dm = Discretize(s, theta.data());
  return PredictorInitialState(dm, K, InputsFor(s, u), u, y);
}

PredictionErrorResult RefinePredictionError(const ModelStructure& s, const Eigen::VectorXd& theta0,
                                            const std::vector<SubspaceExperiment>& experiments,
                                            const RefineOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, google::GLOG_FATAL);
  FLAGS_logtostderr = false;
  const int n = s.order, p = s.num_params();
  const int num_exp = static_cast<int>(experiments.size());
  VSDS_CHECK(theta0.size() == p && num_exp > 0, "RefinePredictionError: sizes");
  PredictionErrorResult r;
  std::vector<StructureInputs> inputs;
  Eigen::Index total = 0;
  for (const auto& e : experiments) {
    inputs.push_back(InputsFor(s, *e.u));
    total += e.u->size();
  }
  const DiscretizedModel dm = Discretize(s, theta0.data());
  VSDS_CHECK(dm.AllFinite(), "RefinePredictionError: non-finite start model");

  // ---- Riccati starts (prediction_error.h) ----
  // σ² of the output-error model (least-squares initial state per record): the measurement noise.
  double sse = 0;
  for (int e = 0; e < num_exp; ++e) {
    const Eigen::VectorXd x0 =
        EstimateStructureInitialState(s, theta0, *experiments[e].u, *experiments[e].y);
    sse += (SimulateStructure(s, theta0, x0, *experiments[e].u) - *experiments[e].y).squaredNorm();
  }
  const double sigma2 = std::max(sse / static_cast<double>(total), 1e-300);
  double h = 0;  // Σ_{k<n} (C Ad^k Bd)²: the output variance per unit input variance, roughly
  Eigen::VectorXd v = dm.Bd.col(0);
  for (int k = 0; k < n; ++k, v = dm.Ad * v) h += std::pow(dm.C.row(0).dot(v), 2);
  h = std::max(h, 1e-300);
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd K0;
  Eigen::MatrixXd x0_start(n, num_exp);
  for (int decade = -4; decade <= 4; ++decade) {
    const double rho = std::pow(10.0, decade);
    r.start_noise_ratios.push_back(rho);
    const Eigen::VectorXd K =
        KalmanPredictorGain(dm.Ad, dm.C, (rho * sigma2 / h) * dm.Bd * dm.Bd.transpose(), sigma2);
    double cost = std::numeric_limits<double>::quiet_NaN();
    Eigen::MatrixXd x0s(n, num_exp);
    if (K.size() == n && SpectralRadius(dm.Ad - K * dm.C) < kMaxPredictorRadius) {
      cost = 0;
      for (int e = 0; e < num_exp; ++e) {
        x0s.col(e) = PredictorInitialState(dm, K, inputs[e], *experiments[e].u, *experiments[e].y);
        Eigen::VectorXd innov;
        PredictorInnovations(dm, K, x0s.col(e), inputs[e], *experiments[e].y, &innov);
        cost += 0.5 * innov.squaredNorm();
      }
      if (!std::isfinite(cost)) cost = std::numeric_limits<double>::quiet_NaN();
    }
    r.start_costs.push_back(cost);
    if (cost < best) {
      best = cost;
      K0 = K;
      x0_start = x0s;
      r.start_noise_ratio = rho;
    }
  }
  if (K0.size() != n) {
    throw ComputationError(
        "prediction-error refinement: no Riccati start gave a stable predictor (the output-error "
        "model's (A, C) is not detectable, or its B does not reach its unstable modes)");
  }

  // ---- The solve ----
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  Eigen::VectorXd theta = theta0, K = K0;
  std::vector<Eigen::VectorXd> x0(num_exp);
  for (int e = 0; e < num_exp; ++e) {
    x0[e] = x0_start.col(e);
    problem.AddResidualBlock(new PredictionCost(s, &inputs[e], experiments[e].y), nullptr,
                             theta.data(), K.data(), x0[e].data());
  }
  if (s.fit_delay) {
    problem.SetParameterLowerBound(theta.data(), s.delay_param_index(), 0.0);
    problem.SetParameterUpperBound(theta.data(), s.delay_param_index(), 1.0);
  }
  r.initial_cost = best;
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options, false, options.max_iterations, total), &problem, &summary);
  if (!summary.IsSolutionUsable() || !theta.allFinite() || !K.allFinite()) {
    throw ComputationError("prediction-error refinement failed (" +
                           std::string(ceres::TerminationTypeToString(summary.termination_type)) +
                           "): " + OneLine(summary.message));
  }
  r.theta = theta;
  r.K = K;
  r.x0.resize(n, num_exp);
  for (int e = 0; e < num_exp; ++e) r.x0.col(e) = x0[e];
  r.final_cost = summary.final_cost;
  r.iterations = static_cast<int>(summary.iterations.size()) - 1;
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.termination = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " +
                  OneLine(summary.message);
  r.ceres_brief_report = summary.BriefReport();
  r.num_residuals = static_cast<int>(total);
  r.num_parameters = p + n + n * num_exp;
  const DiscretizedModel dm_end = Discretize(s, theta.data());
  r.predictor_radius = SpectralRadius(dm_end.Ad - K * dm_end.C);

  // ---- Covariance of θ: (JᵀJ)⁻¹ σ², σ² = 2·cost/(N − P), K and x0 marginalized ----
  if (options.compute_covariance) {
    std::vector<double*> blocks{theta.data(), K.data()};
    for (auto& x : x0) blocks.push_back(x.data());
    const Eigen::MatrixXd JtJ = NormalMatrix(&problem, blocks);
    const Eigen::Index cols = JtJ.cols();
    Eigen::LLT<Eigen::MatrixXd> llt(JtJ);
    r.covariance_message = "rank-deficient Jacobian: parameters not identifiable from these data";
    if (llt.info() == Eigen::Success) {
      const Eigen::MatrixXd inv = llt.solve(Eigen::MatrixXd::Identity(cols, cols));
      const double dof = std::max<double>(1.0, static_cast<double>(total - r.num_parameters));
      r.theta_covariance = inv.topLeftCorner(p, p) * (2.0 * r.final_cost / dof);
      r.covariance_ok = r.theta_covariance.allFinite();
      r.covariance_message = r.covariance_ok ? "ok" : "non-finite covariance";
    }
  } else {
    r.covariance_message = "not requested";
  }
  r.seconds = SecondsSince(t0);
  return r;
}

}  // namespace vsds::identify
