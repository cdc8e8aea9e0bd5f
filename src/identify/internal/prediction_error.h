#pragma once
// Internal (Ceres). Prediction-error refinement (IdentifyOptions::noise_model = kInnovations) of
// a SISO structure (model_structure.h): the innovations form of the structure's discrete model
//   x[k+1] = Ad x[k] + Bd u[k] + K e[k],   y[k] = C x[k] + D u[k] + e[k],
// whose one-step-ahead predictor x̂[k+1] = Ad x̂ + Bd u + K (y − C x̂ − D u) gives the innovations
// e[k] = y[k] − C x̂[k] − D u[k]. Minimizes ½ Σ_e Σ_k e_e[k]² over θ, K (n) and one predictor
// initial state per experiment, with the exact sensitivities of the predictor recursion
// (∂x̂/∂θ, ∂x̂/∂K, ∂x̂/∂x0 propagated alongside the state; Ad, Bd and their θ-derivatives from
// Discretize, so continuous structures use their exact ZOH). The model's input delay is honoured
// as in the output-error refinement.
//
// Stability: a step whose predictor matrix Ad − K C has spectral radius ≥ kMaxPredictorRadius is
// refused (Ceres shrinks its trust region), so every iterate is a stable predictor; Ad itself may
// be unstable (an unstable plant under feedback, IdentifyOptions::allow_unstable).
//
// Start: θ of the output-error optimum and the Kalman predictor gain of (Ad, C) for process noise
// entering with the input, Q = q·Bd Bdᵀ, and measurement noise R = σ² (σ² the output-error
// residual variance), q = ρ·σ²/h with h = Σ_{k<n} (C Ad^k Bd)² so that ρ is the ratio of the
// process noise's output variance to the measurement noise's; ρ = 10^-4..10^4 in decades, each
// gain from the stabilizing solution of the filter Riccati equation (riccati::SolveDare on the dual
// problem; a stabilizing solution gives a stable predictor), and the one of least predictor cost
// starts the solve.
#include <Eigen/Dense>
#include <vector>

#include "identify/internal/model_structure.h"
#include "identify/refine_types.h"
#include "identify/subspace.h"

namespace vsds::identify {

// 1 − 1e-6: a predictor whose slowest mode decays over 10^6 samples cannot be told from a
// marginal one on any record identification sees (the MIMO refinement's bound on A, the same
// reasoning).
constexpr double kMaxPredictorRadius = 1.0 - 1e-6;

// θ0 (structure parameters, typically the output-error optimum). Throws ComputationError when no
// Riccati start gives a finite predictor or the solve cannot move from its start.
PredictionErrorResult RefinePredictionError(const ModelStructure& s, const Eigen::VectorXd& theta0,
                                            const std::vector<SubspaceExperiment>& experiments,
                                            const RefineOptions& options);

// The Kalman predictor gain K = Ad P Cᵀ (C P Cᵀ + r)⁻¹ of (Ad, C) (C: 1 x n) for process noise
// covariance Q and measurement noise variance r, with P (in *P when not null) the stabilizing
// solution of the filter Riccati equation
//   P = Ad P Adᵀ − Ad P Cᵀ (C P Cᵀ + r)⁻¹ C P Adᵀ + Q,
// the control DARE of the dual (Adᵀ, Cᵀ), solved by riccati::SolveDare (the one Riccati solver).
// Empty when no stabilizing solution exists (no stable predictor from this start).
Eigen::VectorXd KalmanPredictorGain(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& C,
                                    const Eigen::MatrixXd& Q, double r,
                                    Eigen::MatrixXd* P = nullptr);

// One-step-ahead prediction ŷ(k|k−1) of the innovations model (θ, K) from predictor state x0.
Eigen::VectorXd PredictStructure(const ModelStructure& s, const Eigen::VectorXd& theta,
                                 const Eigen::VectorXd& K, const Eigen::VectorXd& x0,
                                 const Eigen::VectorXd& u, const Eigen::VectorXd& y);

// Least-squares predictor initial state on one record (the prediction is affine in x0).
Eigen::VectorXd EstimatePredictorInitialState(const ModelStructure& s, const Eigen::VectorXd& theta,
                                              const Eigen::VectorXd& K, const Eigen::VectorXd& u,
                                              const Eigen::VectorXd& y);

}  // namespace vsds::identify
