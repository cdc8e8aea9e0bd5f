#include "identify/internal/mimo_refine.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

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

// DDLC: Plus(z, δ) = z + Q⊥(z) δ, re-centred at every point Ceres asks about. The basis of the
// most recent point is cached (Ceres asks for PlusJacobian and Plus at the same iterate).
class SimilarityComplementManifold : public ceres::Manifold {
 public:
  explicit SimilarityComplementManifold(const MimoStructure& s) : s_(s) {}
  int AmbientSize() const override { return s_.ambient_size(); }
  int TangentSize() const override { return s_.tangent_size(); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    const Eigen::MatrixXd& Q = Basis(x);
    Eigen::Map<Eigen::VectorXd>(x_plus_delta, AmbientSize()) =
        Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()) +
        Q * Eigen::Map<const Eigen::VectorXd>(delta, TangentSize());
    return true;
  }
  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<RowMajorMatrix>(jacobian, AmbientSize(), TangentSize()) = Basis(x);
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    const Eigen::MatrixXd& Q = Basis(x);
    Eigen::Map<Eigen::VectorXd>(y_minus_x, TangentSize()) =
        Q.transpose() * (Eigen::Map<const Eigen::VectorXd>(y, AmbientSize()) -
                         Eigen::Map<const Eigen::VectorXd>(x, AmbientSize()));
    return true;
  }
  bool MinusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<RowMajorMatrix>(jacobian, TangentSize(), AmbientSize()) = Basis(x).transpose();
    return true;
  }

 private:
  const Eigen::MatrixXd& Basis(const double* x) const {
    std::lock_guard<std::mutex> lock(mu_);
    const int P = s_.ambient_size();
    if (!(last_x_.size() == P && std::equal(x, x + P, last_x_.data()))) {
      last_x_ = Eigen::Map<const Eigen::VectorXd>(x, P);
      basis_ = SimilarityComplementBasis(s_, x);
    }
    return basis_;
  }
  MimoStructure s_;
  mutable std::mutex mu_;
  mutable Eigen::VectorXd last_x_;
  mutable Eigen::MatrixXd basis_;
};

