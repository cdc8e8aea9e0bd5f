#pragma once
// Internal (Ceres). Output-error refinement with Ceres: minimizes Σ_e Σ_k (ŷ_e[k](θ, x0_e) −
// y_e[k])², ŷ simulated (not predicted) by the model of structure `s` at parameters θ from the
// initial state x0_e of each experiment. Continuous structures are simulated through their exact
// ZOH discretization at the data's sample time (the discretization is differentiated with jets; the
// long simulation propagates the state sensitivities ∂x/∂θ, ∂x/∂x0 analytically alongside the
// state, so every derivative is exact and no finite difference touches the record).
//
// With options.robust_loss each output residual r_k enters as sign(r)·sqrt(ρ(r²)) (ρ Ceres'
// HuberLoss or CauchyLoss of scale options.robust_scale) with the exact derivative
// ρ'(r²)·|r|/sqrt(ρ(r²)) · ∂r/∂θ, so the solver minimizes ½Σρ(r_k²) sample by sample (a Ceres
// loss on a residual block would act on the block's whole squared norm, i.e. a whole record).
// An evaluation whose discretization or simulation is not finite is refused as a step; a solve
// that cannot move from a non-finite start is a ComputationError.
//
// Single shooting: one residual block per experiment, parameters θ and x0_e (dense QR).
// Multiple shooting: each experiment is cut into segments of `segment_samples`; every segment's
// initial state is a parameter block, and a weighted continuity residual w·(x_end,j − x_start,j+1)
// ties consecutive segments. The Jacobian is block-banded (θ is shared, segment states couple only
// neighbours), and its normal equations go through SuiteSparse (SPARSE_NORMAL_CHOLESKY). Each
// segment's simulation only runs over a short horizon, which keeps the cost surface of a lightly
// damped plant on a long record smooth (single shooting has many local minima there). It is
// followed by a short single-shooting polish so that the reported model and fit are those of one
// continuous simulation.
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Dense>
#include <algorithm>
#include <string>
#include <type_traits>
#include <vector>

#include "identify/internal/model_structure.h"
#include "identify/refine_types.h"
#include "identify/subspace.h"

