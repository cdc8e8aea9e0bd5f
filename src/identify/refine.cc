#include "identify/internal/refine.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

#include "common/error.h"
#include "identify/internal/pipeline.h"

namespace vsds::identify {

bool RefineOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (auto_multiple_shooting_samples < 1) return fail("auto_multiple_shooting_samples must be > 0");
  if (segment_samples < 10) return fail("multiple-shooting segments need at least 10 samples");
  if (!(continuity_weight > 0)) return fail("continuity weight must be > 0");
  if (max_iterations < 0 || polish_max_iterations < 0) return fail("iteration limits must be >= 0");
  if (!(function_tolerance > 0) || !(parameter_tolerance > 0) || !(gradient_tolerance > 0))
    return fail("tolerances must be > 0");
  if (!(robust_scale >= 0) || !std::isfinite(robust_scale))
    return fail("robust loss scale must be a finite number >= 0");
  return true;
}

namespace {

// Sets sp->companion and its row-0 data when dm has the shift structure refine.h describes.
void FindCompanionShift(const DiscretizedModel& dm, DiscretizationSparsity* sp) {
  const Eigen::Index n = dm.Ad.rows();
  const auto below_row0_zero = [n](const Eigen::MatrixXd& m) {
    return m.size() == 0 || m.bottomRows(n - 1).isZero(0.0);
  };
  bool shift = dm.Bd1.size() == 0 && below_row0_zero(dm.Bd);
  for (Eigen::Index i = 1; shift && i < n; ++i) {
    for (Eigen::Index j = 0; shift && j < n; ++j) shift = dm.Ad(i, j) == (j == i - 1 ? 1.0 : 0.0);
  }
  for (const int k : sp->dynamic) {
    shift = shift && below_row0_zero(dm.dAd[k]) && below_row0_zero(dm.dBd[k]);
  }
  if (!shift) return;
  sp->companion = true;
  sp->a0.reserve(n);
  sp->dA0.reserve(sp->dynamic.size() * n);
  sp->dB0.reserve(sp->dynamic.size());
  for (Eigen::Index j = 0; j < n; ++j) sp->a0.push_back(dm.Ad(0, j));
  for (const int k : sp->dynamic) {
    for (Eigen::Index j = 0; j < n; ++j) sp->dA0.push_back(dm.dAd[k](0, j));
    sp->dB0.push_back(dm.dBd[k](0));
  }
}

}  // namespace

DiscretizationSparsity ComputeSparsity(const DiscretizedModel& dm) {
  DiscretizationSparsity sp;
  const Eigen::Index n = dm.Ad.rows();
  const size_t p = dm.dAd.size();
  // Sized once (this runs for every new θ; growing the vectors entry by entry was half its cost).
  sp.row_begin.reserve(n + 1);
  sp.a_col.reserve(n * n);
  sp.a_value.reserve(n * n);
  sp.dynamic.reserve(p);
  sp.dA.reserve(p);
  sp.dc_begin.reserve(p + 1);
  sp.dc_k.reserve(p);
  sp.dc_j.reserve(p);
  sp.dc_value.reserve(p);
  sp.row_begin.push_back(0);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (dm.Ad(i, j) != 0.0) {
        sp.a_col.push_back(static_cast<int>(j));
        sp.a_value.push_back(dm.Ad(i, j));
      }
    }
    sp.row_begin.push_back(static_cast<int>(sp.a_col.size()));
  }
  for (size_t k = 0; k < dm.dAd.size(); ++k) {
    const bool enters = !dm.dAd[k].isZero(0.0) || !dm.dBd[k].isZero(0.0) ||
                        (k < dm.dBd1.size() && dm.dBd1[k].size() > 0 && !dm.dBd1[k].isZero(0.0));
    if (!enters) continue;
    sp.dynamic.push_back(static_cast<int>(k));
    std::vector<DiscretizationSparsity::Entry> entries;
    entries.reserve(n * n);
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < n; ++j) {
        if (dm.dAd[k](i, j) != 0.0) {
          entries.push_back({static_cast<int>(i), static_cast<int>(j), dm.dAd[k](i, j)});
        }
      }
    }
    sp.dA.push_back(std::move(entries));
  }
  sp.dD.resize(dm.dD.size());
  sp.dc_begin.push_back(0);
  for (size_t k = 0; k < dm.dC.size(); ++k) {
    for (Eigen::Index j = 0; j < dm.dC[k].size(); ++j) {
      if (dm.dC[k](0, j) != 0.0) {
        sp.dc_k.push_back(static_cast<int>(k));
        sp.dc_j.push_back(static_cast<int>(j));
        sp.dc_value.push_back(dm.dC[k](0, j));
      }
    }
    sp.dc_begin.push_back(static_cast<int>(sp.dc_j.size()));
    sp.dD[k] = dm.dD[k](0, 0);
  }
  FindCompanionShift(dm, &sp);
  return sp;
}

namespace {

// Every v[i] finite: v·0 is ±0 for a finite v and NaN for an infinite or NaN one, so the sum of
// the v[i]·0 is 0 exactly when all are finite. Branch-free, in four independent sums the compiler
// vectorizes (a test and branch per entry was 2-3 % of a DaISy row's instructions).
bool AllFinite(const double* v, size_t size) {
  double acc[4] = {0.0, 0.0, 0.0, 0.0};
  size_t i = 0;
  for (; i + 4 <= size; i += 4) {
    for (int l = 0; l < 4; ++l) acc[l] += v[i + l] * 0.0;
  }
  for (; i < size; ++i) acc[0] += v[i] * 0.0;
  return (acc[0] + acc[1]) + (acc[2] + acc[3]) == 0.0;
}

// A discretization with its zero pattern (computed once per θ).
struct CachedDiscretization {
  DiscretizedModel dm;
  bool finite = true;
  DiscretizationSparsity sp;
};

// The discretization (and its parameter derivatives) for the most recent θ; every segment of an
// evaluation shares it. Guarded by a mutex in case Ceres evaluates blocks on several threads.
class DiscretizationCache {
 public:
  explicit DiscretizationCache(const ModelStructure& s) : s_(s) {}
  std::shared_ptr<const CachedDiscretization> Get(const double* theta) {
    std::lock_guard<std::mutex> lock(mu_);
    const int p = s_.num_params();
    bool same = last_ != nullptr;
    for (int i = 0; same && i < p; ++i) same = theta_[i] == theta[i];
    if (!same) {
      theta_.assign(theta, theta + p);
      auto c = std::make_shared<CachedDiscretization>();
      c->dm = Discretize(s_, theta);
      c->finite = c->dm.AllFinite();
      c->sp = ComputeSparsity(c->dm);
      last_ = std::move(c);
    }
    return last_;
  }

