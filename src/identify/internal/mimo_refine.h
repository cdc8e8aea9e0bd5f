#pragma once
// Internal (Ceres). MIMO output-error refinement (m inputs, p outputs) with Ceres.
//
// Parameterization: full discrete (A, B, C, D) (D only when fitted), z = [vec A | vec B | vec C |
// vec D], with data-driven local coordinates (DDLC; McKelvey & Helmersson 1997, Ribarits &
// Deistler): the model set is invariant under similarity (A, B, C) → (T A T⁻¹, T B, C T⁻¹), whose
// n² tangent directions at z,
//     X ↦ (X A − A X, X B, −C X, 0),
// leave the outputs unchanged and make the normal equations singular. Ceres minimizes over the
// coordinates δ ∈ R^{P − n²} of a chart z = z_c + Q⊥(z_c) (δ − δ_c), Q⊥ an orthonormal basis of
// the orthogonal complement of that tangent space at z_c, re-centred (z_c, δ_c the current point)
// at every Jacobian evaluation, i.e. at every iterate: the DDLC rule, every step taken in the
// complement at the current point. The Jacobian is computed in δ directly (the sensitivities
// along the chart's directions); with a Ceres Manifold instead, Ceres projected the N·p x P
// ambient Jacobian through the basis at every evaluation, a quarter of a 4x4 fit's CPU time.
// Why not an observability-indices canonical form: for a p-output system there are many index
// structures, the generic one is badly conditioned near the others (the CD-player arm's two
// outputs are nearly collinear at low frequency), and a wrong choice loses models; DDLC needs no
// structure choice and is locally well conditioned at every minimal model.
//
// Stability: the cost function refuses (returns false for) any parameter value whose A has a
// spectral radius ≥ kMaxMimoPoleRadius; Ceres then rejects the step and shrinks its trust region,
// so every iterate, and the result, is stable (a constraint by step rejection, not by
// reparameterization, which DDLC does not have).
//
// Single shooting only (no multiple shooting for MIMO; the DaISy MIMO records are short).
// Derivatives are exact: the state sensitivities ∂x/∂δ and ∂x/∂x0 are propagated alongside the
// simulation. On long records (residuals x parameters above 1e6, where the normal equations are
// solved) each record's residual block reaches Ceres compressed to parameters + 1 residuals with
// the same cost, gradient and normal equations (mimo_refine.cc MimoCost), so Ceres' report of such
// a fit counts those residuals, not the samples. Continuous MIMO models are obtained by fitting the
// discrete model at the log's sample time and mapping it back by the inverse ZOH
// (DiscreteToContinuous), which is the same model set as a continuous fit with exact ZOH as long as
// no pole sits on the negative real axis.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "identify/refine_types.h"
#include "identify/subspace.h"

namespace vsds::identify {

// A discrete pole beyond this radius is refused by the MIMO refinement. 1 − 1e-6: at 10 kHz this
// still admits a 60 Hz mode with damping 3e-4 (radius 1 − 1.1e-5), far lighter than any drive,
// while keeping the reported model strictly inside the unit disc with margin for rounding.
constexpr double kMaxMimoPoleRadius = 1.0 - 1e-6;

struct MimoStructure {
  int n = 2, m = 1, p = 1;
  bool fit_d = false;
  int ambient_size() const { return n * n + n * m + p * n + (fit_d ? p * m : 0); }
  // Similarity removes n² directions.
  int tangent_size() const { return ambient_size() - n * n; }
};

Eigen::VectorXd PackMimo(const MimoStructure& s, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                         const Eigen::MatrixXd& C, const Eigen::MatrixXd& D);
void UnpackMimo(const MimoStructure& s, const double* z, Eigen::MatrixXd* A, Eigen::MatrixXd* B,
                Eigen::MatrixXd* C, Eigen::MatrixXd* D);

// Orthonormal basis (ambient x tangent) of the complement of the similarity tangent space at z.
Eigen::MatrixXd SimilarityComplementBasis(const MimoStructure& s, const double* z);

// How each record's residuals reach Ceres: kAuto compresses them on long records (above), kFull
// and kCompressed force one form (for the tests that compare the two).
enum class MimoResiduals { kAuto, kFull, kCompressed };

// Refines the discrete model (A0, B0, C0, D0) (A0 must be stable) on the experiments from the
// start states x0_init (n x experiments). Uses options.max_iterations and the tolerances.
MimoRefineResult RefineMimo(const MimoStructure& s, const Eigen::MatrixXd& A0,
                            const Eigen::MatrixXd& B0, const Eigen::MatrixXd& C0,
                            const Eigen::MatrixXd& D0,
                            const std::vector<MimoExperiment>& experiments,
                            const Eigen::MatrixXd& x0_init, const RefineOptions& options,
                            MimoResiduals residuals = MimoResiduals::kAuto);

// The output error ŷ − y of one experiment (N·p, index t·p + o) and its Jacobian with respect to
// the DDLC coordinates δ at the model (rows as the residuals, tangent size columns) and to the
// experiment's initial state (n columns): the refinement's own cost function, at a given point.
struct MimoLinearization {
  Eigen::VectorXd residuals;
  Eigen::MatrixXd d_delta, d_x0;
};
// One per experiment, at the discrete model (A, B, C, D) (A strictly stable) and the initial
// states x0 (n x experiments). ComputationError when the model is refused.
std::vector<MimoLinearization> LinearizeMimo(const MimoStructure& s, const Eigen::MatrixXd& A,
                                             const Eigen::MatrixXd& B, const Eigen::MatrixXd& C,
                                             const Eigen::MatrixXd& D,
                                             const std::vector<MimoExperiment>& experiments,
                                             const Eigen::MatrixXd& x0);

// Simulated output (N x p) of the discrete model from x0.
Eigen::MatrixXd SimulateMimo(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                             const Eigen::VectorXd& x0, const Eigen::Ref<const Eigen::MatrixXd>& u);

// Spectral radius of A.
double SpectralRadius(const Eigen::MatrixXd& A);

}  // namespace vsds::identify
