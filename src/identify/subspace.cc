#include "identify/subspace.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "common/error.h"

namespace vsds::identify {

bool SubspaceOptions::IsValid(std::string* error) const {
  if (block_rows < 0 || block_rows == 1) {
    if (error) *error = "subspace block rows must be 0 (automatic) or >= 2";
    return false;
  }
  if (gram_threshold_columns < 1) {
    if (error) *error = "gram_threshold_columns must be positive";
    return false;
  }
  return true;
}

// The Hankel data matrix H = [U_f; U_p; Y_p; Y_f] (block row i of U_f holds u_{k+s+i}, m rows;
// of U_p u_{k+i}; of Y_p y_{k+i}, p rows; of Y_f y_{k+s+i}), its lower-triangular factor H = L Qᵀ,
// and the left singular vectors of the weighted subspace that estimates Γ_s.
struct HankelFactor {
  int s = 0, m = 0, p = 0;
  Eigen::Index cols = 0;
  Eigen::MatrixXd L;
  bool used_gram = false;
  Eigen::MatrixXd U;  // s·p x s·p left singular vectors (Γ = U(:, 1:n))
  Eigen::VectorXd singular_values;
};

struct SubspaceFactorCache::Entry {
  int gram_threshold_columns = 0;
  AcWeighting weighting = AcWeighting::kMoesp;
  bool has_svd = true;  // false: the factor's L only (SeedWithScaledOutputs), U to be computed
  HankelFactor factor;
};

SubspaceFactorCache::SubspaceFactorCache() = default;
SubspaceFactorCache::~SubspaceFactorCache() = default;

void SubspaceFactorCache::SeedWithScaledOutputs(const SubspaceFactorCache& source,
                                                const Eigen::VectorXd& output_scale) {
  VSDS_CHECK(records_.empty() && entries_.empty(), "SeedWithScaledOutputs: the cache is in use");
  for (const auto& e : source.entries_) {
    bool seen = false;  // one factor per block-row count (the weightings share it)
    for (const auto& mine : entries_) {
      seen = seen || (mine->factor.s == e->factor.s &&
                      mine->gram_threshold_columns == e->gram_threshold_columns);
    }
    if (seen) continue;
    const HankelFactor& f = e->factor;
    VSDS_CHECK(output_scale.size() == f.p, "SeedWithScaledOutputs: one scale per output");
    auto scaled = std::make_unique<Entry>(*e);
    scaled->has_svd = false;
    scaled->factor.U.resize(0, 0);
    scaled->factor.singular_values.resize(0);
    const Eigen::Index yp = 2 * f.s * f.m;  // Y_p, then Y_f: 2s block rows of p outputs
    for (Eigen::Index i = 0; i < 2 * f.s; ++i) {
      for (int o = 0; o < f.p; ++o) scaled->factor.L.row(yp + i * f.p + o) *= output_scale[o];
    }
    entries_.push_back(std::move(scaled));
  }
}

std::vector<std::unique_ptr<SubspaceFactorCache::Entry>>* SubspaceFactorCache::EntriesFor(
    const std::vector<MimoExperiment>& experiments) {
  std::vector<std::pair<const double*, Eigen::Index>> records;
  for (const auto& e : experiments) {
    records.emplace_back(e.u.data(), e.u.size());
    records.emplace_back(e.y.data(), e.y.size());
  }
  if (records_.empty()) records_ = records;
  VSDS_CHECK(records_ == records, "SubspaceIdentify: the cache holds other records");
  return &entries_;
}

namespace {

// Moves eigenvalues on or outside the unit circle to their reflection 1/conj(λ) (same frequency,
// mirrored damping), keeping A real. The subspace estimate of a lightly damped or integrating
// plant can come out marginally unstable; the refinement starts from a stable model.
Eigen::MatrixXd ReflectUnstable(const Eigen::MatrixXd& A, bool* changed) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(A);
  Eigen::VectorXcd lambda = es.eigenvalues();
  *changed = false;
  // Keep a margin from the unit circle so that the reflected pole is strictly stable.
  constexpr double kMaxRadius = 0.9999;
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    double r = std::abs(lambda[i]);
    if (r >= kMaxRadius) {
      *changed = true;
      std::complex<double> l = lambda[i];
      if (r > 1.0) l = 1.0 / std::conj(l);
      r = std::abs(l);
      if (r > kMaxRadius) l *= kMaxRadius / r;
      lambda[i] = l;
    }
  }
  if (!*changed) return A;
  const Eigen::MatrixXcd V = es.eigenvectors();
  return (V * lambda.asDiagonal() * V.inverse()).real();
}