 private:
  ModelStructure s_;
  std::mutex mu_;
  std::vector<double> theta_;
  std::shared_ptr<const CachedDiscretization> last_;
};

// Output error of one segment [begin, begin+length) simulated from the state parameter block,
// plus (when `has_next`) the weighted continuity residual against the next segment's state.
// Parameter blocks: θ (p), x_start (n)[, x_next (n)].
// With an input delay, u is u[k−d] (on Bd), u1 is u[k−d−1] (on Bd1; null without a fractional
// delay) and ud is the input the feedthrough D sees (null: u).
class SegmentCost : public ceres::CostFunction {
 public:
  SegmentCost(DiscretizationCache* cache, int n, int p, const double* u, const double* y,
              int length, bool has_next, double continuity_weight, const double* u1 = nullptr,
              const double* ud = nullptr, const ceres::LossFunction* loss = nullptr)
      : loss_(loss),
        cache_(cache),
        n_(n),
        p_(p),
        u_(u),
        y_(y),
        length_(length),
        has_next_(has_next),
        w_(continuity_weight),
        u1_(u1),
        ud_(ud != nullptr ? ud : u) {
    set_num_residuals(length + (has_next ? n : 0));
    mutable_parameter_block_sizes()->push_back(p);
    mutable_parameter_block_sizes()->push_back(n);
    if (has_next) mutable_parameter_block_sizes()->push_back(n);
  }

  // Off: the general (sparse) recursion even for the companion form's shift structure, the
  // reference the shift recursion is tested against.
  void UseShiftRecursion(bool use) { shift_recursion_ = use; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    return WithOrder(n_, [&](auto order) {
      return EvaluateOrder<decltype(order)::value>(parameters, residuals, jacobians);
    });
  }

 private:
  // The evaluation for order N = n_ (a compile-time constant, so the per-sample loops over the
  // state and the dynamic parameters have fixed trip counts the compiler unrolls and vectorizes;
  // S has the fixed row stride PD = N + 1, the most dynamic parameters a structure has: the
  // denominator and the delay fraction, and its columns beyond pd stay zero).
  template <int N>
  bool EvaluateOrder(double const* const* parameters, double* residuals, double** jacobians) const {
    constexpr int n = N, PD = N + 1;
    const auto cached = cache_->Get(parameters[0]);
    // A step to parameters whose discretization overflowed is refused (Ceres shrinks its trust
    // region), as is one whose simulation overflows (checked on the residuals below).
    if (!cached->finite) return false;
    const DiscretizationSparsity& sp = cached->sp;
    const int p = p_;
    double* J_theta = jacobians != nullptr ? jacobians[0] : nullptr;
    double* J_x = jacobians != nullptr ? jacobians[1] : nullptr;
    const int pd = static_cast<int>(sp.dynamic.size());
    VSDS_CHECK(pd <= PD, "SegmentCost: more dynamic parameters than the order allows");
    // The state and its sensitivities after the segment's last sample (for the continuity
    // residual): x, S (n x PD, row-major, columns of sp.dynamic), Sx (n x n).
    End<N> end;
    if (!sp.companion || !shift_recursion_ || u1_ != nullptr) {
      DenseRecursion<N>(*cached, parameters[1], residuals, J_theta, J_x, &end);
    } else if (J_theta != nullptr || J_x != nullptr) {
      ShiftRecursion<N, true>(*cached, parameters[1], residuals, J_theta, J_x, &end);
    } else {
      ShiftRecursion<N, false>(*cached, parameters[1], residuals, nullptr, nullptr, &end);
    }
    if (has_next_) {
      const double* x_next = parameters[2];
      for (int i = 0; i < n; ++i) residuals[length_ + i] = w_ * (end.x[i] - x_next[i]);
      if (J_theta != nullptr) {
        for (int i = 0; i < n; ++i) {
          double* row = J_theta + static_cast<size_t>(length_ + i) * p;
          std::fill(row, row + p, 0.0);
          for (int kk = 0; kk < pd; ++kk) row[sp.dynamic[kk]] = w_ * end.S[i * PD + kk];
        }
      }
      if (J_x != nullptr) {
        for (int i = 0; i < n; ++i) {
          for (int j = 0; j < n; ++j) J_x[(length_ + i) * n + j] = w_ * end.Sx[i * n + j];
        }
      }
      if (jacobians != nullptr && jacobians[2] != nullptr) {
        // The outputs of this segment do not depend on the next segment's state.
        std::fill(jacobians[2], jacobians[2] + static_cast<size_t>(length_) * n, 0.0);
        for (int i = 0; i < n; ++i) {
          for (int j = 0; j < n; ++j) jacobians[2][(length_ + i) * n + j] = i == j ? -w_ : 0.0;
        }
      }
    }
    // An overflowed simulation (or sensitivity) is a refused step, not a cost for Ceres to
    // report about: the refinement never sees a non-finite number.
    const int rows = num_residuals();
    if (!AllFinite(residuals, rows)) return false;
    if (J_theta != nullptr && !AllFinite(J_theta, static_cast<size_t>(rows) * p)) return false;
    if (J_x != nullptr && !AllFinite(J_x, static_cast<size_t>(rows) * n)) return false;
    return true;
  }

