#pragma once
// Subspace initialization: PO-MOESP (Verhaegen's MOESP with past inputs and outputs as the
// instrument, the variant SLICOT IB01AD/IB01ND calls METH = 'M') for A and C, then B, D and one
// initial state per experiment by linear least squares on the simulated output (the "simulation"
// estimate of B, D, the approach of SLICOT IB01CD, rather than N4SID's state-sequence regression).
//
// Steps, for s block rows and each experiment's j = N - 2s + 1 Hankel columns (experiments stacked
// side by side):
//   H = [U_f; U_p; Y_p; Y_f] = L Q^T  (L lower triangular, from a QR of H^T, or from a Cholesky
//   factor of H H^T for long records), with row blocks U_f (s·m), W_p = [U_p; Y_p] (s·(m+l)),
//   Y_f (s·l). The column space of L_32 (rows Y_f, columns W_p) is the extended observability
//   matrix Γ_s: its n leading left singular vectors give Γ; C = Γ(1:l, :) and A solves the
//   shift-invariance equation Γ_up A = Γ_down in the least-squares sense.
#include <Eigen/Dense>
#include <memory>
#include <utility>
#include <vector>

namespace vsds::identify {

// Weighting of the subspace whose n dominant left singular vectors give Γ.
enum class AcWeighting {
  // PO-MOESP: SVD of L_32, the future outputs with the future inputs projected out, instrumented
  // by the past (W1 = I, W2 = Π⊥_{U_f}).
  kMoesp,
  // Unweighted N4SID (W1 = W2 = I): SVD of the oblique projection O = L_32 L_22⁻¹ W_p of the
  // future outputs along U_f onto the past, i.e. of [L_32 L_22⁻¹ L_21, L_32] in Q's coordinates.
  // A different (asymptotically equivalent) basis estimate that is more accurate on some data
  // (the refinement's multi-start uses both).
  kN4sid,
};

enum class BdMethod {
  // N4SID B, D: Van Overschee & De Moor's regression on the projections
  // [Γ_{s-1}† Z_{i+1}; y_i] − [A; C] Γ_s† Z_i = K(B, D) U_f (what SLICOT IB01BD's combined method,
  // A, C via MOESP and B, D via N4SID, solves in IB01PX).
  kN4sid,
  // B, D from the N4SID state sequence: X̂ = Γᵀ L32 L22⁻¹ W_p, then D from y = C x̂ + D u and
  // [B K] from x̂_{k+1} − A x̂_k = B u + K e (the LTIToolbox "A, C via MOESP, B, D via N4SID"
  // variant; SLICOT's IB01PX regression on the projections differs in detail).
  kN4sidState,
  // B, D from the R factor (MOESP): U2ᵀ L31 L11⁻¹ = U2ᵀ H_s(B, D), U2 ⟂ Γ. Consistent for
  // open-loop data with colored noise.
  kMoesp,
  // B, D, x0 by least squares on the simulated output (SLICOT IB01CD's approach): minimizes the
  // output error directly for the fixed A, C, so it is the best start for the output-error
  // refinement (the default).
  kSimulation,
};

struct SubspaceOptions {
  // Which weighting gives Γ (and so A and C).
  AcWeighting ac_weighting = AcWeighting::kMoesp;
  // How B and D are estimated once A and C are known (MIMO: kSimulation only).
  BdMethod bd_method = BdMethod::kSimulation;
  // Block rows s of the Hankel matrices (the prediction horizon). 0 = automatic:
  // max(10, 2·order + 2), the usual rule that s must exceed the order with margin.
  int block_rows = 0;
  // Estimate the feedthrough D (else D = 0, the strictly proper model the refinement fits by
  // default).
  bool estimate_d = false;
  // Keep eigenvalues of A on or outside the unit circle (SISO; for
  // IdentifyOptions::allow_unstable). Default: reflect them into the unit disc, so that the
  // refinement starts from a stable model.
  bool keep_unstable = false;
  // Above this many Hankel columns the R factor comes from a Cholesky factorization of the Gram
  // matrix H H^T (one pass, O(j·rows²) with a BLAS-3 product) instead of a Householder QR of H^T:
  // 3-4x faster; the squared condition number is harmless at the sizes where it is used because
  // only the dominant singular subspace is taken.
  int gram_threshold_columns = 20000;

