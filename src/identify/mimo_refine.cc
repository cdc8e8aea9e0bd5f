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

// Columns [k0, k0 + W) of row i of SensitivityRows' result, summed in registers over every term
// (each entry's sum runs over the drive terms c, then over j, in order) and stored once.
template <int W>
void SensitivityChunk(int i, int k0, int rows, int len, const double* drive, Eigen::Index stride,
                      int terms, const double* w, const double* M, int cols, const double* S,
                      double* row) {
  double acc[W] = {};
  for (int c = 0; c < terms; ++c) {
    const double a = w[c];
    const double* src = drive + c * stride + i * len + k0;
    for (int k = 0; k < W; ++k) acc[k] += a * src[k];
  }
  for (int j = 0; j < cols; ++j) {
    const double a = M[j * rows + i];
    const double* src = S + j * len + k0;
    for (int k = 0; k < W; ++k) acc[k] += a * src[k];
  }
  for (int k = 0; k < W; ++k) row[k0 + k] = acc[k];
}

// rows x len block at dst (row i at dst + i·dst_stride) = Σ_c w[c]·(block c of `drive`) +
// Σ_j M(i, j)·S(j, :) for each row i: the state or output sensitivity of one sample,
// S⁺ = M S + drive(w). `drive` holds `terms` column-major columns of rows·len entries (Chart's
// drives: row i of block c at c·stride + i·len), M is rows x cols column-major, S cols x len
// row-major. Eight columns at a time are summed in registers: through memory every term was a
// load and a store of the row.
void SensitivityRows(int rows, int len, const double* drive, Eigen::Index stride, int terms,
                     const double* w, const double* M, int cols, const double* S, double* dst,
                     Eigen::Index dst_stride) {
  constexpr int kChunk = 8;
  for (int i = 0; i < rows; ++i) {
    double* row = dst + i * dst_stride;
    int k0 = 0;
    for (; k0 + kChunk <= len; k0 += kChunk) {
      SensitivityChunk<kChunk>(i, k0, rows, len, drive, stride, terms, w, M, cols, S, row);
    }
    for (; k0 < len; ++k0) {
      SensitivityChunk<1>(i, k0, rows, len, drive, stride, terms, w, M, cols, S, row);
    }
  }
}

// Above this N·P (residuals times parameters) the normal equations replace the dense QR: Ceres'
// QR copies the N x P Jacobian into a fresh augmented matrix and runs a column-pivoting
// Householder QR (matrix-vector work, ~2·N·P² flops) for every trial step, while JᵀJ is formed
// once per Jacobian as a rank update (~N·P², matrix-matrix work) and factored at P x P. Measured
// on identify_bench's 4x4 order-6 case (N·P ≈ 1.1e6; perf stat task-clock, alternating binaries
// on the shared machine): about a sixth less CPU time end to end, the same fit. The squared
// condition number is harmless in DDLC coordinates, which are well conditioned at every minimal
// model (Ceres also Jacobi-scales the columns). 1e6 keeps every record of DaISy size (N·P ≈ 4e4
// on the CD-player arm) on the QR, as before. Above it the problem Ceres sees is the compressed
// one (MimoCost), whose Jacobian is the Cholesky factor of JᵀJ.
constexpr double kNormalEquationsWork = 1e6;
bool UseNormalEquations(Eigen::Index residuals, int parameters) {
  return static_cast<double>(residuals) * parameters > kNormalEquationsWork;
}

// Where one evaluation writes the rows of sample t (p rows each, local index t − first of the
// current chunk): residuals, ∂r/∂δ (T columns) and ∂r/∂x0 (n columns), each with its row stride;
// a null Jacobian is not computed.
struct MimoRows {
  double* r;
  Eigen::Index r_stride;
  double* jz;
  Eigen::Index jz_stride;
  double* jx;
  Eigen::Index jx_stride;
};