// Hankel columns first .. first + count − 1 of one record, as rows of Hᵀ (block row i of U_f holds
// u_{k+s+i}, of U_p u_{k+i}, of Y_p y_{k+i}, of Y_f y_{k+s+i}).
void FillHankelTranspose(const MimoExperiment& e, Eigen::Index s, Eigen::Index first,
                         Eigen::Index count, Eigen::Ref<Eigen::MatrixXd> out) {
  const Eigen::Index m = e.u.cols(), p = e.y.cols();
  const Eigen::Index uf = 0, up = s * m, yp = 2 * s * m, yf = 2 * s * m + s * p;
  for (Eigen::Index i = 0; i < s; ++i) {
    out.middleCols(uf + i * m, m) = e.u.middleRows(first + s + i, count);
    out.middleCols(up + i * m, m) = e.u.middleRows(first + i, count);
    out.middleCols(yp + i * p, p) = e.y.middleRows(first + i, count);
    out.middleCols(yf + i * p, p) = e.y.middleRows(first + s + i, count);
  }
}

// Hᵀ of all records, one row per Hankel column (the records' columns one after the other).
Eigen::MatrixXd HankelTranspose(const std::vector<MimoExperiment>& experiments, Eigen::Index s) {
  const Eigen::Index m = experiments.front().u.cols(), p = experiments.front().y.cols();
  Eigen::Index cols = 0;
  for (const auto& e : experiments) cols += e.u.rows() - 2 * s + 1;
  Eigen::MatrixXd HT(cols, 2 * s * (m + p));
  Eigen::Index c = 0;
  for (const auto& e : experiments) {
    const Eigen::Index j = e.u.rows() - 2 * s + 1;
    FillHankelTranspose(e, s, 0, j, HT.middleRows(c, j));
    c += j;
  }
  return HT;
}

// Hankel columns per block of the streamed Gram product: 4096 x 40 doubles (1.3 MB, SISO with
// s = 10) keeps the block in L2/L3 and the rank update BLAS-3 sized.
constexpr Eigen::Index kGramBlockColumns = 4096;

// The block rows s of the options for `order` (InputError when s·p does not exceed the order).
// Automatic: s·p must exceed the order with margin (max(10, 2n + 2) for SISO). Sizes in 64 bits: a
// huge block-row count must reach the length checks of TriangularFactor as the number it is (2s
// overflowed int once), and every size is checked against the data before it sizes H.
Eigen::Index BlockRows(int order, int p, const SubspaceOptions& options) {
  const Eigen::Index s = options.block_rows > 0
                             ? Eigen::Index{options.block_rows}
                             : Eigen::Index{std::max(10, (2 * order + 2 + p - 1) / p)};
  if (s * p <= order) {
    throw InputError("subspace block rows (" + std::to_string(s) +
                     (p > 1 ? " x " + std::to_string(p) + " outputs" : std::string()) +
                     ") must exceed the order (" + std::to_string(order) + ")");
  }
  return s;
}

