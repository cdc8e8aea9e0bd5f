#pragma once
// Internal to the synthesis stage: small matrix helpers and the number formatting of the Riccati
// and UIE-LQG messages and reports (one place, so every message prints numbers the same way).
#include <Eigen/Dense>
#include <complex>
#include <limits>
#include <string>

namespace vsds::synthesis::internal {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// 6 significant digits (or `precision`), ostream's default notation.
std::string Num(double v, int precision = 6);
// "rows x cols", e.g. "2x3".
std::string Shape(const Eigen::MatrixXd& m);
// "re+imi" with `precision` significant digits; with omit_zero_imaginary a real z prints as "re".
std::string ComplexText(std::complex<double> z, int precision = 6,
                        bool omit_zero_imaginary = false);

// (M + Mᵀ)/2.
Eigen::MatrixXd Sym(const Eigen::MatrixXd& m);
// ‖M − Mᵀ‖_F / ‖M‖_F (0 for M = 0).
double RelativeAsymmetry(const Eigen::MatrixXd& m);
// Smallest eigenvalue of the symmetric part (0 for an empty matrix).
double MinEigenvalue(const Eigen::MatrixXd& m);

}  // namespace vsds::synthesis::internal
