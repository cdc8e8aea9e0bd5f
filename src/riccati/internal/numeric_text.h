#pragma once
// Internal to the riccati stage: small matrix helpers and the number formatting of the Riccati
// and UIE-LQG messages and reports (one place, so every message prints numbers the same way).
#include <Eigen/Dense>
#include <complex>
#include <limits>
#include <string>

namespace vsds::riccati::internal {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// 6 significant digits (or `precision`), ostream's default notation.
std::string Num(double v, int precision = 6);
// "rows x cols", e.g. "2x3".
std::string Shape(const Eigen::MatrixXd& m);

// (M + Mᵀ)/2.
Eigen::MatrixXd Sym(const Eigen::MatrixXd& m);
// ‖M − Mᵀ‖_F / ‖M‖_F (0 for M = 0).
double RelativeAsymmetry(const Eigen::MatrixXd& m);
// Smallest eigenvalue of the symmetric part (0 for an empty matrix).
double MinEigenvalue(const Eigen::MatrixXd& m);

}  // namespace vsds::riccati::internal