// The lower-triangular factor H = L Qᵀ of the records' Hankel matrix with s block rows (f->L, s,
// m, p, cols, used_gram).
void TriangularFactor(const std::vector<MimoExperiment>& experiments, Eigen::Index s,
                      const SubspaceOptions& options, HankelFactor* f) {
  const int m = static_cast<int>(experiments.front().u.cols());
  const int p = static_cast<int>(experiments.front().y.cols());
  for (const auto& e : experiments) {
    VSDS_CHECK(e.u.cols() == m && e.y.cols() == p && e.u.rows() == e.y.rows(),
               "SubspaceIdentify: experiments disagree in channels or length");
  }
  // Columns: j_e = N_e - 2s + 1 per experiment.
  Eigen::Index cols = 0;
  for (const auto& e : experiments) {
    const Eigen::Index j = e.u.rows() - 2 * s + 1;
    if (j < 1) {
      throw InputError("record of " + std::to_string(e.u.rows()) +
                       " samples is too short for subspace identification with " +
                       std::to_string(s) + " block rows (needs > " + std::to_string(2 * s) + ")");
    }
    cols += j;
  }
  const Eigen::Index rows = 2 * s * (m + p);
  if (cols < rows) {
    throw InputError("too few samples (" + std::to_string(cols + 2 * s - 1) +
                     ") for subspace identification with " + std::to_string(s) +
                     " block rows: need at least " + std::to_string(rows + 2 * s - 1));
  }
  if (cols > options.gram_threshold_columns) {
    // H Hᵀ accumulated over blocks of Hankel columns: Hᵀ itself (cols x rows, 64 MB for a
    // 200k-sample SISO record) is never formed, only one block at a time in a reused buffer.
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(rows, rows);
    Eigen::MatrixXd block(std::min<Eigen::Index>(cols, kGramBlockColumns), rows);
    for (const auto& e : experiments) {
      const Eigen::Index j = e.u.rows() - 2 * s + 1;
      for (Eigen::Index first = 0; first < j; first += block.rows()) {
        const Eigen::Index count = std::min(block.rows(), j - first);
        FillHankelTranspose(e, s, first, count, block.topRows(count));
        G.selfadjointView<Eigen::Lower>().rankUpdate(block.topRows(count).transpose());
      }
    }
    Eigen::LLT<Eigen::MatrixXd> llt(G.selfadjointView<Eigen::Lower>());
    if (llt.info() == Eigen::Success) {
      f->L = llt.matrixL();
      f->used_gram = true;
    }
  }
  if (!f->used_gram) {
    // In place: Hᵀ is factored where it was filled, without the decomposition's own copy.
    Eigen::MatrixXd HT = HankelTranspose(experiments, s);
    Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(HT);
    f->L = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>().transpose();
  }
  f->s = static_cast<int>(s);  // s ≤ N/2 here (checked above)
  f->m = m;
  f->p = p;
  f->cols = cols;
}

// The left singular vectors and singular values of the subspace weighted as
// options.ac_weighting, from f->L.
void WeightedSvd(const SubspaceOptions& options, HankelFactor* f) {
  const Eigen::Index s = f->s, m = f->m, p = f->p;
  const Eigen::Index uf = 0, up = s * m, yf = 2 * s * m + s * p;
  const Eigen::Index wp = s * (m + p);
  const Eigen::MatrixXd L32 = f->L.block(yf, up, s * p, wp);
  Eigen::MatrixXd W;
  if (options.ac_weighting == AcWeighting::kMoesp) {
    W = L32;
  } else {
    // O = L32 L22⁻¹ [L21 L22] (Q's U_f and W_p columns); L22 may be singular for a poorly
    // exciting input, hence the minimum-norm solve.
    const Eigen::MatrixXd L21 = f->L.block(up, uf, wp, s * m);
    const Eigen::MatrixXd L22 = f->L.block(up, up, wp, wp);
    const Eigen::MatrixXd X =
        L22.transpose().completeOrthogonalDecomposition().solve(L32.transpose()).transpose();
    W.resize(s * p, s * m + wp);
    W << X * L21, L32;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullU);
  f->U = svd.matrixU();
  f->singular_values = svd.singularValues();
}

