#pragma once
// One discrete or continuous UIE-LQG gain set of a controller config (controller_config.h states
// the equations). Eigen only, no JSON: the real-time controller (control/dof_controller.h) holds
// one.
#include <Eigen/Dense>

namespace vsds::config {

struct GainSet {
  // Plant the gains were designed on: continuous, or (discrete set) the model the discrete
  // controller's observer runs (see the header comment).
  Eigen::MatrixXd A, B, C, D;
  Eigen::MatrixXd Kx, Kw, Kr, L, Kd;
  // G_f(s) = C_f (sI − A_f)⁻¹ B_f (continuous) or its discretization (discrete set).
  Eigen::MatrixXd Af, Bf, Cf;
  // 0 for the continuous set; 1/rate_hz for the discrete set.
  double sample_time_s = 0.0;
};

}  // namespace vsds::config