namespace vsds::identify {

// The zero pattern of a discretization (Discretize at one θ), which the sensitivity recursions of
// the output-error (SegmentCost) and prediction-error (prediction_error.h) refinements skip: the
// discrete companion structure's Ad has 2n − 1 nonzeros of n², its numerator and feedthrough
// parameters do not enter Ad, Bd or Bd1, and ∂Ad/∂θ of a denominator parameter lives in the first
// row. That takes the recursion from O(n²·p) to O(n²) per sample there (measured end to end: DaISy
// flutter order 8, 142 → 53 ms; identify_bench BM_IdentifyDiscreteOrder8_600, 66 → 29-41 ms), and
// the output-error recursion goes further on the companion form's shift structure (`companion`
// below: O(n·p)), while a continuous structure's dense ZOH matrices take SegmentCost's dense loops
// (fixed-size arrays; a sparse loop over a dense matrix only adds overhead there). The pattern is
// recomputed for every θ, and S restarts at zero in every evaluation, so a parameter whose
// derivatives vanish at this θ has a zero sensitivity over the whole evaluation: skipping it is
// exact.
struct DiscretizationSparsity {
  std::vector<int> row_begin, a_col;  // CSR of Ad (row i: entries row_begin[i]..row_begin[i+1])
  std::vector<double> a_value;
  std::vector<int> dynamic;  // parameters with a nonzero ∂Ad, ∂Bd or ∂Bd1
  struct Entry {
    int i, j;
    double value;
  };
  std::vector<std::vector<Entry>> dA;  // nonzeros of ∂Ad/∂θ for each dynamic parameter
  // The output map's derivatives for every parameter: the nonzeros of ∂C/∂θ_k (entry e: parameter
  // dc_k[e], state dc_j[e], value dc_value[e]; parameter k's are e in dc_begin[k]..dc_begin[k+1],
  // in order) and ∂D/∂θ_k. Only the numerator and
  // feedthrough enter them (one entry each in the structures of model_structure.h), so
  // ∂ŷ/∂θ_k = ∂C/∂θ_k x + ∂D/∂θ_k u costs one product where the dense sum took n + 1 for every
  // one of the p parameters; the skipped terms are exact zeros.
  std::vector<int> dc_begin, dc_k, dc_j;
  std::vector<double> dc_value;
  std::vector<double> dD;
  // The shift structure of the discrete companion form (model_structure.h): Ad's rows 1..n−1 are
  // the unit shift (Ad(i, i−1) = 1, nothing else), Bd, ∂Bd/∂θ and ∂Ad/∂θ vanish below row 0, and
  // there is no Bd1. Then x_i[t] = x_0[t−i], and so for the sensitivities: only row 0 of the
  // recursion is computed and the other rows are the previous ones (refine.cc's companion path),
  // n times less work. Row 0 dense: a0 = Ad's first row, dA0 (pd x n, row-major) = row 0 of
  // ∂Ad/∂θ of each dynamic parameter, dB0 = ∂Bd(0)/∂θ of each (zeros included: an exact zero
  // adds nothing the sparse sums skip).
  bool companion = false;
  std::vector<double> a0, dA0, dB0;
};
DiscretizationSparsity ComputeSparsity(const DiscretizedModel& dm);

// out = Ad M over the nonzeros of Ad (sp's CSR), M and out N x Cols row-major: the sensitivity
// recursions' propagation of their state sensitivities, once per sample (inlined there: GCC
// otherwise calls it out of line from every order's recursion). With the companion form's shift
// structure rows 1..N−1 of Ad M are rows 0..N−2 of M (0 + 1·m: the same numbers), copied.
template <int N, int Cols>
[[gnu::always_inline]] inline void TimesAd(const DiscretizationSparsity& sp, const double* M,
                                           double* out) {
  if (sp.companion) {
    double row[Cols] = {};
    for (int j = 0; j < N; ++j) {
      const double a = sp.a0[j];
      for (int c = 0; c < Cols; ++c) row[c] += a * M[j * Cols + c];
    }
    std::copy(M, M + (N - 1) * Cols, out + Cols);
    std::copy(row, row + Cols, out);
    return;
  }
  for (int i = 0; i < N; ++i) {
    // Summed in a local row (through `out` the compiler must assume it aliases M: no vectors).
    double row[Cols] = {};
    for (int e = sp.row_begin[i]; e < sp.row_begin[i + 1]; ++e) {
      const double a = sp.a_value[e];
      const double* m_row = M + sp.a_col[e] * Cols;
      for (int c = 0; c < Cols; ++c) row[c] += a * m_row[c];
    }
    std::copy(row, row + Cols, out + i * Cols);
  }
}

// f(std::integral_constant<int, n>()) for the model order n (1..kMaxOrder): the sensitivity
// recursions are compiled once per order, so their per-sample loops over the state have fixed
// trip counts the compiler unrolls and vectorizes.
template <typename F>
auto WithOrder(int n, F f) {
  static_assert(kMaxOrder == 8, "one instance per order");
  switch (n) {
    case 1:
      return f(std::integral_constant<int, 1>());
    case 2:
      return f(std::integral_constant<int, 2>());
    case 3:
      return f(std::integral_constant<int, 3>());
    case 4:
      return f(std::integral_constant<int, 4>());
    case 5:
      return f(std::integral_constant<int, 5>());
    case 6:
      return f(std::integral_constant<int, 6>());
    case 7:
      return f(std::integral_constant<int, 7>());
    default:
      return f(std::integral_constant<int, 8>());
  }
}

// θ0: start (from ParametersFromModel); x0_init: n x experiments start states.
RefineResult Refine(const ModelStructure& s, const Eigen::VectorXd& theta0,
                    const std::vector<SubspaceExperiment>& experiments,
                    const Eigen::MatrixXd& x0_init, const RefineOptions& options);

// Simulated output of the structure's discrete model from x0 (with its input delay: inputs
// before the record's start are taken as 0).
Eigen::VectorXd SimulateStructure(const ModelStructure& s, const Eigen::VectorXd& theta,
                                  const Eigen::VectorXd& x0, const Eigen::VectorXd& u);

// The simulated output of SimulateStructure and its exact derivatives with respect to θ (N × p)
// and x0 (N × n), from the sensitivity recursion the refinement's Jacobian uses (one segment).
// Row-major: the layout the sensitivity recursion writes (Ceres's), so it fills them in place.
struct StructureSensitivity {
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::VectorXd y;
  RowMajorMatrix d_theta, d_x0;
};
// `shift_recursion` false forces the general (dense) recursion where the refinement would take the
// companion form's shift recursion (DiscretizationSparsity::companion): the reference the tests
// hold the shift recursion to.
StructureSensitivity SimulateStructureSensitivity(const ModelStructure& s,
                                                  const Eigen::VectorXd& theta,
                                                  const Eigen::VectorXd& x0,
                                                  const Eigen::VectorXd& u,
                                                  bool shift_recursion = true);

// The Levenberg-Marquardt options of every output-error refinement (SISO and MIMO): silent and
// single-threaded, the options' tolerances, `max_iterations`; dense QR for short records,
// normal equations beyond 2·10^4 residuals, sparse normal Cholesky (SuiteSparse) when `sparse`.
ceres::Solver::Options SolverOptions(const RefineOptions& o, bool sparse, int max_iterations,
                                     Eigen::Index num_residuals);

// JᵀJ of the problem's Jacobian at its current parameters, columns in the order of `blocks` (all
// of the problem's parameter blocks): one evaluation, for the parameter covariances.
Eigen::MatrixXd NormalMatrix(ceres::Problem* problem, const std::vector<double*>& blocks);

// u delayed by `samples` whole samples, zeros before the start: v[k] = u[k − samples].
Eigen::VectorXd ShiftInput(const Eigen::VectorXd& u, int samples);

// The inputs the recursion of structure `s` sees for one record: u[k−d] (on Bd), u[k−d−1] (on
// Bd1, fractional delay only) and the input the feedthrough D sees. Pointers are computed on
// access, so the struct can be moved freely; it points into `u`, which must outlive it.
struct StructureInputs {
  const Eigen::VectorXd* original = nullptr;
  bool shifted = false, fractional = false, feedthrough_on_u1 = false;
  Eigen::VectorXd u0, u1;  // u[k−d], u[k−d−1] (empty when not needed)
  const double* u() const { return shifted ? u0.data() : original->data(); }
  const double* u1_ptr() const { return fractional ? u1.data() : nullptr; }
  const double* ud() const { return feedthrough_on_u1 ? u1.data() : u(); }
};
StructureInputs InputsFor(const ModelStructure& s, const Eigen::VectorXd& u);

// Least-squares initial state of the structure's model on one record (EstimateInitialState of
// subspace.h, with the forced response simulated through the structure's input delay).
Eigen::VectorXd EstimateStructureInitialState(const ModelStructure& s, const Eigen::VectorXd& theta,
                                              const Eigen::VectorXd& u, const Eigen::VectorXd& y);

}  // namespace vsds::identify
