#pragma once
// Output-error refinement with Ceres: minimizes Σ_e Σ_k (ŷ_e[k](θ, x0_e) − y_e[k])², ŷ simulated
// (not predicted) by the model of structure `s` at parameters θ from the initial state x0_e of
// each experiment. Continuous structures are simulated through their exact ZOH discretization at
// the data's sample time (the discretization is differentiated with jets; the long simulation
// propagates the state sensitivities ∂x/∂θ, ∂x/∂x0 analytically alongside the state, so every
// derivative is exact and no finite difference touches the record).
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
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "identify/model_structure.h"
#include "identify/subspace.h"

namespace vsds::identify {

enum class Shooting { kAuto, kSingle, kMultiple };
const char* ShootingName(Shooting s);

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

  bool IsValid(std::string* error) const;
};

struct RefineResult {
  Eigen::VectorXd theta;  // model parameters
  Eigen::MatrixXd x0;     // initial state per experiment (n x experiments)
  // Covariance of θ scaled by the residual variance σ² = 2·cost/(N − P); empty if not computed.
  Eigen::MatrixXd theta_covariance;
  bool covariance_ok = false;
  std::string covariance_message = "not run";
  double initial_cost = 0.0, final_cost = 0.0;  // ½ Σ r² at the subspace start / at the end
  int num_residuals = 0, num_parameters = 0;
  bool used_multiple_shooting = false;
  int segments = 0;
  int multiple_shooting_iterations = 0, single_shooting_iterations = 0;
  bool converged = false;
  std::string termination = "not run";
  double multiple_shooting_seconds = 0.0, single_shooting_seconds = 0.0, covariance_seconds = 0.0;
  std::string ceres_brief_report, ceres_full_report;  // of the last solve
};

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
struct StructureSensitivity {
  Eigen::VectorXd y;
  Eigen::MatrixXd d_theta, d_x0;
};
StructureSensitivity SimulateStructureSensitivity(const ModelStructure& s,
                                                  const Eigen::VectorXd& theta,
                                                  const Eigen::VectorXd& x0,
                                                  const Eigen::VectorXd& u);

// u delayed by `samples` whole samples, zeros before the start: v[k] = u[k − samples].
Eigen::VectorXd ShiftInput(const Eigen::VectorXd& u, int samples);

// Least-squares initial state of the structure's model on one record (EstimateInitialState of
// subspace.h, with the forced response simulated through the structure's input delay).
Eigen::VectorXd EstimateStructureInitialState(const ModelStructure& s, const Eigen::VectorXd& theta,
                                              const Eigen::VectorXd& u, const Eigen::VectorXd& y);

}  // namespace vsds::identify