  bool IsValid(std::string* error) const;
};

struct SubspaceExperiment {
  const Eigen::VectorXd* u;  // input samples
  const Eigen::VectorXd* y;  // output samples
};

// A multi-channel experiment: u is N x m (one column per input), y is N x p. Maps, so that SISO
// vectors and MIMO matrices are both viewed without a copy.
struct MimoExperiment {
  Eigen::Map<const Eigen::MatrixXd> u;
  Eigen::Map<const Eigen::MatrixXd> y;
  MimoExperiment(const Eigen::MatrixXd& u_, const Eigen::MatrixXd& y_)
      : u(u_.data(), u_.rows(), u_.cols()), y(y_.data(), y_.rows(), y_.cols()) {}
  MimoExperiment(const Eigen::VectorXd& u_, const Eigen::VectorXd& y_)
      : u(u_.data(), u_.size(), 1), y(y_.data(), y_.size(), 1) {}
};

struct SubspaceResult {
  // Discrete model at the data's sample time.
  Eigen::MatrixXd A, B, C, D;
  // Initial state of each experiment (n x experiments).
  Eigen::MatrixXd x0;
  // Singular values of L_32 (order-selection evidence: a gap after the n-th).
  Eigen::VectorXd singular_values;
  int block_rows = 0;
  int hankel_columns = 0;
  bool used_gram = false;
};

struct HankelFactor;  // subspace.cc: the triangular factor of the Hankel matrix and its SVD

// The Hankel factorizations of one set of records, kept between SubspaceIdentify calls on those
// records. The multi-start computes up to five starts per order, three of them at the same block
// rows (PO-MOESP, N4SID-weighted, N4SID B, D), and the QR of the Hankel matrix was a quarter of a
// 500-sample DaISy fit; with the cache a start that differs from an earlier one only in its
// weighting, B, D method or order reuses the triangular factor of its block rows (and, for the
// same weighting, the SVD): the same numbers bit for bit, computed once. Every call must pass the
// same records (checked by their addresses and lengths).
class SubspaceFactorCache {
 public:
  SubspaceFactorCache();
  ~SubspaceFactorCache();
  SubspaceFactorCache(const SubspaceFactorCache&) = delete;
  SubspaceFactorCache& operator=(const SubspaceFactorCache&) = delete;

  // Seeds this (empty) cache with the triangular factors of `source` for the same records with
  // output o multiplied by output_scale[o]: H's output rows scale by it, and a lower-triangular
  // factor of D·H is D·L (D diagonal, the inputs' rows 1), so no Hankel matrix is factored again;
  // the weighted SVDs are recomputed from the scaled factors. The MIMO multi-start's starts in
  // recorded units come from its starts' factors of the outputs divided by their std. Equal to a
  // fresh factorization of the scaled records to rounding (the records themselves differ from
  // the source's scaled by a rounding each). This cache then binds to the records of its first
  // call as usual.
  void SeedWithScaledOutputs(const SubspaceFactorCache& source,
                             const Eigen::VectorXd& output_scale);

  struct Entry;

 private:
  friend SubspaceResult SubspaceIdentify(const std::vector<SubspaceExperiment>&, int,
                                         const SubspaceOptions&, SubspaceFactorCache*);
  friend SubspaceResult SubspaceIdentifyMimo(const std::vector<MimoExperiment>&, int,
                                             const SubspaceOptions&, SubspaceFactorCache*);
  // The entries, after checking that `experiments` are the records of every earlier call (the
  // first call binds the cache to its records).
  std::vector<std::unique_ptr<Entry>>* EntriesFor(const std::vector<MimoExperiment>& experiments);
  std::vector<std::pair<const double*, Eigen::Index>> records_;
  std::vector<std::unique_ptr<Entry>> entries_;
};

// Throws InputError when the data are too short for `order` and the block rows. With `cache`,
// factorizations of earlier calls on the same records are reused (SubspaceFactorCache).
SubspaceResult SubspaceIdentify(const std::vector<SubspaceExperiment>& experiments, int order,
                                const SubspaceOptions& options,
                                SubspaceFactorCache* cache = nullptr);

// Least-squares B, D (when estimate_d) and x0 per experiment for given A, C: the output is linear
// in them. Used after the subspace step and to re-fit B, D on other data. Returns B (n x 1), D
// (1 x 1) and x0 (n x experiments).
struct LinearFitResult {
  Eigen::MatrixXd B, D, x0;
};
LinearFitResult FitBDx0(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                        const std::vector<SubspaceExperiment>& experiments, bool estimate_d);

// Least-squares initial state of a discrete model on one record (all else fixed).
Eigen::VectorXd EstimateInitialState(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& Bd,
                                     const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                     const Eigen::VectorXd& u, const Eigen::VectorXd& y);

// MIMO PO-MOESP (m inputs, p outputs; the same algorithm, block rows of m and p rows): A, C from
// Γ (weighting as options.ac_weighting), B, D, x0 by least squares on the simulated output
// (options.bd_method must be kSimulation). Unstable eigenvalues of A are reflected into the unit
// disc, as for SISO. With `cache`, factorizations of earlier calls on the same records are reused
// (SubspaceFactorCache: the MIMO multi-start's N4SID-weighted start shares PO-MOESP's factor).
SubspaceResult SubspaceIdentifyMimo(const std::vector<MimoExperiment>& experiments, int order,
                                    const SubspaceOptions& options,
                                    SubspaceFactorCache* cache = nullptr);

// MIMO least-squares B (n x m), D (p x m, zero unless estimate_d) and x0 (n x experiments).
LinearFitResult FitBDx0Mimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C,
                            const std::vector<MimoExperiment>& experiments, bool estimate_d);

// MIMO least-squares initial state of a discrete model (A, B, C, D) on one record.
Eigen::VectorXd EstimateInitialStateMimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                         const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                         const MimoExperiment& experiment);

}  // namespace vsds::identify