// Output error of one experiment, residual index t·p + o. Parameter blocks: z (ambient), x0 (n).
class MimoCost : public ceres::CostFunction {
 public:
  MimoCost(const MimoStructure& s, const MimoExperiment& e) : s_(s), u_(e.u), y_(e.y) {
    set_num_residuals(static_cast<int>(e.u.rows()) * s.p);
    mutable_parameter_block_sizes()->push_back(s.ambient_size());
    mutable_parameter_block_sizes()->push_back(s.n);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = s_.n, m = s_.m, p = s_.p, P = s_.ambient_size();
    Eigen::MatrixXd A, B, C, D;
    UnpackMimo(s_, parameters[0], &A, &B, &C, &D);
    // The stability constraint: refuse the point, Ceres shrinks the step.
    if (!(SpectralRadius(A) < kMaxMimoPoleRadius)) return false;
    const Eigen::Index N = u_.rows();
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(parameters[1], n), xn(n);
    double* Jz = jacobians != nullptr ? jacobians[0] : nullptr;
    double* Jx = jacobians != nullptr ? jacobians[1] : nullptr;
    // Sensitivity of x to the (A, B) entries (C and D do not move the state): n x (n² + n·m).
    const int Pab = n * n + n * m;
    Eigen::MatrixXd S, Sn, Sx, Sxn, CS;
    if (Jz != nullptr) {
      S = Eigen::MatrixXd::Zero(n, Pab);
      Sn.resize(n, Pab);
      CS.resize(p, Pab);
    }
    if (Jx != nullptr) {
      Sx = Eigen::MatrixXd::Identity(n, n);
      Sxn.resize(n, n);
    }
    Eigen::VectorXd yhat(p);
    const int cC = n * n + n * m, cD = cC + p * n;
    for (Eigen::Index t = 0; t < N; ++t) {
      const auto ut = u_.row(t).transpose();
      yhat.noalias() = C * x;
      yhat.noalias() += D * ut;
      for (int o = 0; o < p; ++o) residuals[t * p + o] = yhat[o] - y_(t, o);
      if (Jz != nullptr) {
        Eigen::Map<RowMajorMatrix> J(Jz + static_cast<size_t>(t) * p * P, p, P);
        CS.noalias() = C * S;
        J.leftCols(Pab) = CS;
        J.rightCols(P - Pab).setZero();
        for (int j = 0; j < n; ++j) {
          for (int o = 0; o < p; ++o) J(o, cC + j * p + o) = x[j];
        }
        if (s_.fit_d) {
          for (int k = 0; k < m; ++k) {
            for (int o = 0; o < p; ++o) J(o, cD + k * p + o) = ut[k];
          }
        }
        Sn.noalias() = A * S;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) Sn(i, j * n + i) += x[j];  // ∂/∂A(i, j)
        }
        for (int k = 0; k < m; ++k) {
          for (int i = 0; i < n; ++i) Sn(i, n * n + k * n + i) += ut[k];  // ∂/∂B(i, k)
        }
        S.swap(Sn);
      }
      if (Jx != nullptr) {
        Eigen::Map<RowMajorMatrix>(Jx + static_cast<size_t>(t) * p * n, p, n) = C * Sx;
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
  MimoStructure s_;
  Eigen::Map<const Eigen::MatrixXd> u_, y_;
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

// One residual block per experiment on the shared parameters z (with the DDLC manifold) and the
// experiment's initial state x0[e] (sized and filled here from x0_init). *costs views the blocks
// (the problem owns them). Returns the number of residuals.
Eigen::Index AddMimoResiduals(const MimoStructure& s,
                              const std::vector<MimoExperiment>& experiments,
                              const Eigen::MatrixXd& x0_init, Eigen::VectorXd* z,
                              std::vector<Eigen::VectorXd>* x0, ceres::Problem* problem,
                              std::vector<const MimoCost*>* costs) {
  Eigen::Index total = 0;
  x0->resize(experiments.size());
  for (size_t e = 0; e < experiments.size(); ++e) {
    (*x0)[e] = x0_init.col(static_cast<Eigen::Index>(e));
    auto* cost = new MimoCost(s, experiments[e]);
    costs->push_back(cost);
    problem->AddResidualBlock(cost, nullptr, z->data(), (*x0)[e].data());
    total += experiments[e].u.rows() * s.p;
  }
  problem->SetManifold(z->data(), new SimilarityComplementManifold(s));
  return total;
}

// ½Σr² at the start, from the cost functions themselves into one reused residual buffer, summed
// block by block as Ceres sums it (0.5·squaredNorm per block, in block order): the same number as
// Problem::Evaluate, which instead builds a whole evaluator whose per-block Jacobian scratch
// (residuals x ambient size, 16 MB on identify_bench's 4x4 order-6 record) is allocated and zeroed
// for a cost-only call; on the multi-start 4x4 fit that scratch was a third of all page faults.
// A refused point (non-finite residuals) is left to Problem::Evaluate, as before.
double StartCost(const Eigen::VectorXd& z, const std::vector<Eigen::VectorXd>& x0,
                 const std::vector<const MimoCost*>& costs, ceres::Problem* problem) {
  double cost = 0.0;
  std::vector<double> residuals;
  for (size_t e = 0; e < costs.size(); ++e) {
    residuals.resize(static_cast<size_t>(costs[e]->num_residuals()));
    const double* params[2] = {z.data(), x0[e].data()};
    const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), costs[e]->num_residuals());
    if (!costs[e]->Evaluate(params, residuals.data(), nullptr) || !r.allFinite()) {
      double ceres_cost = 0.0;
      problem->Evaluate(ceres::Problem::EvaluateOptions(), &ceres_cost, nullptr, nullptr, nullptr);
      return ceres_cost;
    }
    cost += 0.5 * r.squaredNorm();
  }
  return cost;
}

// The solution and how the solver ended into *r; ComputationError when it is not usable.
void StoreSolution(const MimoStructure& s, const Eigen::VectorXd& z,
                   const std::vector<Eigen::VectorXd>& x0, const ceres::Solver::Summary& summary,
                   MimoRefineResult* r) {
  if (!summary.IsSolutionUsable() || !z.allFinite()) {
    throw ComputationError("MIMO output-error refinement failed: " + OneLine(summary.message));
  }
  UnpackMimo(s, z.data(), &r->A, &r->B, &r->C, &r->D);
  r->x0.resize(s.n, static_cast<Eigen::Index>(x0.size()));
  for (size_t e = 0; e < x0.size(); ++e) r->x0.col(static_cast<Eigen::Index>(e)) = x0[e];
  r->final_cost = summary.final_cost;
  r->iterations = static_cast<int>(summary.iterations.size()) - 1;
  r->converged = summary.termination_type == ceres::CONVERGENCE;
  r->termination = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " +
                   OneLine(summary.message);
  r->ceres_brief_report = summary.BriefReport();
  r->ceres_full_report = summary.FullReport();
}