  template <int N>
  struct End {
    std::array<double, N> x{};
    std::array<double, N*(N + 1)> S{};
    std::array<double, N * N> Sx{};
  };

  // The output rows of sample t from the state (x_i at x + i·xs) and, with the Jacobians, the
  // state sensitivities S (n x pd, row i at S + i·ss) and Sx (n x n, row i at Sx + i·sxs): the
  // residual, ∂ŷ/∂θ = ∂C/∂θ x + ∂D/∂θ u + C S and ∂ŷ/∂x0 = C Sx, robustified. C S is summed row
  // by row of S (contiguous in kk): each sum still runs over i in order.
  template <int N, int Cols>
  [[gnu::always_inline]] void OutputRow(const CachedDiscretization& cached, int t, const double* x,
                                        int xs, const double* S, int ss, const double* Sx, int sxs,
                                        double* residuals, double* J_theta, double* J_x) const {
    const DiscretizationSparsity& sp = cached.sp;
    const double* C = cached.dm.C.data();
    const double udt = ud_[t];
    double yhat = cached.dm.D(0, 0) * udt;
    for (int i = 0; i < N; ++i) yhat += C[i] * x[i * xs];
    residuals[t] = yhat - y_[t];
    if (J_theta != nullptr) {
      // (Sums in local arrays: through the output row the compiler must assume aliasing.)
      double* row = J_theta + static_cast<size_t>(t) * p_;
      for (int k = 0; k < p_; ++k) row[k] = sp.dD[k] * udt;
      const int nc = static_cast<int>(sp.dc_k.size());
      for (int e = 0; e < nc; ++e) row[sp.dc_k[e]] += sp.dc_value[e] * x[sp.dc_j[e] * xs];
      double acc[Cols] = {};
      for (int i = 0; i < N; ++i) {
        const double* s_row = S + i * ss;
        for (int kk = 0; kk < Cols; ++kk) acc[kk] += C[i] * s_row[kk];
      }
      const int pd = static_cast<int>(sp.dynamic.size());
      for (int kk = 0; kk < pd; ++kk) row[sp.dynamic[kk]] += acc[kk];
    }
    if (J_x != nullptr) {
      double acc[N] = {};
      for (int i = 0; i < N; ++i) {
        const double* sx_row = Sx + i * sxs;
        for (int j = 0; j < N; ++j) acc[j] += C[i] * sx_row[j];
      }
      std::copy(acc, acc + N, J_x + static_cast<size_t>(t) * N);
    }
    if (loss_ != nullptr) Robustify(t, residuals, J_theta, J_x);
  }