// Output error of one experiment, residual index t·p + o. Parameter blocks: the chart
// coordinates δ (tangent size) and x0 (n). The Jacobian is computed in the chart's coordinates
// directly: the state sensitivity S = ∂x/∂δ (n x T) follows
//     S⁺ = A S + Σ_j x_j ∂A(:, j)/∂δ + Σ_k u_k ∂B(:, k)/∂δ,
//     ∂ŷ/∂δ = C S + Σ_j x_j ∂C(:, j)/∂δ + Σ_k u_k ∂D(:, k)/∂δ
// (Chart's drives), about 7·10³ multiply-adds per sample on identify_bench's 4x4 order-6 case,
// where the ambient sensitivities (n x P) projected by Ceres' manifold (a generic P x T product
// per residual row) took about 2·10⁴ and were a quarter of the fit's CPU time (perf record). Every
// product is a sum of contiguous rows scaled by one number (SensitivityRows).
//
// Compressed (long records, `compressed`): the block's residuals are W = T + n + 1 numbers
// r̃ = [q; ρ] with Jacobian J̃ = [R; 0], where RᵀR = JᵀJ (R = Cholesky factor), Rᵀq = Jᵀr and
// ρ² = rᵀr − qᵀq, from the normal matrix of [J r] summed over chunks of samples
// (AugmentedNormalMatrix): the same cost ½‖r̃‖² = ½‖r‖², gradient J̃ᵀr̃ = Jᵀr, normal equations
// J̃ᵀJ̃ = JᵀJ and column norms ‖J̃e_k‖ = ‖Je_k‖ (Ceres' Jacobi scaling), and the same model cost
// ‖r̃ + J̃δ‖² = ‖r + Jδ‖² of every trial step: every number the Levenberg-Marquardt iteration
// uses is the full problem's, in exact arithmetic. A residual-only evaluation (a trial point)
// returns [0, …, 0, ‖r‖]. Ceres then never holds the N·p x (T + n) Jacobian: on identify_bench's
// 4x4 case its copies, validity checks, scaling and JᵀJ per iteration cost more than the
// sensitivities themselves. Used where the normal equations were solved anyway
// (MimoSolverOptions' kNormalEquationsWork), so the condition number squared is no change.
class MimoCost : public ceres::CostFunction {
 public:
  MimoCost(const MimoStructure& s, const MimoExperiment& e, Chart* chart, bool compressed)
      : s_(s), u_(e.u), y_(e.y), chart_(chart), compressed_(compressed) {
    const int W = s.tangent_size() + s.n + 1;
    set_num_residuals(compressed ? W : static_cast<int>(e.u.rows()) * s.p);
    mutable_parameter_block_sizes()->push_back(s.tangent_size());
    mutable_parameter_block_sizes()->push_back(s.n);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int T = s_.tangent_size(), n = s_.n;
    if (jacobians != nullptr && jacobians[0] != nullptr) chart_->CentreAt(s_, parameters[0]);
    if (!compressed_) {
      const MimoRows rows{residuals,
                          1,
                          jacobians != nullptr ? jacobians[0] : nullptr,
                          T,
                          jacobians != nullptr ? jacobians[1] : nullptr,
                          n};
      return Run(parameters, u_.rows(), rows, [](Eigen::Index) {});
    }
    const int W = T + n + 1;
    if (jacobians == nullptr) {
      double rr = 0.0;
      if (!SquaredResidual(parameters, &rr)) return false;
      std::fill(residuals, residuals + W, 0.0);
      residuals[W - 1] = std::sqrt(rr);
      return true;
    }
    Eigen::MatrixXd G;
    if (!AugmentedNormalMatrix(parameters, &G)) return false;
    return Compress(G, residuals, jacobians);
  }

