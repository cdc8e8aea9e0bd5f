#include "identify/internal/mimo_refine.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "common/error.h"
#include "identify/internal/pipeline.h"
#include "identify/internal/refine.h"

namespace vsds::identify {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Eigen::VectorXd PackMimo(const MimoStructure& s, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                         const Eigen::MatrixXd& C, const Eigen::MatrixXd& D) {
  const int n = s.n, m = s.m, p = s.p;
  VSDS_CHECK(A.rows() == n && A.cols() == n && B.rows() == n && B.cols() == m && C.rows() == p &&
                 C.cols() == n && D.rows() == p && D.cols() == m,
             "PackMimo: shapes");
  Eigen::VectorXd z(s.ambient_size());
  z.segment(0, n * n) = Eigen::Map<const Eigen::VectorXd>(A.data(), n * n);
  z.segment(n * n, n * m) = Eigen::Map<const Eigen::VectorXd>(B.data(), n * m);
  z.segment(n * n + n * m, p * n) = Eigen::Map<const Eigen::VectorXd>(C.data(), p * n);
  if (s.fit_d) z.tail(p * m) = Eigen::Map<const Eigen::VectorXd>(D.data(), p * m);
  return z;
}

void UnpackMimo(const MimoStructure& s, const double* z, Eigen::MatrixXd* A, Eigen::MatrixXd* B,
                Eigen::MatrixXd* C, Eigen::MatrixXd* D) {
  const int n = s.n, m = s.m, p = s.p;
  *A = Eigen::Map<const Eigen::MatrixXd>(z, n, n);
  *B = Eigen::Map<const Eigen::MatrixXd>(z + n * n, n, m);
  *C = Eigen::Map<const Eigen::MatrixXd>(z + n * n + n * m, p, n);
  if (s.fit_d) {
    *D = Eigen::Map<const Eigen::MatrixXd>(z + n * n + n * m + p * n, p, m);
  } else {
    *D = Eigen::MatrixXd::Zero(p, m);
  }
}

double SpectralRadius(const Eigen::MatrixXd& A) {
  if (!A.allFinite()) return std::numeric_limits<double>::infinity();
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

Eigen::MatrixXd SimilarityComplementBasis(const MimoStructure& s, const double* z) {
  const int n = s.n, m = s.m, p = s.p, P = s.ambient_size();
  Eigen::MatrixXd A, B, C, D;
  UnpackMimo(s, z, &A, &B, &C, &D);
  // Columns: the derivative of the realization along T = I + ε E_ab, i.e. X = E_ab.
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(P, n * n);
  for (int b = 0; b < n; ++b) {
    for (int a = 0; a < n; ++a) {
      const int col = b * n + a;
      // (X A − A X) with X = e_a e_bᵀ: row a gets A(b, :), column b gets −A(:, a).
      Eigen::MatrixXd dA = Eigen::MatrixXd::Zero(n, n);
      dA.row(a) += A.row(b);
      dA.col(b) -= A.col(a);
      Eigen::MatrixXd dB = Eigen::MatrixXd::Zero(n, m);
      dB.row(a) = B.row(b);
      Eigen::MatrixXd dC = Eigen::MatrixXd::Zero(p, n);
      dC.col(b) = -C.col(a);
      M.block(0, col, n * n, 1) = Eigen::Map<const Eigen::VectorXd>(dA.data(), n * n);
      M.block(n * n, col, n * m, 1) = Eigen::Map<const Eigen::VectorXd>(dB.data(), n * m);
      M.block(n * n + n * m, col, p * n, 1) = Eigen::Map<const Eigen::VectorXd>(dC.data(), p * n);
    }
  }
  // The last P − n² left singular vectors are orthogonal to the tangent space (for a minimal
  // realization M has full column rank n²).
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeFullU);
  return svd.matrixU().rightCols(s.tangent_size());
}

namespace {

// The DDLC chart of the solve: z(δ) = z_c + Q (δ − δ_c) with Q = SimilarityComplementBasis at
// the centre z_c = z(δ_c), and Q's rows regrouped for the sensitivity recursion (state_drive,
// output_drive). Ceres holds δ; the chart is re-centred at the point of every
// Jacobian evaluation (MimoCost::Evaluate), with its origin δ_c at the δ Ceres holds there, so
// the point, its cost and Ceres' state are unchanged while the linearization and every trial step
// from it, z + Q(z) Δ, are those of a chart centred at the current iterate: the DDLC rule.
struct Chart {
  Eigen::VectorXd centre, origin;
  Eigen::MatrixXd basis;  // ambient x tangent
  // How the state and the output move along δ per unit of [x; u]: column j < n of state_drive
  // is ∂A(:, j)/∂δ and column n + k is ∂B(:, k)/∂δ, each an n x T row-major block flattened;
  // output_drive likewise with ∂C(:, j)/∂δ and ∂D(:, k)/∂δ (p x T; zero without D). One
  // matrix-vector product per sample then gives Σ_j x_j ∂A(:, j)/∂δ + Σ_k u_k ∂B(:, k)/∂δ.
  Eigen::MatrixXd state_drive, output_drive;

