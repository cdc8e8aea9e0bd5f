#pragma once
// Small linear-systems utilities shared by the stages (identification, synthesis, simulation).
#include <Eigen/Dense>

#include "common/state_space.h"

namespace vsds {

struct DiscretePair {
  Eigen::MatrixXd Ad, Bd;
};

// Exact zero-order-hold discretization: [Ad Bd; 0 I] = expm([A B; 0 0] · Ts).
DiscretePair DiscretizeZoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double Ts);

// A continuous model's ZOH equivalent at sample time Ts (C, D unchanged).
StateSpaceModel ToDiscreteZoh(const StateSpaceModel& continuous, double Ts);

// Eigenvalues of A.
Eigen::VectorXcd Poles(const StateSpaceModel& model);

// Steady-state gain: -C A⁻¹ B + D (continuous) or C (I - A)⁻¹ B + D (discrete). Throws
// ComputationError when the model has a pole at s = 0 / z = 1.
Eigen::MatrixXd DcGain(const StateSpaceModel& model);

// Normalized-RMSE fit in percent, 100·(1 − ‖y − ŷ‖ / ‖y − mean(y)‖) (interfaces.md); NaN when y
// is constant (the fit is undefined).
double FitPercent(const Eigen::Ref<const Eigen::VectorXd>& y,
                  const Eigen::Ref<const Eigen::VectorXd>& y_hat);

// Simulates a discrete model from x0 with inputs u (samples × inputs); returns samples × outputs.
Eigen::MatrixXd SimulateDiscrete(const Eigen::MatrixXd& Ad, const Eigen::MatrixXd& Bd,
                                 const Eigen::MatrixXd& C, const Eigen::MatrixXd& D,
                                 const Eigen::VectorXd& x0, const Eigen::MatrixXd& u);

}  // namespace vsds
