#include "ingest/mat_fixtures.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace vsds::ingest {

namespace {
void Require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "mat fixture: libmatio failed on %s\n", what);
    std::abort();
  }
}
}  // namespace

MatFixture::MatFixture(int n) : t(n), u(n), y(n) {
  for (int k = 0; k < n; ++k) {
    t[k] = 0.5 + k * 1e-4;
    u[k] = std::sin(0.05 * k);
    y[k] = std::cos(0.05 * k);
  }
}

void WriteVector(mat_t* mat, const char* name, const Eigen::VectorXd& v) {
  size_t dims[2] = {static_cast<size_t>(v.size()), 1};
  matvar_t* var =
      Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, const_cast<double*>(v.data()), 0);
  Require(var != nullptr, name);
  Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
  Mat_VarFree(var);
}

matvar_t* CharVar(const std::string& s) {
  size_t dims[2] = {1, s.size()};
  return Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, dims, const_cast<char*>(s.data()), 0);
}

matvar_t* DoubleVar(const Eigen::VectorXd& v) {
  size_t dims[2] = {1, static_cast<size_t>(v.size())};
  return Mat_VarCreate(nullptr, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, const_cast<double*>(v.data()),
                       0);
}

std::string WriteFlatMat(const std::string& path, mat_ft version, const MatFixture& f) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  Require(mat != nullptr, path.c_str());
  WriteVector(mat, "t", f.t);
  WriteVector(mat, "u", f.u);
  WriteVector(mat, "y", f.y);
  Mat_Close(mat);
  return path;
}

// dSPACE ControlDesk export: struct with X(1).Data (time) and Y(k).Name / Y(k).Data.
std::string WriteDspaceMat(const std::string& path, mat_ft version, const MatFixture& f) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  Require(mat != nullptr, path.c_str());
  const char* top_fields[] = {"X", "Y", "Description"};
  size_t one[2] = {1, 1};
  matvar_t* top = Mat_VarCreateStruct("chirp_run", 2, one, top_fields, 3);
  const char* x_fields[] = {"Name", "Data"};
  matvar_t* x = Mat_VarCreateStruct(nullptr, 2, one, x_fields, 2);
  Mat_VarSetStructFieldByName(x, "Name", 0, CharVar("Time"));
  Mat_VarSetStructFieldByName(x, "Data", 0, DoubleVar(f.t));
  size_t three[2] = {1, 3};
  matvar_t* y = Mat_VarCreateStruct(nullptr, 2, three, x_fields, 2);
  const char* names[] = {"\"Model Root\"/Plant/u", "\"Model Root\"/Sensors/F", "Model Root/Other"};
  const Eigen::VectorXd* data[] = {&f.u, &f.y, &f.t};
  for (int k = 0; k < 3; ++k) {
    Mat_VarSetStructFieldByName(y, "Name", k, CharVar(names[k]));
    Mat_VarSetStructFieldByName(y, "Data", k, DoubleVar(*data[k]));
  }
  Mat_VarSetStructFieldByName(top, "X", 0, x);
  Mat_VarSetStructFieldByName(top, "Y", 0, y);
  Mat_VarSetStructFieldByName(top, "Description", 0, CharVar("chirp"));
  Mat_VarWrite(mat, top, MAT_COMPRESSION_NONE);
  Mat_VarFree(top);
  Mat_Close(mat);
  return path;
}

}  // namespace vsds::ingest