  // The general recursion, with Ad and ∂Ad/∂θ as dense fixed-size arrays (a continuous
  // structure's ZOH matrices are dense). Each entry's sum runs in the order of the per-entry
  // loops it replaced (∂Bd u, ∂Bd1 u1, then Ad's row, then ∂Ad x); an entry that is zero adds an
  // exact zero, so the numbers are those of a loop over the nonzeros.
  template <int N>
  void DenseRecursion(const CachedDiscretization& cached, const double* x_start, double* residuals,
                      double* J_theta, double* J_x, End<N>* end) const {
    constexpr int n = N, PD = N + 1;
    const DiscretizedModel& dm = cached.dm;
    const DiscretizationSparsity& sp = cached.sp;
    const int pd = static_cast<int>(sp.dynamic.size());
    double x[N], xn[N];
    for (int i = 0; i < n; ++i) x[i] = x_start[i];
    const bool frac = u1_ != nullptr;
    const bool need_s = J_theta != nullptr;
    const bool need_sx = J_x != nullptr;
    // Ad row-major; Bd, Bd1; ∂Bd/∂θ, ∂Bd1/∂θ (n x PD) and ∂Ad/∂θ (dA_t[(i·n + j)·PD + kk]) of the
    // dynamic parameters in S's layout, zero beyond pd (an empty ∂Bd1 adds nothing).
    std::array<double, N * N> Ad{};
    std::array<double, N> Bd{}, Bd1{};
    std::array<double, N * PD> dB_t{}, dB1_t{};
    std::array<double, N * N * PD> dA_t{};
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) Ad[i * n + j] = dm.Ad(i, j);
      Bd[i] = dm.Bd(i);
      if (frac) Bd1[i] = dm.Bd1(i);
    }
    for (int kk = 0; kk < pd; ++kk) {
      const int k = sp.dynamic[kk];
      for (int i = 0; i < n; ++i) {
        dB_t[i * PD + kk] = dm.dBd[k](i);
        if (frac && dm.dBd1[k].size() > 0) dB1_t[i * PD + kk] = dm.dBd1[k](i);
        for (int j = 0; j < n; ++j) dA_t[(i * n + j) * PD + kk] = dm.dAd[k](i, j);
      }
    }
    // S: n x pd sensitivity of the state to the parameters that enter the dynamics (row-major,
    // S[i*PD + kk] for parameter sp.dynamic[kk]); the others (numerator, feedthrough) leave the
    // state alone, so their S column is zero throughout. Sx: n x n sensitivity to x_start.
    // Double buffers: each sample writes the next sensitivities and swaps the pointers.
    std::array<double, N * PD> s_now{}, s_next{};
    std::array<double, N * N> sx_now{}, sx_next{};
    double *S = s_now.data(), *Sn = s_next.data(), *Sx = sx_now.data(), *Sxn = sx_next.data();
    for (int i = 0; i < n; ++i) Sx[i * n + i] = 1.0;
    for (int t = 0; t < length_; ++t) {
      const double ut = u_[t];
      const double u1t = frac ? u1_[t] : 0.0;
      OutputRow<N, PD>(cached, t, x, 1, S, PD, Sx, n, residuals, J_theta, J_x);
      // Sensitivities before the state update (they use x[t]): S⁺ = Ad S + ∂Ad/∂θ x + ∂Bd/∂θ u
      // (+ ∂Bd1/∂θ u1), Sx⁺ = Ad Sx; rows summed in local arrays.
      if (need_s) {
        for (int i = 0; i < n; ++i) {
          double row[PD];
          for (int kk = 0; kk < PD; ++kk) row[kk] = dB_t[i * PD + kk] * ut;
          if (frac) {
            for (int kk = 0; kk < PD; ++kk) row[kk] += dB1_t[i * PD + kk] * u1t;
          }
          for (int j = 0; j < n; ++j) {
            const double a = Ad[i * n + j];
            for (int kk = 0; kk < PD; ++kk) row[kk] += a * S[j * PD + kk];
          }
          for (int j = 0; j < n; ++j) {
            const double xj = x[j];
            for (int kk = 0; kk < PD; ++kk) row[kk] += dA_t[(i * n + j) * PD + kk] * xj;
          }
          std::copy(row, row + PD, Sn + i * PD);
        }
        std::swap(S, Sn);
      }
      if (need_sx) {
        for (int i = 0; i < n; ++i) {
          double row[N] = {};
          for (int j = 0; j < n; ++j) {
            const double a = Ad[i * n + j];
            for (int c = 0; c < n; ++c) row[c] += a * Sx[j * n + c];
          }
          std::copy(row, row + N, Sxn + i * n);
        }
        std::swap(Sx, Sxn);
      }
      for (int i = 0; i < n; ++i) {
        double v = Bd[i] * ut;
        if (frac) v += Bd1[i] * u1t;
        for (int j = 0; j < n; ++j) v += Ad[i * n + j] * x[j];
        xn[i] = v;
      }
      for (int i = 0; i < n; ++i) x[i] = xn[i];
    }
    std::copy(x, x + n, end->x.begin());
    std::copy(S, S + N * PD, end->S.begin());
    std::copy(Sx, Sx + N * N, end->Sx.begin());
  }

  // The recursion of the companion form's shift structure (DiscretizationSparsity::companion):
  // row i of the state, of S and of Sx at sample t is row 0 at sample t − i, so only row 0 is
  // computed, with the general recursion's operations in its order (its rows 1..n−1 are
  // 0·u + 1·(row i−1): the same numbers). The rows live in sliding windows (x: one value a row,
  // S and Sx: n): each sample's new row 0 is written just above the current rows and the window
  // moves up by one, with one copy of its n rows back to the bottom every kWindow samples.
  template <int N, bool kJacobians>
  void ShiftRecursion(const CachedDiscretization& cached, const double* x_start, double* residuals,
                      double* J_theta, double* J_x, End<N>* end) const {
    constexpr int kWindow = 64, kRows = kWindow + N, kJRows = kJacobians ? kRows : 1;
    const DiscretizationSparsity& sp = cached.sp;
    const int pd = static_cast<int>(sp.dynamic.size());
    std::array<double, kRows> xw{};
    std::array<double, kJRows * N> sw{}, sxw{};
    int top = kWindow;  // row i of the current sample: xw[top + i], sw[(top + i)·N], sxw[...]
    for (int i = 0; i < N; ++i) {
      xw[top + i] = x_start[i];
      if (kJacobians) sxw[(top + i) * N + i] = 1.0;
    }
    const double* a0 = sp.a0.data();
    const double b0 = cached.dm.Bd(0);
    // ∂Bd(0)/∂θ and row 0 of ∂Ad/∂θ transposed (dA_t[j·N + kk]) of the dynamic parameters,
    // zero beyond pd.
    std::array<double, N> dB{};
    std::array<double, N * N> dA_t{};
    for (int kk = 0; kk < pd; ++kk) {
      dB[kk] = sp.dB0[kk];
      for (int j = 0; j < N; ++j) dA_t[j * N + kk] = sp.dA0[kk * N + j];
    }
    for (int t = 0; t < length_; ++t) {
      const double ut = u_[t];
      OutputRow<N, N>(cached, t, xw.data() + top, 1, sw.data() + top * N, N, sxw.data() + top * N,
                      N, residuals, J_theta, J_x);
      if (top == 0) {
        std::copy(xw.begin(), xw.begin() + N, xw.begin() + kWindow);
        if (kJacobians) {
          std::copy(sw.begin(), sw.begin() + N * N, sw.begin() + kWindow * N);
          std::copy(sxw.begin(), sxw.begin() + N * N, sxw.begin() + kWindow * N);
        }
        top = kWindow;
      }
      const double* x = xw.data() + top;
      double v = b0 * ut;
      for (int j = 0; j < N; ++j) v += a0[j] * x[j];
      xw[top - 1] = v;
      if (kJacobians) {
        // S⁺ row 0 = ∂Bd(0) u + a0 S + ∂Ad(0,:) x; Sx⁺ row 0 = a0 Sx.
        const double* S = sw.data() + top * N;
        const double* Sx = sxw.data() + top * N;
        double Sn[N], Sxn[N] = {};
        for (int kk = 0; kk < N; ++kk) Sn[kk] = dB[kk] * ut;
        for (int j = 0; j < N; ++j) {
          const double a = a0[j];
          for (int kk = 0; kk < N; ++kk) Sn[kk] += a * S[j * N + kk];
          for (int c = 0; c < N; ++c) Sxn[c] += a * Sx[j * N + c];
        }
        for (int j = 0; j < N; ++j) {
          const double xj = x[j];
          for (int kk = 0; kk < N; ++kk) Sn[kk] += dA_t[j * N + kk] * xj;
        }
        std::copy(Sn, Sn + N, sw.data() + (top - 1) * N);
        std::copy(Sxn, Sxn + N, sxw.data() + (top - 1) * N);
      }
      --top;
    }
    for (int i = 0; i < N; ++i) {
      end->x[i] = xw[top + i];
      if (!kJacobians) continue;
      for (int kk = 0; kk < N; ++kk) end->S[i * (N + 1) + kk] = sw[(top + i) * N + kk];
      for (int j = 0; j < N; ++j) end->Sx[i * N + j] = sxw[(top + i) * N + j];
    }
  }

  // The robust loss (not owned; null: least squares) on output residual t, in place: r → sign(r)
  // sqrt(ρ(r²)) and its Jacobian rows by the exact derivative ρ'(r²)|r|/sqrt(ρ(r²)) (sqrt(ρ'(0))
  // at r = 0, where ρ(s) ≈ ρ'(0) s), so the solver's ½Σr̃² is ½Σρ(r²).
  void Robustify(int t, double* residuals, double* J_theta, double* J_x) const {
    const double r = residuals[t];
    double rho[3];
    loss_->Evaluate(r * r, rho);
    const double root = std::sqrt(rho[0]);
    const double scale = root > 0 ? rho[1] * std::abs(r) / root : std::sqrt(rho[1]);
    residuals[t] = std::copysign(root, r);
    if (J_theta != nullptr) {
      double* row = J_theta + static_cast<size_t>(t) * p_;
      for (int k = 0; k < p_; ++k) row[k] *= scale;
    }
    if (J_x != nullptr) {
      double* row = J_x + static_cast<size_t>(t) * n_;
      for (int j = 0; j < n_; ++j) row[j] *= scale;
    }
  }

  const ceres::LossFunction* loss_;
  DiscretizationCache* cache_;
  int n_, p_;
  const double* u_;
  const double* y_;
  int length_;
  bool has_next_;
  double w_;
  const double* u1_;
  const double* ud_;
  bool shift_recursion_ = true;
};