  void Centre(const MimoStructure& s, const Eigen::VectorXd& z, const Eigen::VectorXd& at) {
    centre = z;
    origin = at;
    basis = SimilarityComplementBasis(s, z.data());
    const int n = s.n, m = s.m, p = s.p, T = s.tangent_size();
    const int cB = n * n, cC = cB + n * m, cD = cC + p * n;
    state_drive.resize(static_cast<Eigen::Index>(n) * T, n + m);
    output_drive = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p) * T, n + m);
    const auto flatten = [&](int first_row, int rows, Eigen::MatrixXd* drive, int col) {
      Eigen::Map<RowMajorMatrix>(drive->col(col).data(), rows, T) =
          basis.middleRows(first_row, rows);
    };
    for (int j = 0; j < n; ++j) {
      flatten(j * n, n, &state_drive, j);
      flatten(cC + j * p, p, &output_drive, j);
    }
    for (int k = 0; k < m; ++k) {
      flatten(cB + k * n, n, &state_drive, n + k);
      if (s.fit_d) flatten(cD + k * p, p, &output_drive, n + k);
    }
  }
  Eigen::VectorXd At(const double* delta) const {
    return centre + basis * (Eigen::Map<const Eigen::VectorXd>(delta, basis.cols()) - origin);
  }
  // Re-centres at z(δ) unless δ is the origin already.
  void CentreAt(const MimoStructure& s, const double* delta) {
    const Eigen::Map<const Eigen::VectorXd> d(delta, basis.cols());
    if (d == origin) return;
    const Eigen::VectorXd z = At(delta);
    Centre(s, z, d);
  }
};

// Output error of one experiment, residual index t·p + o. Parameter blocks: the chart
// coordinates δ (tangent size) and x0 (n). The Jacobian is computed in the chart's coordinates
// directly: the state sensitivity S = ∂x/∂δ (n x T) follows
//     S⁺ = A S + Σ_j x_j ∂A(:, j)/∂δ + Σ_k u_k ∂B(:, k)/∂δ,
//     ∂ŷ/∂δ = C S + Σ_j x_j ∂C(:, j)/∂δ + Σ_k u_k ∂D(:, k)/∂δ
// (the sums one matrix-vector product each, Chart's drives), about 7·10³ flops per sample on
// identify_bench's 4x4 order-6 case, where the ambient sensitivities (n x P) projected by Ceres'
// manifold (a generic P x T product per residual row) took about 2·10⁴ and were a quarter of the
// fit's CPU time (perf record).
class MimoCost : public ceres::CostFunction {
 public:
  MimoCost(const MimoStructure& s, const MimoExperiment& e, Chart* chart)
      : s_(s), u_(e.u), y_(e.y), chart_(chart) {
    set_num_residuals(static_cast<int>(e.u.rows()) * s.p);
    mutable_parameter_block_sizes()->push_back(s.tangent_size());
    mutable_parameter_block_sizes()->push_back(s.n);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = s_.n, T = s_.tangent_size();
    if (jacobians != nullptr && jacobians[0] != nullptr) chart_->CentreAt(s_, parameters[0]);
    Eigen::MatrixXd A, B, C, D;
    const Eigen::VectorXd z = chart_->At(parameters[0]);
    UnpackMimo(s_, z.data(), &A, &B, &C, &D);
    // The stability constraint: refuse the point, Ceres shrinks the step.
    if (!(SpectralRadius(A) < kMaxMimoPoleRadius)) return false;
    const Eigen::Index N = u_.rows();
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(parameters[1], n), xn(n), yhat(s_.p);
    double* Jz = jacobians != nullptr ? jacobians[0] : nullptr;
    double* Jx = jacobians != nullptr ? jacobians[1] : nullptr;
    RowMajorMatrix S, Sn, Sx, Sxn;
    Eigen::VectorXd xu(n + s_.m);
    if (Jz != nullptr) {
      S = RowMajorMatrix::Zero(n, T);
      Sn.resize(n, T);
    }
    if (Jx != nullptr) Sx = RowMajorMatrix::Identity(n, n);
    for (Eigen::Index t = 0; t < N; ++t) {
      const auto ut = u_.row(t).transpose();
      yhat.noalias() = C * x;
      yhat.noalias() += D * ut;
      for (int o = 0; o < s_.p; ++o) residuals[t * s_.p + o] = yhat[o] - y_(t, o);
      if (Jz != nullptr) {
        xu << x, ut;
        TangentStep(A, C, xu, Jz + static_cast<size_t>(t) * s_.p * T, &S, &Sn);
      }
      if (Jx != nullptr) {
        Eigen::Map<RowMajorMatrix>(Jx + static_cast<size_t>(t) * s_.p * n, s_.p, n).noalias() =
            C * Sx;
        Sxn.noalias() = A * Sx;
        Sx.swap(Sxn);
      }
      xn.noalias() = A * x;
      xn.noalias() += B * ut;
      x.swap(xn);
    }
    return true;
  }