  // G = Σ_t [J_t r_t]ᵀ[J_t r_t] ((T + n + 1) square; J_t = [∂r_t/∂δ ∂r_t/∂x0], the p rows of
  // sample t) at the parameters, in the chart centred there; false for a refused point. Summed
  // over chunks of kNormalChunk samples as rank updates (matrix-matrix work), the Jacobian never
  // stored whole.
  bool AugmentedNormalMatrix(double const* const* parameters, Eigen::MatrixXd* G) const {
    const int T = s_.tangent_size(), n = s_.n, p = s_.p, W = T + n + 1;
    chart_->CentreAt(s_, parameters[0]);
    const Eigen::Index chunk = std::min<Eigen::Index>(kNormalChunk, u_.rows());
    RowMajorMatrix rows(chunk * p, W);
    *G = Eigen::MatrixXd::Zero(W, W);
    const MimoRows out{rows.data() + T + n, W, rows.data(), W, rows.data() + T, W};
    const bool ok = Run(parameters, chunk, out, [&](Eigen::Index count) {
      G->selfadjointView<Eigen::Lower>().rankUpdate(rows.topRows(count * p).transpose());
    });
    *G = G->selfadjointView<Eigen::Lower>();
    return ok && G->allFinite();
  }

 private:
  static constexpr Eigen::Index kNormalChunk = 256;  // samples per rank update (≤ 0.5 MB rows)

  // The model at the parameters (A, B, C, D), false when it is refused: the stability
  // constraint (Ceres then shrinks the step).
  bool Model(double const* const* parameters, Eigen::MatrixXd* A, Eigen::MatrixXd* B,
             Eigen::MatrixXd* C, Eigen::MatrixXd* D) const {
    const Eigen::VectorXd z = chart_->At(parameters[0]);
    UnpackMimo(s_, z.data(), A, B, C, D);
    return SpectralRadius(*A) < kMaxMimoPoleRadius;
  }

  // rᵀr at the parameters (the simulation alone).
  bool SquaredResidual(double const* const* parameters, double* rr) const {
    const Eigen::Index chunk = std::min<Eigen::Index>(kNormalChunk, u_.rows());
    std::vector<double> r(static_cast<size_t>(chunk * s_.p));
    *rr = 0.0;
    const MimoRows out{r.data(), 1, nullptr, 0, nullptr, 0};
    const bool ok = Run(parameters, chunk, out, [&](Eigen::Index count) {
      for (Eigen::Index i = 0; i < count * s_.p; ++i) *rr += r[i] * r[i];
    });
    return ok && std::isfinite(*rr);
  }

  // The compressed block from G (see the class comment): R from the Cholesky factor of G's JᵀJ
  // block, or, when that is not positive definite, from its eigendecomposition
  // (R = Λ^½ Vᵀ, q = Λ^-½ Vᵀ Jᵀr on the positive eigenvalues); residuals [q; ρ] and J̃ = [R; 0]
  // split into the δ and x0 blocks (row-major).
  bool Compress(const Eigen::MatrixXd& G, double* residuals, double** jacobians) const {
    const int T = s_.tangent_size(), n = s_.n, K = T + n, W = K + 1;
    const Eigen::MatrixXd JtJ = G.topLeftCorner(K, K);
    const Eigen::VectorXd Jtr = G.col(K).head(K);
    Eigen::MatrixXd R(K, K);
    Eigen::VectorXd q(K);
    const Eigen::LLT<Eigen::MatrixXd> llt(JtJ);
    if (llt.info() == Eigen::Success) {
      R = llt.matrixU();
      q = llt.matrixL().solve(Jtr);
    } else {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(JtJ);
      if (es.info() != Eigen::Success) return false;
      const Eigen::VectorXd lambda = es.eigenvalues().cwiseMax(0.0);
      const Eigen::VectorXd vr = es.eigenvectors().transpose() * Jtr;
      for (int k = 0; k < K; ++k) {
        const double root = std::sqrt(lambda[k]);
        R.row(k) = root * es.eigenvectors().col(k).transpose();
        q[k] = root > 0 ? vr[k] / root : 0.0;
      }
    }
    Eigen::Map<Eigen::VectorXd>(residuals, K) = q;
    residuals[K] = std::sqrt(std::max(G(K, K) - q.squaredNorm(), 0.0));
    if (jacobians[0] != nullptr) {
      Eigen::Map<RowMajorMatrix> jz(jacobians[0], W, T);
      jz.topRows(K) = R.leftCols(T);
      jz.row(K).setZero();
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<RowMajorMatrix> jx(jacobians[1], W, n);
      jx.topRows(K) = R.rightCols(n);
      jx.row(K).setZero();
    }
    return Eigen::Map<const Eigen::VectorXd>(residuals, W).allFinite() && R.allFinite();
  }