// r = R (z − z*) over the concatenated parameter blocks: the compressed least-squares problem with
// the normal equations RᵀR of the full one (for the covariance).
class CompressedCost : public ceres::CostFunction {
 public:
  CompressedCost(const Eigen::MatrixXd& R, const std::vector<Eigen::VectorXd>& z_star,
                 const std::vector<int>& sizes)
      : R_(R), sizes_(sizes) {
    for (const auto& v : z_star) z_star_.push_back(v);
    set_num_residuals(static_cast<int>(R.rows()));
    for (int s : sizes) mutable_parameter_block_sizes()->push_back(s);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int P = static_cast<int>(R_.cols());
    Eigen::VectorXd dz(P);
    int off = 0;
    for (size_t b = 0; b < sizes_.size(); ++b) {
      for (int i = 0; i < sizes_[b]; ++i) dz[off + i] = parameters[b][i] - z_star_[b][i];
      off += sizes_[b];
    }
    Eigen::Map<Eigen::VectorXd>(residuals, P) = R_ * dz;
    if (jacobians != nullptr) {
      off = 0;
      for (size_t b = 0; b < sizes_.size(); ++b) {
        if (jacobians[b] != nullptr) {
          for (int row = 0; row < P; ++row) {
            for (int i = 0; i < sizes_[b]; ++i)
              jacobians[b][row * sizes_[b] + i] = R_(row, off + i);
          }
        }
        off += sizes_[b];
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd R_;
  std::vector<Eigen::VectorXd> z_star_;
  std::vector<int> sizes_;
};

}  // namespace

Eigen::MatrixXd NormalMatrix(ceres::Problem* problem, const std::vector<double*>& blocks) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  eo.num_threads = 1;
  ceres::CRSMatrix J;
  problem->Evaluate(eo, nullptr, nullptr, nullptr, &J);
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(J.num_cols, J.num_cols);
  for (int row = 0; row < J.num_rows; ++row) {
    for (int a = J.rows[row]; a < J.rows[row + 1]; ++a) {
      for (int b = a; b < J.rows[row + 1]; ++b)
        JtJ(J.cols[a], J.cols[b]) += J.values[a] * J.values[b];
    }
  }
  return JtJ.selfadjointView<Eigen::Upper>();
}

ceres::Solver::Options SolverOptions(const RefineOptions& o, bool sparse, int max_iterations,
                                     Eigen::Index num_residuals) {
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // Dense: QR for short records (robust for ill-conditioned Jacobians such as the DaISy sets);
  // for long records the normal equations (a few parameters, Jacobi-scaled) are exact enough and
  // an order of magnitude cheaper than a Householder QR of a 10^5-row matrix.
  constexpr Eigen::Index kNormalEquationsResiduals = 20000;
  so.linear_solver_type = sparse ? ceres::SPARSE_NORMAL_CHOLESKY
                          : num_residuals > kNormalEquationsResiduals ? ceres::DENSE_NORMAL_CHOLESKY
                                                                      : ceres::DENSE_QR;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = o.function_tolerance;
  so.parameter_tolerance = o.parameter_tolerance;
  so.gradient_tolerance = o.gradient_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  return so;
}

Eigen::VectorXd ShiftInput(const Eigen::VectorXd& u, int samples) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(u.size());
  if (samples < u.size()) v.tail(u.size() - samples) = u.head(u.size() - samples);
  return v;
}

StructureInputs InputsFor(const ModelStructure& s, const Eigen::VectorXd& u) {
  StructureInputs in;
  in.original = &u;
  if (!s.has_delay()) return in;
  in.shifted = true;
  in.u0 = ShiftInput(u, s.delay_samples);
  if (s.has_fractional_delay()) {
    in.fractional = true;
    in.u1 = ShiftInput(u, s.delay_samples + 1);
    // The feedthrough sees u(t_k − τ), the value held since (k−d−1)Ts when ε > 0.
    in.feedthrough_on_u1 = s.delay_fraction > 0.0 && !s.fit_delay;
  }
  return in;
}