// Covariance of the identifiable coordinates: J = [J_z Q⊥ | J_x0] at the optimum,
// Σ = σ² (JᵀJ)⁻¹ with σ² = 2·cost / (residuals − parameters); the x0 blocks are marginalized by
// taking the δ block of the inverse. A rank-deficient Jacobian is reported, not thrown.
void MimoCovariance(const MimoStructure& s, const Eigen::VectorXd& z,
                    const std::vector<Eigen::VectorXd>& x0,
                    const std::vector<const MimoCost*>& costs, Eigen::Index total,
                    MimoRefineResult* r) {
  const int n = s.n, num_exp = static_cast<int>(x0.size());
  const Eigen::MatrixXd Q = SimilarityComplementBasis(s, z.data());
  const int T = s.tangent_size(), P = s.ambient_size();
  const int cols = T + n * num_exp;
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(cols, cols);
  bool ok = true;
  for (int e = 0; e < num_exp && ok; ++e) {
    const int rows = costs[e]->num_residuals();
    std::vector<double> res(rows);
    RowMajorMatrix Jz(rows, P), Jx(rows, n);
    double* jac[2] = {Jz.data(), Jx.data()};
    const double* params[2] = {z.data(), x0[e].data()};
    ok = costs[e]->Evaluate(params, res.data(), jac);
    Eigen::MatrixXd Je = Eigen::MatrixXd::Zero(rows, cols);
    Je.leftCols(T) = Jz * Q;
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
  const double dof = std::max<double>(1.0, static_cast<double>(total - r->num_parameters));
  r->tangent_covariance = inv.topLeftCorner(T, T) * (2.0 * r->final_cost / dof);
  r->tangent_basis = Q;
  r->covariance_ok = r->tangent_covariance.allFinite();
  r->covariance_message = r->covariance_ok ? "ok" : "non-finite covariance";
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
  Eigen::VectorXd z = PackMimo(s, A0, B0, C0, D0);
  std::vector<Eigen::VectorXd> x0;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<const MimoCost*> costs;
  const Eigen::Index total = AddMimoResiduals(s, experiments, x0_init, &z, &x0, &problem, &costs);
  r.num_residuals = static_cast<int>(total);
  r.num_parameters = s.tangent_size() + s.n * num_exp;
  r.initial_cost = StartCost(z, x0, costs, &problem);
  ceres::Solver::Summary summary;
  ceres::Solver::Options so =
      SolverOptions(options, /*sparse=*/false, options.max_iterations, total);
  // Above kNormalEquationsWork = N·P (residuals times parameters) the normal equations replace
  // the dense QR: Ceres' QR copies the N x P Jacobian into a fresh augmented matrix and runs a
  // column-pivoting Householder QR (matrix-vector work, ~2·N·P² flops) for every trial step, while
  // JᵀJ is formed once per Jacobian as a rank update (~N·P², matrix-matrix work) and factored at
  // P x P. Measured on identify_bench's 4x4 order-6 case (N·P ≈ 1.1e6; perf stat task-clock,
  // alternating binaries on the shared machine): about a sixth less CPU time end to end, the same
  // fit. The squared condition number is harmless in DDLC coordinates, which are well conditioned
  // at every minimal model (Ceres also Jacobi-scales the columns). 1e6 keeps every record of
  // DaISy size (N·P ≈ 4e4 on the CD-player arm) on the QR, as before.
  constexpr double kNormalEquationsWork = 1e6;
  if (static_cast<double>(total) * r.num_parameters > kNormalEquationsWork)
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  ceres::Solve(so, &problem, &summary);
  StoreSolution(s, z, x0, summary, &r);
  if (options.compute_covariance) {
    MimoCovariance(s, z, x0, costs, total, &r);
  } else {
    r.covariance_message = "not requested";
  }
  r.seconds = SecondsSince(t0);
  return r;
}

}  // namespace vsds::identify
