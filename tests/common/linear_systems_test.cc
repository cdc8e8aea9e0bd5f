#include "common/linear_systems.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "testing/drive_models.h"

namespace vsds {
namespace {

// Tolerance for closed forms evaluated in double precision: the matrix exponential (Padé with
// scaling and squaring) is accurate to a few ulps of the result's norm.
constexpr double kExpTol = 1e-13;

TEST(DiscretizeZoh, ScalarMatchesClosedForm) {
  const double a = -3.0, b = 2.0, T = 0.01;
  const DiscretePair p =
      DiscretizeZoh(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b), T);
  EXPECT_NEAR(p.Ad(0, 0), std::exp(a * T), kExpTol);
  EXPECT_NEAR(p.Bd(0, 0), (std::exp(a * T) - 1.0) / a * b, kExpTol);
}

TEST(DiscretizeZoh, DoubleIntegratorMatchesClosedForm) {
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double T = 0.1;
  const DiscretePair p = DiscretizeZoh(A, B, T);
  EXPECT_NEAR(p.Ad(0, 1), T, kExpTol);
  EXPECT_NEAR(p.Bd(0, 0), T * T / 2, kExpTol);
  EXPECT_NEAR(p.Bd(1, 0), T, kExpTol);
}

TEST(DcGain, ContinuousAndItsZohEquivalentAgree) {
  const StateSpaceModel m = testing::SpecPlungeDrive();
  const double g = DcGain(m)(0, 0);
  // -C A^-1 B by hand: det(A) = 8.791*165.9 + 364*273.8.
  const double det = 8.791 * 165.9 + 364 * 273.8;
  const double x1 = (-165.9 * 45.5 - 364 * 29.19) / det;   // A^-1 B, first entry
  const double x2 = (273.8 * 45.5 - 8.791 * 29.19) / det;  // second entry
  EXPECT_NEAR(g, -(25.53 * x1 + 3.903 * x2), 1e-12 * std::abs(g));
  EXPECT_NEAR(DcGain(ToDiscreteZoh(m, 1e-4))(0, 0), g, 1e-9 * std::abs(g));
}

TEST(DcGain, IntegratorThrows) {
  StateSpaceModel m;
  m.A = Eigen::MatrixXd::Zero(1, 1);
  m.B = Eigen::MatrixXd::Ones(1, 1);
  m.C = Eigen::MatrixXd::Ones(1, 1);
  m.D = Eigen::MatrixXd::Zero(1, 1);
  EXPECT_THROW(DcGain(m), ComputationError);
}

}  // namespace
}  // namespace vsds
