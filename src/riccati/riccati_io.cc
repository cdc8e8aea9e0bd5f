#include "riccati/riccati_io.h"

#include <string>

#include "riccati/internal/numeric_text.h"

namespace vsds::riccati {

namespace {

using internal::Shape;

std::string SquareShape(Eigen::Index n) { return std::to_string(n) + "x" + std::to_string(n); }

// Shapes are user input: name the key.
void RequireConsistentShapes(const JsonReader& r, const RiccatiProblem& p) {
  const Eigen::Index n = p.A.rows();
  if (p.A.cols() != n) r.Fail("A", "expected a square matrix, got " + Shape(p.A));
  if (p.Q.rows() != n || p.Q.cols() != n)
    r.Fail("Q", "expected " + SquareShape(n) + ", got " + Shape(p.Q));
  if (p.has_b()) {
    if (p.B.rows() != n) r.Fail("B", "expected " + std::to_string(n) + " rows, got " + Shape(p.B));
    const Eigen::Index m = p.B.cols();
    if (p.R.rows() != m || p.R.cols() != m)
      r.Fail("R", "expected " + SquareShape(m) + ", got " + Shape(p.R));
    if (p.S.size() > 0 && (p.S.rows() != n || p.S.cols() != m))
      r.Fail("S",
             "expected " + std::to_string(n) + "x" + std::to_string(m) + ", got " + Shape(p.S));
  } else if (p.G.rows() != n || p.G.cols() != n) {
    r.Fail("G", "expected " + SquareShape(n) + ", got " + Shape(p.G));
  }
}

}  // namespace

RiccatiProblem RiccatiProblemFromJson(const JsonReader& r) {
  if (r.Has("format")) r.RequireFormat("vsds.riccati", {1});
  RiccatiProblem p;
  p.A = r.GetMatrix("A");
  p.Q = r.GetMatrix("Q");
  if (r.Has("B")) {
    if (r.Has("G")) r.Fail("G", "give either B (with R, optional S) or G, not both");
    p.B = r.GetMatrix("B");
    p.R = r.GetMatrix("R");
    if (r.Has("S")) p.S = r.GetMatrix("S");
  } else if (r.Has("G")) {
    p.G = r.GetMatrix("G");
    if (r.Has("S")) r.Fail("S", "the cross term S needs B and R (not the G form)");
  } else {
    r.Fail("B", "expected a matrix B (with R) or a matrix G");
  }
  RequireConsistentShapes(r, p);
  return p;
}

Json ComplexVectorToJson(const Eigen::VectorXcd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(Json::array({v(i).real(), v(i).imag()}));
  return a;
}

Json RiccatiSummaryToJson(const RiccatiSummary& s) {
  Json j;
  j["equation"] = ToString(s.equation);
  j["X"] = MatrixToJson(s.X);
  if (s.K.size() > 0) j["K"] = MatrixToJson(s.K);
  j["residual_norm"] = s.residual_norm;
  j["relative_residual"] = s.relative_residual;
  j["schur_residual_norm"] = s.schur_residual_norm;
  j["closed_loop_poles"] = ComplexVectorToJson(s.closed_loop_poles);
  j["condition_estimate"] = s.condition_estimate;
  j["stability_margin"] = s.stability_margin;
  j["newton_steps"] = s.newton_steps;
  j["extended_newton_steps"] = s.extended_newton_steps;
  j["forward_error_bound"] = s.forward_error_bound;
  j["time_s"] = s.time_s;
  j["phase_times_s"] = {{"checks", s.time_checks_s},
                        {"qz", s.time_qz_s},
                        {"newton", s.time_newton_s},
                        {"condition", s.time_condition_s}};
  return j;
}

}  // namespace vsds::riccati