 private:
  // One sample of the sensitivity recursion: the Jacobian rows (p x T) at `jac`, S advanced;
  // xu = [x; u] (n + m).
  void TangentStep(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C, const Eigen::VectorXd& xu,
                   double* jac, RowMajorMatrix* S, RowMajorMatrix* Sn) const {
    const int T = s_.tangent_size();
    Eigen::Map<Eigen::VectorXd>(jac, static_cast<Eigen::Index>(s_.p) * T).noalias() =
        chart_->output_drive * xu;
    Eigen::Map<RowMajorMatrix>(jac, s_.p, T).noalias() += C * *S;
    Eigen::Map<Eigen::VectorXd>(Sn->data(), Sn->size()).noalias() = chart_->state_drive * xu;
    Sn->noalias() += A * *S;
    S->swap(*Sn);
  }

  MimoStructure s_;
  Eigen::Map<const Eigen::MatrixXd> u_, y_;
  Chart* chart_;  // shared by the experiments' costs (Ceres evaluates them on one thread)
};

// The start fits the structure (x0 one column per experiment) and is strictly stable:
// ComputationError otherwise, before Ceres sees anything.
void CheckRefineStart(const MimoStructure& s, const Eigen::MatrixXd& A0, int num_exp,
                      const Eigen::MatrixXd& x0_init) {
  VSDS_CHECK(x0_init.rows() == s.n && x0_init.cols() == num_exp, "RefineMimo: x0 shape");
  if (!(SpectralRadius(A0) < kMaxMimoPoleRadius)) {
    throw ComputationError("MIMO refinement: the start model is not stable");
  }
}

// The refinement's state: the experiments' cost functions on the chart coordinates `delta` and
// their initial states x0[e], and the chart they are evaluated in (the problem's blocks point
// into this, so it is built in place and never copied).
struct ChartProblem {
  Chart chart;
  Eigen::VectorXd delta;
  std::vector<Eigen::VectorXd> x0;
  ceres::Problem problem{Options()};
  std::vector<const MimoCost*> costs;  // one per experiment (owned by the problem)
  Eigen::Index total = 0;              // residuals

  // The chart centred at z with its origin at a δ of norm ‖z‖ (along z's own chart coordinates,
  // or the first axis): Ceres' parameter tolerance, ‖Δ‖ ≤ tol·(‖δ‖ + tol), then compares the
  // step with the size of the parameters, as it did when Ceres held z itself.
  ChartProblem(const MimoStructure& s, const Eigen::VectorXd& z,
               const std::vector<MimoExperiment>& experiments, const Eigen::MatrixXd& x0_init) {
    const Eigen::MatrixXd Q = SimilarityComplementBasis(s, z.data());
    delta = Q.transpose() * z;
    if (delta.norm() > 0) {
      delta *= z.norm() / delta.norm();
    } else {
      delta = Eigen::VectorXd::Unit(s.tangent_size(), 0) * z.norm();
    }
    chart.Centre(s, z, delta);
    for (size_t e = 0; e < experiments.size(); ++e) {
      x0.push_back(x0_init.col(static_cast<Eigen::Index>(e)));
    }
    for (size_t e = 0; e < experiments.size(); ++e) {
      auto* cost = new MimoCost(s, experiments[e], &chart);
      costs.push_back(cost);
      problem.AddResidualBlock(cost, nullptr, delta.data(), x0[e].data());
      total += experiments[e].u.rows() * s.p;
    }
  }
  static ceres::Problem::Options Options() {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    return po;
  }
  Eigen::VectorXd Point() const { return chart.At(delta.data()); }
};