Eigen::VectorXd SimulateStructure(const ModelStructure& s, const Eigen::VectorXd& theta,
                                  const Eigen::VectorXd& x0, const Eigen::VectorXd& u) {
  const DiscretizedModel dm = Discretize(s, theta.data());
  const Eigen::Index n = dm.n;
  if (s.has_delay()) {
    const StructureInputs in = InputsFor(s, u);
    Eigen::VectorXd y(u.size());
    Eigen::VectorXd x = x0, xn(n);
    for (Eigen::Index k = 0; k < u.size(); ++k) {
      y[k] = dm.C.row(0).dot(x) + dm.D(0, 0) * in.ud()[k];
      xn.noalias() = dm.Ad * x + dm.Bd.col(0) * in.u()[k];
      if (in.u1_ptr() != nullptr) xn += dm.Bd1.col(0) * in.u1_ptr()[k];
      x.swap(xn);
    }
    return y;
  }
  Eigen::VectorXd y(u.size());
  Eigen::VectorXd x = x0, xn(n);
  for (Eigen::Index k = 0; k < u.size(); ++k) {
    y[k] = dm.C.row(0).dot(x) + dm.D(0, 0) * u[k];
    xn.noalias() = dm.Ad * x + dm.Bd.col(0) * u[k];
    x.swap(xn);
  }
  return y;
}

StructureSensitivity SimulateStructureSensitivity(const ModelStructure& s,
                                                  const Eigen::VectorXd& theta,
                                                  const Eigen::VectorXd& x0,
                                                  const Eigen::VectorXd& u, bool shift_recursion) {
  const int n = s.order, p = s.num_params();
  const Eigen::Index N = u.size();
  VSDS_CHECK(theta.size() == p && x0.size() == n, "SimulateStructureSensitivity: sizes");
  DiscretizationCache cache(s);
  const StructureInputs in = InputsFor(s, u);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(N);  // y = 0: the residual is the output
  SegmentCost cost(&cache, n, p, in.u(), zero.data(), static_cast<int>(N), false, 0.0, in.u1_ptr(),
                   in.ud());
  cost.UseShiftRecursion(shift_recursion);
  // Written in place (Ceres's row-major Jacobian layout): no N x (p + n) copies.
  StructureSensitivity r;
  r.y.resize(N);
  r.d_theta.resize(N, p);
  r.d_x0.resize(N, n);
  const double* params[2] = {theta.data(), x0.data()};
  double* jacobians[2] = {r.d_theta.data(), r.d_x0.data()};
  VSDS_CHECK(cost.Evaluate(params, r.y.data(), jacobians), "SimulateStructureSensitivity");
  return r;
}

Eigen::VectorXd EstimateStructureInitialState(const ModelStructure& s, const Eigen::VectorXd& theta,
                                              const Eigen::VectorXd& u, const Eigen::VectorXd& y) {
  const DiscretizedModel dm = Discretize(s, theta.data());
  if (!s.has_delay()) return EstimateInitialState(dm.Ad, dm.Bd, dm.C, dm.D, u, y);
  // The free response fitted to what the forced response (through the delay) leaves: the same
  // least squares with the input's contribution removed beforehand (B = 0, D = 0 there).
  const Eigen::VectorXd forced = SimulateStructure(s, theta, Eigen::VectorXd::Zero(dm.n), u);
  return EstimateInitialState(dm.Ad, Eigen::MatrixXd::Zero(dm.n, 1), dm.C,
                              Eigen::MatrixXd::Zero(1, 1), u, y - forced);
}

namespace {

// The per-sample loss of the options (null: least squares). Ceres' own loss functions; the
// SegmentCosts apply them sample by sample and do not own them.
std::unique_ptr<ceres::LossFunction> MakeLoss(const RefineOptions& o) {
  switch (o.robust_loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(o.robust_scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(o.robust_scale);
  }
  return nullptr;
}

// ½Σρ(r²) (½Σr² without a loss) of the structure at θ from x0 on the experiments.
double Cost(const ModelStructure& s, const Eigen::VectorXd& theta,
            const std::vector<SubspaceExperiment>& experiments, const Eigen::MatrixXd& x0,
            const ceres::LossFunction* loss) {
  double cost = 0;
  for (size_t e = 0; e < experiments.size(); ++e) {
    const Eigen::VectorXd r =
        SimulateStructure(s, theta, x0.col(static_cast<Eigen::Index>(e)), *experiments[e].u) -
        *experiments[e].y;
    if (loss == nullptr) {
      cost += 0.5 * r.squaredNorm();
      continue;
    }
    for (Eigen::Index k = 0; k < r.size(); ++k) {
      double rho[3];
      loss->Evaluate(r[k] * r[k], rho);
      cost += 0.5 * rho[0];
    }
  }
  return cost;
}

// The delay fraction stays in [0, 1]; beyond it the integer part changes (identify.cc).
void BoundDelay(const ModelStructure& s, ceres::Problem* problem, double* theta) {
  if (!s.fit_delay) return;
  problem->SetParameterLowerBound(theta, s.delay_param_index(), 0.0);
  problem->SetParameterUpperBound(theta, s.delay_param_index(), 1.0);
}

// The multiple-shooting solve (refine.h): segments of options.segment_samples, each with its
// start state as a parameter block, tied by weighted continuity residuals. On success r->theta
// and r->x0 hold its result (the single-shooting polish starts there).
void MultipleShooting(const ModelStructure& s, const Eigen::VectorXd& theta0,
                      const std::vector<SubspaceExperiment>& experiments,
                      const std::vector<StructureInputs>& inputs, const Eigen::MatrixXd& x0_init,
                      const RefineOptions& options, const ceres::LossFunction* loss,
                      Eigen::Index total, RefineResult* r) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = s.order, p = s.num_params();
  const int num_exp = static_cast<int>(experiments.size());
  const int L = options.segment_samples;
  r->used_multiple_shooting = true;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  DiscretizationCache cache(s);
  ceres::Problem problem(po);
  Eigen::VectorXd theta = theta0;
  const StateSpaceModel m0 = ModelFor(s, theta0);
  const double w = options.continuity_weight * std::sqrt(double(L)) * std::max(m0.C.norm(), 1e-12);
  const DiscretizedModel dm0 = Discretize(s, theta0.data());
  // Segment start states by simulating the start model (continuity holds at the start); the
  // last segment of each experiment takes the rest.
  std::vector<std::vector<Eigen::VectorXd>> states(num_exp);
  for (int e = 0; e < num_exp; ++e) {
    const Eigen::Index N = experiments[e].u->size();
    const int segs = static_cast<int>(std::max<Eigen::Index>(1, N / L));
    Eigen::VectorXd x = x0_init.col(e);
    Eigen::Index k = 0;
    const StructureInputs& in = inputs[e];
    for (int j = 0; j < segs; ++j) {
      states[e].push_back(x);
      const Eigen::Index end = j + 1 == segs ? N : k + L;
      for (; k < end; ++k) {
        x = dm0.Ad * x + dm0.Bd.col(0) * in.u()[k];
        if (in.u1_ptr() != nullptr) x += dm0.Bd1.col(0) * in.u1_ptr()[k];
      }
    }
  }
  for (int e = 0; e < num_exp; ++e) {
    const Eigen::Index N = experiments[e].u->size();
    const int segs = static_cast<int>(states[e].size());
    const StructureInputs& in = inputs[e];
    for (int j = 0; j < segs; ++j) {
      const Eigen::Index begin = static_cast<Eigen::Index>(j) * L;
      const int length = static_cast<int>(j + 1 == segs ? N - begin : L);
      const bool has_next = j + 1 < segs;
      auto* cost = new SegmentCost(
          &cache, n, p, in.u() + begin, experiments[e].y->data() + begin, length, has_next, w,
          in.u1_ptr() != nullptr ? in.u1_ptr() + begin : nullptr, in.ud() + begin, loss);
      std::vector<double*> blocks{theta.data(), states[e][j].data()};
      if (has_next) blocks.push_back(states[e][j + 1].data());
      problem.AddResidualBlock(cost, nullptr, blocks);
      ++r->segments;
    }
  }
  BoundDelay(s, &problem, theta.data());
  ceres::Solver::Summary summary;
  ceres::Solve(SolverOptions(options, true, options.max_iterations, total), &problem, &summary);
  r->multiple_shooting_iterations = static_cast<int>(summary.iterations.size()) - 1;
  r->ceres_full_report = "Multiple shooting:\n" + summary.FullReport();
  if (summary.IsSolutionUsable() && theta.allFinite()) {
    r->theta = theta;
    for (int e = 0; e < num_exp; ++e) r->x0.col(e) = states[e][0];
  }
  r->multiple_shooting_seconds = SecondsSince(t0);
}

// The single-shooting problem: θ and one initial state per experiment, one residual block per
// experiment. Its blocks point into theta and x0, so it is built in place and never copied.
struct SingleShootingProblem {
  DiscretizationCache cache;
  ceres::Problem problem;
  Eigen::VectorXd theta;
  std::vector<Eigen::VectorXd> x0;
  std::vector<const SegmentCost*> costs;  // one per experiment (owned by the problem)