// The factorization for `order` and the options: from *cache when an earlier call computed it
// (or its triangular factor) on the same records, computed (and kept there) otherwise.
HankelFactor FactorHankel(const std::vector<MimoExperiment>& experiments, int order,
                          const SubspaceOptions& options,
                          std::vector<std::unique_ptr<SubspaceFactorCache::Entry>>* cache) {
  VSDS_CHECK(order >= 1, "SubspaceIdentify: order must be positive");
  VSDS_CHECK(!experiments.empty(), "SubspaceIdentify: no experiments");
  const Eigen::Index s = BlockRows(order, static_cast<int>(experiments.front().y.cols()), options);
  const SubspaceFactorCache::Entry* same_l = nullptr;
  for (size_t i = 0; cache != nullptr && i < cache->size(); ++i) {
    const SubspaceFactorCache::Entry& e = *(*cache)[i];
    if (e.factor.s != s || e.gram_threshold_columns != options.gram_threshold_columns) continue;
    if (e.has_svd && e.weighting == options.ac_weighting) return e.factor;
    same_l = &e;
  }
  HankelFactor f;
  if (same_l != nullptr) {
    f = same_l->factor;
  } else {
    TriangularFactor(experiments, s, options, &f);
  }
  WeightedSvd(options, &f);
  if (cache != nullptr) {
    auto e = std::make_unique<SubspaceFactorCache::Entry>();
    e->gram_threshold_columns = options.gram_threshold_columns;
    e->weighting = options.ac_weighting;
    e->factor = f;
    cache->push_back(std::move(e));
  }
  return f;
}

}  // namespace

LinearFitResult FitBDx0(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                        const std::vector<SubspaceExperiment>& experiments, bool estimate_d) {
  const int n = static_cast<int>(A.rows());
  const int num_exp = static_cast<int>(experiments.size());
  Eigen::Index total = 0;
  for (const auto& e : experiments) total += e.u->size();
  const int p = n * num_exp + n + (estimate_d ? 1 : 0);
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(total, p);
  Eigen::VectorXd target(total);
  Eigen::Index row = 0;
  for (int e = 0; e < num_exp; ++e) {
    const Eigen::VectorXd& u = *experiments[e].u;
    const Eigen::VectorXd& y = *experiments[e].y;
    // Preallocated buffers: no allocation inside the sample loop (records of 10^5 samples).
    Eigen::RowVectorXd free = C.row(0), free_next(n);               // C A^k: response to x0 = e_i
    Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, n), X_next(n, n);  // column i: driven via B = e_i
    Eigen::RowVectorXd cx(n);
    for (Eigen::Index k = 0; k < u.size(); ++k, ++row) {
      Phi.block(row, n * e, 1, n) = free;
      cx.noalias() = C.row(0) * X;
      Phi.block(row, n * num_exp, 1, n) = cx;
      if (estimate_d) Phi(row, p - 1) = u[k];
      target[row] = y[k];
      free_next.noalias() = free * A;
      free.swap(free_next);
      X_next.noalias() = A * X;
      X.swap(X_next);
      X.diagonal().array() += u[k];
    }
  }
  const Eigen::VectorXd theta =
      total > 20000
          ? Eigen::VectorXd((Phi.transpose() * Phi).ldlt().solve(Phi.transpose() * target))
          : Eigen::VectorXd(Phi.colPivHouseholderQr().solve(target));
  LinearFitResult r;
  r.x0.resize(n, num_exp);
  for (int e = 0; e < num_exp; ++e) r.x0.col(e) = theta.segment(n * e, n);
  r.B = theta.segment(n * num_exp, n);
  r.D = Eigen::MatrixXd::Constant(1, 1, estimate_d ? theta[p - 1] : 0.0);
  return r;
}

Eigen::VectorXd EstimateInitialState(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& Bd,
                                     const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                     const Eigen::VectorXd& u, const Eigen::VectorXd& y) {
  const Eigen::Index n = Ad.rows(), N = u.size();
  Eigen::MatrixXd O(N, n);
  Eigen::VectorXd r(N);
  Eigen::RowVectorXd free = C.row(0), free_next(n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), x_next(n);
  for (Eigen::Index k = 0; k < N; ++k) {
    O.row(k) = free;
    r[k] = y[k] - (C.row(0).dot(x) + D(0, 0) * u[k]);
    free_next.noalias() = free * Ad;
    free.swap(free_next);
    x_next.noalias() = Ad * x;
    x_next += Bd.col(0) * u[k];
    x.swap(x_next);
  }
  // Normal equations for long records (n unknowns; the free response of a stable model is
  // well conditioned over many samples), QR otherwise.
  if (N > 20000) return (O.transpose() * O).ldlt().solve(O.transpose() * r);
  return O.colPivHouseholderQr().solve(r);
}