  // The simulation and the sensitivities the rows ask for, sample by sample, the rows of sample t
  // written at local index t mod chunk; consume(count) after every `chunk` samples and at the end.
  // False when the point is refused.
  template <typename Consume>
  bool Run(double const* const* parameters, Eigen::Index chunk, const MimoRows& out,
           Consume consume) const {
    const int n = s_.n, m = s_.m, p = s_.p, T = s_.tangent_size();
    Eigen::MatrixXd A, B, C, D;
    if (!Model(parameters, &A, &B, &C, &D)) return false;
    // [A B] and [C D] (column-major): x⁺ = [A B] [x; u], ŷ = [C D] [x; u].
    Eigen::MatrixXd AB(n, n + m), CD(p, n + m);
    AB << A, B;
    CD << C, D;
    const Eigen::Index N = u_.rows();
    // Double buffers of S (n x T) and Sx (n x n), row-major; xu = [x; u].
    std::vector<double> S, Sn, Sx, Sxn;
    if (out.jz != nullptr) {
      S.assign(static_cast<size_t>(n) * T, 0.0);
      Sn.resize(S.size());
    }
    if (out.jx != nullptr) {
      Sx.assign(static_cast<size_t>(n) * n, 0.0);
      for (int i = 0; i < n; ++i) Sx[i * n + i] = 1.0;
      Sxn.resize(Sx.size());
    }
    std::vector<double> xu(n + m), xn(n);
    for (int i = 0; i < n; ++i) xu[i] = parameters[1][i];
    // Without D the output drive's input columns are zero: they are skipped.
    const int output_terms = s_.fit_d ? n + m : n;
    const Chart& ch = *chart_;
    Eigen::Index local = 0;
    for (Eigen::Index t = 0; t < N; ++t) {
      for (int k = 0; k < m; ++k) xu[n + k] = u_(t, k);
      const Eigen::Index row = local * p;
      // ŷ = [C D] xu, and the residuals.
      for (int o = 0; o < p; ++o) {
        double v = 0.0;
        for (int c = 0; c < n + m; ++c) v += CD(o, c) * xu[c];
        out.r[(row + o) * out.r_stride] = v - y_(t, o);
      }
      if (out.jz != nullptr) {
        SensitivityRows(p, T, ch.output_drive.data(), ch.output_drive.rows(), output_terms,
                        xu.data(), C.data(), n, S.data(), out.jz + row * out.jz_stride,
                        out.jz_stride);
        SensitivityRows(n, T, ch.state_drive.data(), ch.state_drive.rows(), n + m, xu.data(),
                        A.data(), n, S.data(), Sn.data(), T);
        S.swap(Sn);
      }
      if (out.jx != nullptr) {
        SensitivityRows(p, n, nullptr, 0, 0, nullptr, C.data(), n, Sx.data(),
                        out.jx + row * out.jx_stride, out.jx_stride);
        SensitivityRows(n, n, nullptr, 0, 0, nullptr, A.data(), n, Sx.data(), Sxn.data(), n);
        Sx.swap(Sxn);
      }
      for (int i = 0; i < n; ++i) {
        double v = 0.0;
        for (int c = 0; c < n + m; ++c) v += AB(i, c) * xu[c];
        xn[i] = v;
      }
      std::copy(xn.begin(), xn.end(), xu.begin());
      if (++local == chunk || t + 1 == N) {
        consume(local);
        local = 0;
      }
    }
    return true;
  }

  MimoStructure s_;
  Eigen::Map<const Eigen::MatrixXd> u_, y_;
  Chart* chart_;  // shared by the experiments' costs (Ceres evaluates them on one thread)
  bool compressed_;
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
  Eigen::Index total = 0;              // residuals of the full problem
  bool compressed = false;             // Ceres sees the compressed blocks (MimoCost)

