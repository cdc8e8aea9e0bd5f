#pragma once
// Internal to the riccati stage: small matrix helpers and matrix shapes for the solver's messages
// (numbers print through common/text.h's FormatSignificant / FormatComplex).
#include <Eigen/Dense>
#include <complex>
#include <limits>
#include <string>

namespace vsds::riccati::internal {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// "rows x cols", e.g. "2x3".
std::string Shape(const Eigen::MatrixXd& m);

// (M + Mᵀ)/2.
Eigen::MatrixXd Sym(const Eigen::MatrixXd& m);
// ‖M − Mᵀ‖_F / ‖M‖_F (0 for M = 0).
double RelativeAsymmetry(const Eigen::MatrixXd& m);
// Smallest eigenvalue of the symmetric part (0 for an empty matrix).
double MinEigenvalue(const Eigen::MatrixXd& m);

}  // namespace vsds::riccati::internal