// ½Σr² at the current point, from the cost functions themselves (summed block by block as Ceres
// sums them); +∞ when the point is refused or its simulation is not finite. Problem::Evaluate
// would build a whole evaluator with per-block Jacobian scratch for a cost-only call.
double CurrentCost(const ChartProblem& cp) {
  double cost = 0.0;
  std::vector<double> residuals;
  for (size_t e = 0; e < cp.costs.size(); ++e) {
    residuals.resize(static_cast<size_t>(cp.costs[e]->num_residuals()));
    const double* params[2] = {cp.delta.data(), cp.x0[e].data()};
    const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), cp.costs[e]->num_residuals());
    if (!cp.costs[e]->Evaluate(params, residuals.data(), nullptr) || !r.allFinite()) {
      return std::numeric_limits<double>::infinity();
    }
    cost += 0.5 * r.squaredNorm();
  }
  return cost;
}

// The solution and how the solver ended into *r; ComputationError when it is not usable.
void StoreSolution(const MimoStructure& s, const ChartProblem& cp,
                   const ceres::Solver::Summary& summary, MimoRefineResult* r) {
  const Eigen::VectorXd z = cp.Point();
  if (!summary.IsSolutionUsable() || !z.allFinite()) {
    throw ComputationError("MIMO output-error refinement failed: " + OneLine(summary.message));
  }
  UnpackMimo(s, z.data(), &r->A, &r->B, &r->C, &r->D);
  r->x0.resize(s.n, static_cast<Eigen::Index>(cp.x0.size()));
  for (size_t e = 0; e < cp.x0.size(); ++e) r->x0.col(static_cast<Eigen::Index>(e)) = cp.x0[e];
  r->final_cost = summary.final_cost;
  r->iterations = static_cast<int>(summary.iterations.size()) - 1;
  r->converged = summary.termination_type == ceres::CONVERGENCE;
  r->termination = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " +
                   OneLine(summary.message);
  r->ceres_brief_report = summary.BriefReport();
  r->ceres_full_report = summary.FullReport();
}

// Residuals and Jacobian blocks (δ, x0) of experiment e at the current point; false when the
// point is refused.
bool EvaluateExperiment(const ChartProblem& cp, int e, Eigen::VectorXd* res, RowMajorMatrix* Jd,
                        RowMajorMatrix* Jx) {
  const int rows = cp.costs[e]->num_residuals();
  res->resize(rows);
  Jd->resize(rows, cp.delta.size());
  Jx->resize(rows, cp.x0[e].size());
  double* jac[2] = {Jd->data(), Jx->data()};
  const double* params[2] = {cp.delta.data(), cp.x0[e].data()};
  return cp.costs[e]->Evaluate(params, res->data(), jac);
}

// Covariance of the identifiable coordinates: J = [J_δ | J_x0] in the chart centred at the
// optimum (the Jacobian evaluation centres it there), Σ = σ² (JᵀJ)⁻¹ with σ² = 2·cost / (residuals
// − parameters); the x0 blocks are marginalized by taking the δ block of the inverse. A
// rank-deficient Jacobian is reported, not thrown.
void MimoCovariance(const MimoStructure& s, const ChartProblem& cp, MimoRefineResult* r) {
  const int n = s.n, num_exp = static_cast<int>(cp.x0.size());
  const int T = s.tangent_size(), cols = T + n * num_exp;
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(cols, cols);
  bool ok = true;
  for (int e = 0; e < num_exp && ok; ++e) {
    const int rows = cp.costs[e]->num_residuals();
    Eigen::VectorXd res;
    RowMajorMatrix Jd, Jx;
    ok = EvaluateExperiment(cp, e, &res, &Jd, &Jx);
    Eigen::MatrixXd Je = Eigen::MatrixXd::Zero(rows, cols);
    Je.leftCols(T) = Jd;
    Je.middleCols(T + n * e, n) = Jx;
    JtJ.selfadjointView<Eigen::Lower>().rankUpdate(Je.transpose());
  }
  JtJ = JtJ.selfadjointView<Eigen::Lower>();
  Eigen::LLT<Eigen::MatrixXd> llt(JtJ);
  if (!ok || llt.info() != Eigen::Success) {
    r->covariance_message = "rank-deficient Jacobian: parameters not identifiable from these data";
    return;
  }
  const Eigen::MatrixXd inv = llt.solve(Eigen::MatrixXd::Identity(cols, cols));
  const double dof = std::max<double>(1.0, static_cast<double>(cp.total - r->num_parameters));
  r->tangent_covariance = inv.topLeftCorner(T, T) * (2.0 * r->final_cost / dof);
  r->tangent_basis = cp.chart.basis;
  r->covariance_ok = r->tangent_covariance.allFinite();
  r->covariance_message = r->covariance_ok ? "ok" : "non-finite covariance";
}