SubspaceResult SubspaceIdentify(const std::vector<SubspaceExperiment>& experiments, int order,
                                const SubspaceOptions& options, SubspaceFactorCache* cache) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(err);
  VSDS_CHECK(order >= 1, "SubspaceIdentify: order must be positive");
  VSDS_CHECK(!experiments.empty(), "SubspaceIdentify: no experiments");
  std::vector<MimoExperiment> mimo;
  for (const auto& e : experiments) mimo.emplace_back(*e.u, *e.y);
  const HankelFactor hf =
      FactorHankel(mimo, order, options, cache != nullptr ? cache->EntriesFor(mimo) : nullptr);
  const int s = hf.s;
  const Eigen::Index cols = hf.cols;
  const Eigen::MatrixXd& L = hf.L;
  const Eigen::MatrixXd Gamma = hf.U.leftCols(order);
  SubspaceResult r;
  r.singular_values = hf.singular_values;
  r.block_rows = s;
  r.hankel_columns = static_cast<int>(cols);
  r.used_gram = hf.used_gram;
  r.C = Gamma.topRows(1);
  r.A = Gamma.topRows(s - 1).colPivHouseholderQr().solve(Gamma.bottomRows(s - 1));
  if (!r.A.allFinite()) throw ComputationError("subspace identification produced a non-finite A");
  bool changed = false;
  if (!options.keep_unstable) r.A = ReflectUnstable(r.A, &changed);
  if (options.bd_method == BdMethod::kSimulation) {
    const LinearFitResult lin = FitBDx0(r.A, r.C, experiments, options.estimate_d);
    r.B = lin.B;
    r.D = lin.D;
    r.x0 = lin.x0;
    return r;
  }
  if (options.bd_method == BdMethod::kN4sid) {
    // N4SID B, D (Van Overschee & De Moor's robust step, the regression SLICOT IB01PX solves), in
    // the coordinates of Qᵀ (H = L Qᵀ, so least squares on L's rows equals least squares on the
    // data). With Z_i = Y_f / [U_f; W_p] and Z_{i+1} = Y_f⁻ / [U_f; W_p; y_i]:
    //   [Γ_{s-1}† Z_{i+1}; y_i] − [A; C] Γ_s† Z_i = K(B, D) U_f,
    //   K = [[B, Γ_{s-1}† H_{s-1}] − A Γ_s† H_s;  [D, 0] − C Γ_s† H_s],
    // H_k the lower-triangular Toeplitz matrix of D, CB, CAB, ...; K is linear in (B, D) and the
    // fit is weighted by U_f's factor L11: min ‖R_res(:, U_f) − K(B, D) L11‖_F.
    const int nl = order + 1;
    const Eigen::MatrixXd Gs = Gamma;                  // s x n (orthonormal columns)
    const Eigen::MatrixXd Gs1 = Gamma.topRows(s - 1);  // (s-1) x n
    const Eigen::MatrixXd Gs1p = Gs1.completeOrthogonalDecomposition().pseudoInverse();
    const int cols_l = 4 * s;
    // Z_i coefficients: rows Y_f, columns U_f and W_p (first 3s).
    Eigen::MatrixXd Zi = Eigen::MatrixXd::Zero(s, cols_l);
    Zi.leftCols(3 * s) = L.block(3 * s, 0, s, 3 * s);
    // Z_{i+1}: rows Y_f(2..s), columns up to and including y_i's (first 3s + 1).
    Eigen::MatrixXd Zi1 = Eigen::MatrixXd::Zero(s - 1, cols_l);
    Zi1.leftCols(3 * s + 1) = L.block(3 * s + 1, 0, s - 1, 3 * s + 1);
    Eigen::MatrixXd lhs(nl, cols_l);
    lhs.topRows(order) = Gs1p * Zi1;
    lhs.bottomRows(1) = L.block(3 * s, 0, 1, cols_l);
    Eigen::MatrixXd AC(nl, order);
    AC.topRows(order) = r.A;
    AC.bottomRows(1) = r.C;
    const Eigen::MatrixXd res = lhs - AC * (Gs.transpose() * Zi);
    const Eigen::MatrixXd target = res.leftCols(s);  // the U_f columns; the rest is noise
    const Eigen::MatrixXd L11 = L.block(0, 0, s, s);
    auto toeplitz = [&](int k, const Eigen::VectorXd& B, double D) {
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(k, k);
      Eigen::RowVectorXd ca = r.C.row(0);
      std::vector<double> markov(k, 0.0);
      markov[0] = D;
      for (int j = 1; j < k; ++j) {
        markov[j] = ca.dot(B);
        ca = ca * r.A;
      }
      for (int i = 0; i < k; ++i)
        for (int j = 0; j <= i; ++j) H(i, j) = markov[i - j];
      return H;
    };
    auto K_of = [&](const Eigen::VectorXd& B, double D) {
      Eigen::MatrixXd K = Eigen::MatrixXd::Zero(nl, s);
      const Eigen::MatrixXd Hs = toeplitz(s, B, D), Hs1 = toeplitz(s - 1, B, D);
      K.block(0, 0, order, 1) = B;
      K.block(0, 1, order, s - 1) = Gs1p * Hs1;
      K.topRows(order) -= r.A * Gs.transpose() * Hs;
      K(order, 0) = D;
      K.bottomRows(1) -= r.C * Gs.transpose() * Hs;
      return K;
    };
    const int np = order + (options.estimate_d ? 1 : 0);
    Eigen::MatrixXd Phi(nl * s, np);
    for (int q = 0; q < np; ++q) {
      Eigen::VectorXd B = Eigen::VectorXd::Zero(order);
      double D = 0;
      if (q < order)
        B[q] = 1;
      else
        D = 1;
      const Eigen::MatrixXd KL = K_of(B, D) * L11;
      Phi.col(q) = Eigen::Map<const Eigen::VectorXd>(KL.data(), KL.size());
    }
    const Eigen::VectorXd th = Phi.colPivHouseholderQr().solve(
        Eigen::Map<const Eigen::VectorXd>(target.data(), target.size()));
    r.B = th.head(order);
    r.D = Eigen::MatrixXd::Constant(1, 1, options.estimate_d ? th[order] : 0.0);
  } else if (options.bd_method == BdMethod::kN4sidState) {
    // N4SID-style: the state sequence X̂ = Γᵀ L32 L22⁻¹ W_p (the oblique projection of the future
    // outputs on the past, in Γ's basis) makes y_{k+s} = C x̂_k + D u_{k+s} and
    // x̂_{k+1} − A x̂_k = B u_{k+s} + K e_k linear regressions for D and then [B K].
    const Eigen::MatrixXd L22 = L.block(s, s, 2 * s, 2 * s);
    const Eigen::MatrixXd L32w = L.block(3 * s, s, s, 2 * s);
    // Solve Z L22 = L32 for Z (L22 lower triangular); a pseudo-inverse guards rank deficiency.
    const Eigen::MatrixXd Z =
        L22.transpose().completeOrthogonalDecomposition().solve(L32w.transpose()).transpose();
    const Eigen::MatrixXd G = Gamma.transpose() * Z;  // n x 2s
    const Eigen::MatrixXd X =
        G * HankelTranspose(mimo, s).middleCols(s, 2 * s).transpose();  // n x cols
    // D (and the residual e) by least squares over all columns.
    Eigen::VectorXd yk(cols), uk(cols);
    Eigen::Index c = 0;
    for (const auto& e : experiments) {
      const Eigen::Index j = e.u->size() - 2 * s + 1;
      yk.segment(c, j) = e.y->segment(s, j);
      uk.segment(c, j) = e.u->segment(s, j);
      c += j;
    }
    const Eigen::VectorXd cx = (r.C * X).transpose();
    double d = 0;
    if (options.estimate_d) d = uk.dot(yk - cx) / std::max(uk.squaredNorm(), 1e-300);
    const Eigen::VectorXd res = yk - cx - d * uk;
    // [B K] from consecutive states within each experiment.
    Eigen::Index rows_bk = 0;
    for (const auto& e : experiments) rows_bk += e.u->size() - 2 * s;
    Eigen::MatrixXd Phi(rows_bk, 2), Tgt(rows_bk, order);
    Eigen::Index row = 0;
    c = 0;
    for (const auto& e : experiments) {
      const Eigen::Index j = e.u->size() - 2 * s + 1;
      for (Eigen::Index k = 0; k + 1 < j; ++k, ++row) {
        Phi(row, 0) = uk[c + k];
        Phi(row, 1) = res[c + k];
        Tgt.row(row) = (X.col(c + k + 1) - r.A * X.col(c + k)).transpose();
      }
      c += j;
    }
    const Eigen::MatrixXd BK = Phi.colPivHouseholderQr().solve(Tgt);  // 2 x n
    r.B = BK.row(0).transpose();
    r.D = Eigen::MatrixXd::Constant(1, 1, d);
  } else {
    // MOESP B, D from the R factor: with U2 the orthogonal complement of Γ (U2ᵀ Γ = 0),
    //   U2ᵀ L31 L11⁻¹ = U2ᵀ H_s(B, D),
    // H_s the lower block-Toeplitz matrix of D, CB, CAB, ...: linear in (B, D).
    const Eigen::MatrixXd U2 = hf.U.rightCols(s - order);
    const Eigen::MatrixXd L11 = L.block(0, 0, s, s);
    const Eigen::MatrixXd L31 = L.block(3 * s, 0, s, s);
    const Eigen::MatrixXd K =
        U2.transpose() * L31 *
        L11.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(s, s));
    const int np = order + (options.estimate_d ? 1 : 0);
    Eigen::MatrixXd Phi(K.size(), np);
    std::vector<Eigen::RowVectorXd> cak(s);  // C A^k
    cak[0] = r.C.row(0);
    for (int k = 1; k < s; ++k) cak[k] = cak[k - 1] * r.A;
    for (int q = 0; q < np; ++q) {
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(s, s);
      for (int i = 0; i < s; ++i) {
        for (int j = 0; j < s; ++j) {
          if (q < order && i > j) T(i, j) = cak[i - j - 1][q];
          if (q == order && i == j) T(i, j) = 1.0;
        }
      }
      const Eigen::MatrixXd UT = U2.transpose() * T;
      Phi.col(q) = Eigen::Map<const Eigen::VectorXd>(UT.data(), UT.size());
    }
    const Eigen::VectorXd th =
        Phi.colPivHouseholderQr().solve(Eigen::Map<const Eigen::VectorXd>(K.data(), K.size()));
    r.B = th.head(order);
    r.D = Eigen::MatrixXd::Constant(1, 1, options.estimate_d ? th[order] : 0.0);
  }
  r.x0.resize(order, static_cast<Eigen::Index>(experiments.size()));
  for (size_t e = 0; e < experiments.size(); ++e) {
    r.x0.col(e) = EstimateInitialState(r.A, r.B, r.C, r.D, *experiments[e].u, *experiments[e].y);
  }
  return r;
}

