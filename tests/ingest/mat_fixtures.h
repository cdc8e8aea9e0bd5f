#pragma once
// MATLAB log fixtures written with libmatio itself: the flat layout (one vector per signal) and
// the dSPACE ControlDesk export (struct with X(1).Data = time, Y(k).Name / Y(k).Data = signals).
// Used by ingest_test and by tests/fuzz/make_mat_seeds (the fuzz seed corpus).
#include <matio.h>

#include <Eigen/Dense>
#include <string>

namespace vsds::ingest {

// t from 0.5 s at 1e-4 s, u = sin, y = cos, `n` samples.
struct MatFixture {
  Eigen::VectorXd t, u, y;
  explicit MatFixture(int n = 200);
};

// One real double column vector `name` (aborts on a matio failure: fixtures must exist).
void WriteVector(mat_t* mat, const char* name, const Eigen::VectorXd& v);
matvar_t* CharVar(const std::string& s);
matvar_t* DoubleVar(const Eigen::VectorXd& v);

// Variables t, u, y. Returns `path`.
std::string WriteFlatMat(const std::string& path, mat_ft version, const MatFixture& f);
// Struct "chirp_run" with X(1) = Time, Y(1..3) = ".../Plant/u", ".../Sensors/F", ".../Other".
std::string WriteDspaceMat(const std::string& path, mat_ft version, const MatFixture& f);

}  // namespace vsds::ingest