// The solver's options for `iterations` more iterations on a problem of `total` residuals.
ceres::Solver::Options MimoSolverOptions(const RefineOptions& options, int iterations,
                                         Eigen::Index total, int parameters) {
  ceres::Solver::Options so = SolverOptions(options, /*sparse=*/false, iterations, total);
  // Above kNormalEquationsWork = N·P (residuals times parameters) the normal equations replace
  // the dense QR: Ceres' QR copies the N x P Jacobian into a fresh augmented matrix and runs a
  // column-pivoting Householder QR (matrix-vector work, ~2·N·P² flops) for every trial step,
  // while JᵀJ is formed once per Jacobian as a rank update (~N·P², matrix-matrix work) and
  // factored at P x P. Measured on identify_bench's 4x4 order-6 case (N·P ≈ 1.1e6; perf stat
  // task-clock, alternating binaries on the shared machine): about a sixth less CPU time end to
  // end, the same fit. The squared condition number is harmless in DDLC coordinates, which are
  // well conditioned at every minimal model (Ceres also Jacobi-scales the columns). 1e6 keeps
  // every record of DaISy size (N·P ≈ 4e4 on the CD-player arm) on the QR, as before.
  constexpr double kNormalEquationsWork = 1e6;
  if (static_cast<double>(total) * parameters > kNormalEquationsWork)
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  return so;
}

}  // namespace

Eigen::MatrixXd SimulateMimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                             const Eigen::VectorXd& x0,
                             const Eigen::Ref<const Eigen::MatrixXd>& u) {
  const Eigen::Index N = u.rows();
  Eigen::MatrixXd y(N, C.rows());
  Eigen::VectorXd x = x0, xn(x0.size());
  for (Eigen::Index t = 0; t < N; ++t) {
    const auto ut = u.row(t).transpose();
    y.row(t) = (C * x + D * ut).transpose();
    xn.noalias() = A * x;
    xn.noalias() += B * ut;
    x.swap(xn);
  }
  return y;
}

std::vector<MimoLinearization> LinearizeMimo(const MimoStructure& s, const Eigen::MatrixXd& A,
                                             const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                                             const Eigen::MatrixXd& D,
                                             const std::vector<MimoExperiment>& experiments,
                                             const Eigen::MatrixXd& x0) {
  CheckRefineStart(s, A, static_cast<int>(experiments.size()), x0);
  const ChartProblem cp(s, PackMimo(s, A, B, C, D), experiments, x0);
  std::vector<MimoLinearization> r(experiments.size());
  for (size_t e = 0; e < experiments.size(); ++e) {
    RowMajorMatrix Jd, Jx;
    if (!EvaluateExperiment(cp, static_cast<int>(e), &r[e].residuals, &Jd, &Jx)) {
      throw ComputationError("MIMO linearization: the model is refused (not stable)");
    }
    r[e].d_delta = Jd;
    r[e].d_x0 = Jx;
  }
  return r;
}

MimoRefineResult RefineMimo(const MimoStructure& s, const Eigen::MatrixXd& A0,
                            const Eigen::MatrixXd& B0, const Eigen::MatrixXd& C0,
                            const Eigen::MatrixXd& D0,
                            const std::vector<MimoExperiment>& experiments,
                            const Eigen::MatrixXd& x0_init, const RefineOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(err);
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, google::GLOG_FATAL);
  FLAGS_logtostderr = false;
  const auto t0 = std::chrono::steady_clock::now();
  const int num_exp = static_cast<int>(experiments.size());
  CheckRefineStart(s, A0, num_exp, x0_init);
  MimoRefineResult r;
  ChartProblem cp(s, PackMimo(s, A0, B0, C0, D0), experiments, x0_init);
  r.num_residuals = static_cast<int>(cp.total);
  r.num_parameters = s.tangent_size() + s.n * num_exp;
  r.initial_cost = CurrentCost(cp);
  ceres::Solver::Summary summary;
  ceres::Solve(MimoSolverOptions(options, options.max_iterations, cp.total, r.num_parameters),
               &cp.problem, &summary);
  StoreSolution(s, cp, summary, &r);
  if (options.compute_covariance) {
    MimoCovariance(s, cp, &r);
  } else {
    r.covariance_message = "not requested";
  }
  r.seconds = SecondsSince(t0);
  return r;
}

}  // namespace vsds::identify
