#pragma once
// The output-error refinement's options and results (public: IdentifyOptions and IdentifySummary
// hold them). The algorithms (Ceres cost functions, the parameterization, the sensitivity
// simulation) are internal: identify/internal/refine.h and identify/internal/mimo_refine.h.
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "identify/types.h"

namespace vsds::identify {

struct RefineOptions {
  // kAuto: multiple shooting when the longest experiment has more than
  // `auto_multiple_shooting_samples` samples, single shooting otherwise.
  Shooting shooting = Shooting::kAuto;
  // 2·10^4 samples: below it a single-shooting solve costs a few milliseconds per iteration and
  // converges from the subspace start; above it multiple shooting is both more robust and, with
  // the sparse solver, no slower.
  int auto_multiple_shooting_samples = 20000;
  // Multiple-shooting segment length. 2000 samples at 10 kHz is 0.2 s, ~10 periods of the drives'
  // 50-70 Hz poles: long enough to inform the dynamics, short enough that errors cannot build up.
  int segment_samples = 2000;
  // Continuity residual weight, relative to sqrt(segment_samples)·‖C‖ (one state mismatch then
  // costs about as much as the output error it would cause over a whole segment).
  double continuity_weight = 1.0;
  // Levenberg-Marquardt iteration limit for each solve.
  int max_iterations = 100;
  // Iteration limit of the single-shooting polish after multiple shooting.
  int polish_max_iterations = 30;
  // Relative cost decrease below which the solve stops. 1e-10: the fit percent is converged to far
  // beyond its printed decimals.
  double function_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  // Parameter covariance with ceres::Covariance (standard deviations of poles and DC gain).
  bool compute_covariance = true;
  // Loss on each output residual r_k: kNone is least squares (½Σr²); kHuber / kCauchy minimize
  // ½Σρ(r²) with Ceres' HuberLoss / CauchyLoss of scale `robust_scale` (continuity residuals of
  // multiple shooting stay quadratic), so that a few glitches cannot decide the model.
  RobustLoss robust_loss = RobustLoss::kNone;
  // Scale a of the loss, in output units: residuals beyond about a are down-weighted. 0 = not
  // set: Identify derives it from the residuals' MAD (IdentifyOptions::robust_scale_sigmas);
  // Refine itself needs it > 0 with a loss.
  double robust_scale = 0.0;

  bool IsValid(std::string* error) const;
};

struct RefineResult {
  Eigen::VectorXd theta;  // model parameters
  Eigen::MatrixXd x0;     // initial state per experiment (n x experiments)
  // Covariance of θ scaled by the residual variance σ² = 2·cost/(N − P); empty if not computed.
  Eigen::MatrixXd theta_covariance;
  bool covariance_ok = false;
  std::string covariance_message = "not run";
  // ½ Σ r² (½ Σ ρ(r²) with a robust loss) at the subspace start / at the end.
  double initial_cost = 0.0, final_cost = 0.0;
  int num_residuals = 0, num_parameters = 0;
  bool used_multiple_shooting = false;
  int segments = 0;
  int multiple_shooting_iterations = 0, single_shooting_iterations = 0;
  bool converged = false;
  std::string termination = "not run";
  double multiple_shooting_seconds = 0.0, single_shooting_seconds = 0.0, covariance_seconds = 0.0;
  std::string ceres_brief_report, ceres_full_report;  // of the last solve
};

// The prediction-error refinement (IdentifyOptions::noise_model = kInnovations,
// identify/internal/prediction_error.h): the innovations form of the structure's discrete model
// at the data's sample time, x⁺ = Ad x + Bd u + K e, y = C x + D u + e, fitted by minimizing ½Σe²
// of the one-step-ahead predictor x⁺ = (Ad − K C) x + (Bd − K D) u + K y.
struct PredictionErrorResult {
  Eigen::VectorXd theta;  // model parameters (the structure's θ)
  // Kalman gain (n), in the state coordinates of the structure's discrete model (for a continuous
  // structure: of its ZOH discretization at the data's sample time).
  Eigen::VectorXd K;
  Eigen::MatrixXd x0;  // the predictor's initial state per experiment (n x experiments)
  // Covariance of θ (K and x0 marginalized) scaled by σ² = 2·cost/(N − P); empty if not computed.
  Eigen::MatrixXd theta_covariance;
  bool covariance_ok = false;
  std::string covariance_message = "not run";
  // ½Σe² of the predictor at the start (the output-error model with the Riccati gain of
  // `start_noise_ratio`) and at the end.
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;
  bool converged = false;
  std::string termination = "not run";
  int num_residuals = 0, num_parameters = 0;
  // The Riccati starts: for each ratio ρ of process to measurement noise the predictor cost of the
  // Kalman gain (NaN: no stabilizing solution); the least is the start.
  std::vector<double> start_noise_ratios, start_costs;
  double start_noise_ratio = 0.0;
  // Spectral radius of the predictor matrix Ad − K C at the end (< 1: a stable predictor).
  double predictor_radius = 0.0;
  double seconds = 0.0;
  std::string ceres_brief_report;
};

struct MimoRefineResult {
  Eigen::MatrixXd A, B, C, D;                   // discrete, at the data's sample time
  Eigen::MatrixXd x0;                           // n x experiments
  double initial_cost = 0.0, final_cost = 0.0;  // ½ Σ r²
  int iterations = 0;
  bool converged = false;
  std::string termination = "not run";
  int num_residuals = 0, num_parameters = 0;  // parameters: tangent size + n per experiment
  // Covariance of the tangent coordinates δ (at the optimum, basis `tangent_basis`) scaled by
  // σ² = 2·cost/(N·p − P); empty if not computed.
  Eigen::MatrixXd tangent_covariance, tangent_basis;
  bool covariance_ok = false;
  std::string covariance_message = "not run";
  double seconds = 0.0;
  std::string ceres_brief_report, ceres_full_report;
};

}  // namespace vsds::identify