  // The chart centred at z with its origin at a δ of norm ‖z‖ (along z's own chart coordinates,
  // or the first axis): Ceres' parameter tolerance, ‖Δ‖ ≤ tol·(‖δ‖ + tol), then compares the
  // step with the size of the parameters, as it did when Ceres held z itself.
  ChartProblem(const MimoStructure& s, const Eigen::VectorXd& z,
               const std::vector<MimoExperiment>& experiments, const Eigen::MatrixXd& x0_init,
               MimoResiduals residuals) {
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
    for (const auto& e : experiments) total += e.u.rows() * s.p;
    compressed = residuals == MimoResiduals::kCompressed ||
                 (residuals == MimoResiduals::kAuto && UseNormalEquations(total, parameters(s)));
    for (size_t e = 0; e < experiments.size(); ++e) {
      auto* cost = new MimoCost(s, experiments[e], &chart, compressed);
      costs.push_back(cost);
      problem.AddResidualBlock(cost, nullptr, delta.data(), x0[e].data());
    }
  }
  int parameters(const MimoStructure& s) const {
    return s.tangent_size() + s.n * static_cast<int>(x0.size());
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
    const double* params[2] = {cp.delta.data(), cp.x0[e].data()};
    Eigen::MatrixXd G;
    ok = cp.costs[e]->AugmentedNormalMatrix(params, &G);
    const int xe = T + n * e;
    JtJ.topLeftCorner(T, T) += G.topLeftCorner(T, T);
    JtJ.block(xe, 0, n, T) = G.block(T, 0, n, T);
    JtJ.block(0, xe, T, n) = G.block(0, T, T, n);
    JtJ.block(xe, xe, n, n) = G.block(T, T, n, n);
  }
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

// The solver's options for `iterations` more iterations on the problem: the compressed blocks by
// Ceres' dense QR (of R: the normal equations' factor), the full ones by the normal equations
// above kNormalEquationsWork and by the dense QR of the Jacobian below it (SolverOptions).
ceres::Solver::Options MimoSolverOptions(const RefineOptions& options, int iterations,
                                         const ChartProblem& cp, int parameters) {
  ceres::Solver::Options so = SolverOptions(options, /*sparse=*/false, iterations, cp.total);
  if (cp.compressed) {
    so.linear_solver_type = ceres::DENSE_QR;
  } else if (UseNormalEquations(cp.total, parameters)) {
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  }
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
  // The full residuals (the score test's linearization is of every sample, never compressed).
  const ChartProblem cp(s, PackMimo(s, A, B, C, D), experiments, x0, MimoResiduals::kFull);
  std::vector<MimoLinearization> r(experiments.size());
  for (size_t e = 0; e < experiments.size(); ++e) {
    const int rows = cp.costs[e]->num_residuals();
    RowMajorMatrix Jd(rows, s.tangent_size()), Jx(rows, s.n);
    r[e].residuals.resize(rows);
    double* jac[2] = {Jd.data(), Jx.data()};
    const double* params[2] = {cp.delta.data(), cp.x0[e].data()};
    if (!cp.costs[e]->Evaluate(params, r[e].residuals.data(), jac)) {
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
                            const Eigen::MatrixXd& x0_init, const RefineOptions& options,
                            MimoResiduals residuals) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(err);
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, google::GLOG_FATAL);
  FLAGS_logtostderr = false;
  const auto t0 = std::chrono::steady_clock::now();
  const int num_exp = static_cast<int>(experiments.size());
  CheckRefineStart(s, A0, num_exp, x0_init);
  MimoRefineResult r;
  ChartProblem cp(s, PackMimo(s, A0, B0, C0, D0), experiments, x0_init, residuals);
  r.num_residuals = static_cast<int>(cp.total);
  r.num_parameters = s.tangent_size() + s.n * num_exp;
  r.initial_cost = CurrentCost(cp);
  ceres::Solver::Summary summary;
  ceres::Solve(MimoSolverOptions(options, options.max_iterations, cp, r.num_parameters),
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
