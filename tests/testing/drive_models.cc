#include "testing/drive_models.h"

namespace vsds::testing {

StateSpaceModel SpecPlungeDrive() {
  StateSpaceModel m;
  m.name = "plunge";
  m.A = (Eigen::MatrixXd(2, 2) << -8.791, 364, -273.8, -165.9).finished();
  m.B = (Eigen::MatrixXd(2, 1) << 45.5, 29.19).finished();
  m.C = (Eigen::MatrixXd(1, 2) << 25.53, 3.903).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  m.output = {"F", "N"};
  return m;
}

StateSpaceModel SpecPitchDrive() {
  StateSpaceModel m;
  m.name = "pitch";
  m.A = (Eigen::MatrixXd(2, 2) << 18.67, -464, 429.1, -716.3).finished();
  m.B = (Eigen::MatrixXd(2, 1) << 5823, 7501).finished();
  m.C = (Eigen::MatrixXd(1, 2) << 0.4412, -0.0669).finished();
  m.D = Eigen::MatrixXd::Zero(1, 1);
  m.output = {"T", "N*m"};
  return m;
}

}  // namespace vsds::testing