  SingleShootingProblem(const ModelStructure& s, const std::vector<SubspaceExperiment>& experiments,
                        const std::vector<StructureInputs>& inputs, const RefineResult& start,
                        const ceres::LossFunction* loss)
      : cache(s), problem(Options()), theta(start.theta) {
    const int n = s.order, p = s.num_params();
    for (Eigen::Index e = 0; e < start.x0.cols(); ++e) x0.push_back(start.x0.col(e));
    for (size_t e = 0; e < experiments.size(); ++e) {
      const StructureInputs& in = inputs[e];
      auto* cost = new SegmentCost(&cache, n, p, in.u(), experiments[e].y->data(),
                                   static_cast<int>(experiments[e].u->size()), false, 0.0,
                                   in.u1_ptr(), in.ud(), loss);
      costs.push_back(cost);
      problem.AddResidualBlock(cost, nullptr, theta.data(), x0[e].data());
    }
    BoundDelay(s, &problem, theta.data());
  }
  static ceres::Problem::Options Options() {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    return po;
  }
};

// JᵀJ of the single-shooting problem (NormalMatrix's number, bit for bit): each experiment's
// cost function evaluated into one reused residual and Jacobian buffer, and the products summed
// in NormalMatrix's order (rows in block order; in each row θ's columns, then x0[e]'s at
// p + n·e; entry (a, b ≥ a) += J_a·J_b). Problem::Evaluate's CRS Jacobian is built and then
// copied (values and column indices) into a CRSMatrix: on the 200 000-sample chirp that was a
// ninth of the end-to-end page faults. A refused evaluation is left to NormalMatrix, as before.
Eigen::MatrixXd SingleShootingNormalMatrix(SingleShootingProblem* ssp, int p, int n,
                                           const std::vector<double*>& blocks) {
  const int num_exp = static_cast<int>(ssp->costs.size());
  const int P = p + n * num_exp, w = p + n;
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(P, P);
  std::vector<double> residuals, jt, jx, v(static_cast<size_t>(w));
  std::vector<int> col(static_cast<size_t>(w));
  for (int e = 0; e < num_exp; ++e) {
    const SegmentCost& cost = *ssp->costs[e];
    const size_t rows = static_cast<size_t>(cost.num_residuals());
    residuals.resize(rows);
    jt.resize(rows * p);
    jx.resize(rows * n);
    const double* params[2] = {ssp->theta.data(), ssp->x0[e].data()};
    double* jacobians[2] = {jt.data(), jx.data()};
    if (!cost.Evaluate(params, residuals.data(), jacobians)) {
      return NormalMatrix(&ssp->problem, blocks);
    }
    for (int k = 0; k < p; ++k) col[k] = k;
    for (int j = 0; j < n; ++j) col[p + j] = p + n * e + j;
    for (size_t t = 0; t < rows; ++t) {
      for (int k = 0; k < p; ++k) v[k] = jt[t * p + k];
      for (int j = 0; j < n; ++j) v[p + j] = jx[t * n + j];
      for (int a = 0; a < w; ++a) {
        for (int b = a; b < w; ++b) JtJ(col[a], col[b]) += v[a] * v[b];
      }
    }
  }
  return JtJ.selfadjointView<Eigen::Upper>();
}

// The covariance is (JᵀJ)⁻¹ at the optimum, scaled by σ² = 2·cost/(N − P). JᵀJ of a long record is
// formed once from the problem's Jacobian (one evaluation), factored JᵀJ = RᵀR, and
// ceres::Covariance runs on the equivalent compressed problem r = R (z − z*), which has the same
// normal equations but P residuals instead of 10^5: same result, without a dense SVD of the full
// Jacobian. With a robust loss J is the robustified Jacobian (outliers down-weighted), the usual
// sandwich-free approximation of an M-estimate's covariance.
void Covariance(SingleShootingProblem* ssp, int p, int n, Eigen::Index total, double final_cost,
                RefineResult* r) {
  const auto t2 = std::chrono::steady_clock::now();
  std::vector<double*> blocks{ssp->theta.data()};
  std::vector<int> sizes{p};
  for (auto& x : ssp->x0) {
    blocks.push_back(x.data());
    sizes.push_back(n);
  }
  const Eigen::MatrixXd JtJ = SingleShootingNormalMatrix(ssp, p, n, blocks);
  Eigen::LLT<Eigen::MatrixXd> llt(JtJ);
  r->covariance_message = "rank-deficient Jacobian: parameters not identifiable from these data";
  if (llt.info() == Eigen::Success) {
    const Eigen::MatrixXd R = llt.matrixU();
    ceres::Problem::Options cpo;
    cpo.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem compressed(cpo);
    std::vector<Eigen::VectorXd> z;
    for (size_t i = 0; i < blocks.size(); ++i)
      z.emplace_back(Eigen::Map<Eigen::VectorXd>(blocks[i], sizes[i]));
    std::vector<double*> zb;
    for (auto& v : z) zb.push_back(v.data());
    compressed.AddResidualBlock(new CompressedCost(R, z, sizes), nullptr, zb);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs{{zb[0], zb[0]}};
    if (cov.Compute(pairs, &compressed)) {
      Eigen::MatrixXd C(p, p);
      cov.GetCovarianceBlock(zb[0], zb[0], C.data());  // row-major, symmetric
      const double dof = std::max<double>(1.0, static_cast<double>(total - r->num_parameters));
      const double sigma2 = 2.0 * final_cost / dof;
      r->theta_covariance = C * sigma2;
      r->covariance_ok = r->theta_covariance.allFinite();
      r->covariance_message = r->covariance_ok ? "ok" : "non-finite covariance";
    }
  }
  r->covariance_seconds = SecondsSince(t2);
}

}  // namespace