// ---- MIMO ----

LinearFitResult FitBDx0Mimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                            const std::vector<MimoExperiment>& experiments, bool estimate_d) {
  const int n = static_cast<int>(A.rows());
  const int p = static_cast<int>(C.rows());
  const int m = static_cast<int>(experiments.front().u.cols());
  const int num_exp = static_cast<int>(experiments.size());
  Eigen::Index total = 0;
  for (const auto& e : experiments) total += e.u.rows();
  // Unknowns: x0 of each experiment, vec(B) (column-major: B(i, k) at k·n + i), vec(D).
  const int bx = n * num_exp, bd = bx + n * m;
  const int np = bd + (estimate_d ? p * m : 0);
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Zero(total * p, np);
  Eigen::VectorXd target(total * p);
  Eigen::Index row = 0;
  for (int e = 0; e < num_exp; ++e) {
    const auto& u = experiments[e].u;
    const auto& y = experiments[e].y;
    // free = C A^t (response to x0 = e_i); X[k] column i = state driven by input k through e_i.
    Eigen::MatrixXd free = C, free_next(p, n);
    std::vector<Eigen::MatrixXd> X(m, Eigen::MatrixXd::Zero(n, n));
    Eigen::MatrixXd X_next(n, n);
    for (Eigen::Index t = 0; t < u.rows(); ++t, row += p) {
      Phi.block(row, n * e, p, n) = free;
      for (int k = 0; k < m; ++k) {
        Phi.block(row, bx + k * n, p, n).noalias() = C * X[k];
        if (estimate_d) {
          for (int o = 0; o < p; ++o) Phi(row + o, bd + k * p + o) = u(t, k);
        }
        X_next.noalias() = A * X[k];
        X[k].swap(X_next);
        X[k].diagonal().array() += u(t, k);
      }
      target.segment(row, p) = y.row(t).transpose();
      free_next.noalias() = free * A;
      free.swap(free_next);
    }
  }
  // Normal equations for long records (as FitBDx0), QR otherwise.
  constexpr Eigen::Index kNormalEquationsRows = 20000;
  const Eigen::VectorXd theta =
      Phi.rows() > kNormalEquationsRows
          ? Eigen::VectorXd((Phi.transpose() * Phi).ldlt().solve(Phi.transpose() * target))
          : Eigen::VectorXd(Phi.colPivHouseholderQr().solve(target));
  LinearFitResult r;
  r.x0.resize(n, num_exp);
  for (int e = 0; e < num_exp; ++e) r.x0.col(e) = theta.segment(n * e, n);
  r.B = Eigen::Map<const Eigen::MatrixXd>(theta.data() + bx, n, m);
  r.D = estimate_d ? Eigen::MatrixXd(Eigen::Map<const Eigen::MatrixXd>(theta.data() + bd, p, m))
                   : Eigen::MatrixXd::Zero(p, m);
  return r;
}

Eigen::VectorXd EstimateInitialStateMimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                         const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                         const MimoExperiment& experiment) {
  const Eigen::Index n = A.rows(), p = C.rows(), N = experiment.u.rows();
  Eigen::MatrixXd O(N * p, n);
  Eigen::VectorXd r(N * p);
  Eigen::MatrixXd free = C, free_next(p, n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n), x_next(n);
  for (Eigen::Index t = 0; t < N; ++t) {
    O.middleRows(t * p, p) = free;
    r.segment(t * p, p) =
        experiment.y.row(t).transpose() - C * x - D * experiment.u.row(t).transpose();
    free_next.noalias() = free * A;
    free.swap(free_next);
    x_next.noalias() = A * x;
    x_next.noalias() += B * experiment.u.row(t).transpose();
    x.swap(x_next);
  }
  constexpr Eigen::Index kNormalEquationsRows = 20000;
  if (O.rows() > kNormalEquationsRows) return (O.transpose() * O).ldlt().solve(O.transpose() * r);
  return O.colPivHouseholderQr().solve(r);
}

SubspaceResult SubspaceIdentifyMimo(const std::vector<MimoExperiment>& experiments, int order,
                                    const SubspaceOptions& options, SubspaceFactorCache* cache) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(err);
  VSDS_CHECK(options.bd_method == BdMethod::kSimulation,
             "SubspaceIdentifyMimo: only the simulation B, D estimate is implemented for MIMO");
  const HankelFactor hf = FactorHankel(experiments, order, options,
                                       cache != nullptr ? cache->EntriesFor(experiments) : nullptr);
  const int s = hf.s, p = hf.p;
  const Eigen::MatrixXd Gamma = hf.U.leftCols(order);
  SubspaceResult r;
  r.singular_values = hf.singular_values;
  r.block_rows = s;
  r.hankel_columns = static_cast<int>(hf.cols);
  r.used_gram = hf.used_gram;
  r.C = Gamma.topRows(p);
  r.A = Gamma.topRows((s - 1) * p).colPivHouseholderQr().solve(Gamma.bottomRows((s - 1) * p));
  if (!r.A.allFinite()) throw ComputationError("subspace identification produced a non-finite A");
  bool changed = false;
  r.A = ReflectUnstable(r.A, &changed);
  const LinearFitResult lin = FitBDx0Mimo(r.A, r.C, experiments, options.estimate_d);
  r.B = lin.B;
  r.D = lin.D;
  r.x0 = lin.x0;
  return r;
}

}  // namespace vsds::identify