RefineResult Refine(const ModelStructure& s, const Eigen::VectorXd& theta0,
                    const std::vector<SubspaceExperiment>& experiments,
                    const Eigen::MatrixXd& x0_init, const RefineOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(err);
  if (options.robust_loss != RobustLoss::kNone && !(options.robust_scale > 0)) {
    throw InputError("a robust loss needs a scale > 0 (RefineOptions::robust_scale)");
  }
  // Library code never prints: Ceres reports through glog (e.g. a rank-deficient covariance, which
  // we return as covariance_message instead), so its messages below FATAL are silenced.
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, google::GLOG_FATAL);
  FLAGS_logtostderr = false;
  const int n = s.order, p = s.num_params();
  const int num_exp = static_cast<int>(experiments.size());
  VSDS_CHECK(theta0.size() == p, "Refine: θ0 size");
  VSDS_CHECK(x0_init.rows() == n && x0_init.cols() == num_exp, "Refine: x0 shape");
  RefineResult r;
  r.theta = theta0;
  r.x0 = x0_init;
  Eigen::Index longest = 0, total = 0;
  for (const auto& e : experiments) {
    longest = std::max(longest, e.u->size());
    total += e.u->size();
  }
  r.num_residuals = static_cast<int>(total);
  r.num_parameters = p + n * num_exp;
  bool multiple =
      options.shooting == Shooting::kMultiple ||
      (options.shooting == Shooting::kAuto && longest > options.auto_multiple_shooting_samples);
  if (multiple && longest < 2 * options.segment_samples) multiple = false;  // one segment = single
  std::vector<StructureInputs> inputs;
  for (const auto& e : experiments) inputs.push_back(InputsFor(s, *e.u));
  const std::unique_ptr<ceres::LossFunction> loss = MakeLoss(options);
  if (multiple)
    MultipleShooting(s, theta0, experiments, inputs, x0_init, options, loss.get(), total, &r);

  // ---- Single shooting (the whole fit, or the polish after multiple shooting) ----
  const auto t1 = std::chrono::steady_clock::now();
  SingleShootingProblem ssp(s, experiments, inputs, r, loss.get());
  r.initial_cost =
      Cost(s, theta0, experiments, x0_init, loss.get());  // at the start, for the report
  ceres::Solver::Summary summary;
  ceres::Solve(
      SolverOptions(options, false,
                    multiple ? options.polish_max_iterations : options.max_iterations, total),
      &ssp.problem, &summary);
  r.single_shooting_iterations = static_cast<int>(summary.iterations.size()) - 1;
  r.single_shooting_seconds = SecondsSince(t1);
  if (!summary.IsSolutionUsable() || !ssp.theta.allFinite()) {
    throw ComputationError("output-error refinement failed (" +
                           std::string(ceres::TerminationTypeToString(summary.termination_type)) +
                           "): " + OneLine(summary.message) +
                           (std::isfinite(r.initial_cost)
                                ? std::string()
                                : " (the start model's simulation is not finite)"));
  }
  r.theta = ssp.theta;
  for (int e = 0; e < num_exp; ++e) r.x0.col(e) = ssp.x0[e];
  r.final_cost = summary.final_cost;
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.termination = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " +
                  OneLine(summary.message);
  r.ceres_brief_report = summary.BriefReport();
  r.ceres_full_report +=
      (r.ceres_full_report.empty() ? "" : "\nSingle shooting:\n") + summary.FullReport();
  if (options.compute_covariance) {
    Covariance(&ssp, p, n, total, summary.final_cost, &r);
  } else {
    r.covariance_message = "not requested";
  }
  return r;
}

}  // namespace vsds::identify
