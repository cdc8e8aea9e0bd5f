#include "analysis/flutter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "analysis/flutter_json.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/json_io.h"
#include "common/text.h"

namespace vsds::analysis {

namespace {

// An eigenvalue counts as one of an oscillatory pair when |Im| exceeds this fraction of |λ|
// (1e-9: roundoff of a real double root is ~1e-8 |λ| in the worst, defective case).
constexpr double kComplexRelative = 1e-7;

Eigen::Vector4cd Eigenvalues(const sim::Scenario& s, double u, const Eigen::Vector2d& added) {
  const sim::LinearizedAirfoil lin = sim::LinearizeAboutEquilibrium(s, u, added);
  Eigen::EigenSolver<Eigen::Matrix4d> es(lin.A, /*computeEigenvectors=*/false);
  return es.eigenvalues();
}

bool IsOscillatory(const std::complex<double>& l) {
  return std::abs(l.imag()) > kComplexRelative * std::abs(l);
}

// Largest real part among the oscillatory eigenvalues (−inf when none).
double FlutterIndicator(const Eigen::Vector4cd& ev) {
  double m = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    if (IsOscillatory(ev(i))) m = std::max(m, ev(i).real());
  }
  return m;
}

// det K(U): its sign change is a real eigenvalue through zero (static divergence).
double DivergenceIndicator(const sim::Scenario& s, double u, const Eigen::Vector2d& added) {
  return sim::LinearizeAboutEquilibrium(s, u, added).K.determinant();
}

// Orders `next` to follow `prev` (minimum total distance over the 24 permutations).
Eigen::Vector4cd Track(const Eigen::Vector4cd& prev, const Eigen::Vector4cd& next) {
  std::array<int, 4> perm = {0, 1, 2, 3}, best = perm;
  double best_cost = std::numeric_limits<double>::infinity();
  do {
    double cost = 0.0;
    for (int i = 0; i < 4; ++i) cost += std::abs(prev(i) - next(perm[i]));
    if (cost < best_cost) {
      best_cost = cost;
      best = perm;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  Eigen::Vector4cd out;
  for (int i = 0; i < 4; ++i) out(i) = next(best[i]);
  return out;
}

template <typename F>
double Bisect(F f, double lo, double hi, double rel_tol, int* evaluations) {
  double f_lo = f(lo);
  while (hi - lo > rel_tol * std::max(1.0, hi)) {
    const double mid = 0.5 * (lo + hi);
    const double f_mid = f(mid);
    ++*evaluations;
    if ((f_mid > 0.0) == (f_lo > 0.0)) {
      lo = mid;
      f_lo = f_mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace

bool FlutterOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (!(speed_min_mps > 0.0)) return fail("speed_min_mps must be > 0");
  if (!(speed_max_mps > speed_min_mps)) return fail("speed_max_mps must exceed speed_min_mps");
  if (sweep_points < 2 || sweep_points > 1000000) return fail("sweep_points must be 2..1e6");
  if (!(relative_tolerance > 0.0) || relative_tolerance > 1e-2) {
    return fail("relative_tolerance must be in (0, 1e-2]");
  }
  if (!added_mass.allFinite() || (added_mass.array() < 0.0).any()) {
    return fail("added_mass must be finite and >= 0");
  }
  return true;
}

FlutterResult FindFlutterBoundary(const sim::Scenario& s, const FlutterOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("flutter options: " + why);
  FlutterResult r;
  r.speed_min_mps = o.speed_min_mps;
  r.speed_max_mps = o.speed_max_mps;
  const Eigen::Vector2d added = o.added_mass;
  const double du = (o.speed_max_mps - o.speed_min_mps) / (o.sweep_points - 1);
  double prev_flutter = 0.0, prev_div = 0.0, prev_u = 0.0;
  for (int i = 0; i < o.sweep_points; ++i) {
    const double u = o.speed_min_mps + du * i;
    Eigen::Vector4cd ev = Eigenvalues(s, u, added);
    ++r.eigen_evaluations;
    if (!ev.allFinite()) {
      throw ComputationError("flutter: non-finite eigenvalues at U = " + FormatSignificant(u, 10) +
                             " m/s");
    }
    if (!r.vg.empty()) ev = Track(r.vg.back().eigenvalues, ev);
    r.vg.push_back({u, ev});
    const double f_ind = FlutterIndicator(ev);
    const double d_ind = DivergenceIndicator(s, u, added);
    if (i > 0) {
      if (!r.found && prev_flutter <= 0.0 && f_ind > 0.0) {
        r.found = true;
        r.flutter_speed_mps =
            Bisect([&](double v) { return FlutterIndicator(Eigenvalues(s, v, added)); }, prev_u, u,
                   o.relative_tolerance, &r.eigen_evaluations);
        const Eigen::Vector4cd at = Eigenvalues(s, r.flutter_speed_mps, added);
        double best = -std::numeric_limits<double>::infinity();
        for (int k = 0; k < 4; ++k) {
          if (IsOscillatory(at(k)) && at(k).real() > best) {
            best = at(k).real();
            r.flutter_frequency_hz = std::abs(at(k).imag()) / (2.0 * M_PI);
          }
        }
      }
      if (!r.divergence_speed_mps && (prev_div > 0.0) != (d_ind > 0.0)) {
        r.divergence_speed_mps = Bisect([&](double v) { return DivergenceIndicator(s, v, added); },
                                        prev_u, u, o.relative_tolerance, &r.eigen_evaluations);
      }
    } else if (f_ind > 0.0) {
      throw ComputationError("flutter: the airfoil is already unstable at the sweep start U = " +
                             FormatSignificant(u, 10) + " m/s (negative damping or stiffness?)");
    }
    prev_flutter = f_ind;
    prev_div = d_ind;
    prev_u = u;
  }
  return r;
}

std::string FlutterResult::BriefReport() const {
  std::string out;
  if (!found) {
    out = "no flutter between " + FormatSignificant(speed_min_mps, 10) + " and " +
          FormatSignificant(speed_max_mps, 10) + " m/s";
  } else {
    char b[200];
    std::snprintf(b, sizeof(b), "flutter speed %.6g m/s, flutter frequency %.5g Hz",
                  flutter_speed_mps, flutter_frequency_hz);
    out = b;
  }
  out += divergence_speed_mps
             ? ", divergence speed " + FormatSignificant(*divergence_speed_mps, 10) + " m/s"
             : ", no divergence in the swept range";
  return out;
}

std::string FlutterResult::ToJson() const { return FlutterResultToJson(*this).dump(2); }

void WriteVgCsv(const std::string& path, const FlutterResult& r) {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os << "# vsds flutter V-g/V-f data: eigenvalues of the linearized airfoil, tracked by "
          "continuity\n";
    os << "speed_mps";
    for (int i = 1; i <= 4; ++i) {
      os << ",mode" << i << "_frequency_hz,mode" << i << "_damping_ratio,mode" << i << "_real,mode"
         << i << "_imag";
    }
    os << "\n";
    char b[96];
    for (const VgPoint& p : r.vg) {
      os << FormatSignificant(p.speed_mps, 10);
      for (int i = 0; i < 4; ++i) {
        const std::complex<double> l = p.eigenvalues(i);
        const double mag = std::abs(l);
        std::snprintf(b, sizeof(b), ",%.10g,%.10g,%.10g,%.10g", std::abs(l.imag()) / (2 * M_PI),
                      mag > 0.0 ? -l.real() / mag : 0.0, l.real(), l.imag());
        os << b;
      }
      os << "\n";
    }
  });
}

Eigen::Matrix<double, 5, 1> CharacteristicPolynomial(const sim::Scenario& s, double u,
                                                     const Eigen::Vector2d& added) {
  const sim::LinearizedAirfoil lin = sim::LinearizeAboutEquilibrium(s, u, added);
  const Eigen::Matrix2d& M = lin.M;
  const Eigen::Matrix2d& C = lin.C;
  const Eigen::Matrix2d& K = lin.K;
  // (m s² + c s + k) products, coefficient of s^j at index j.
  auto product = [](double m1, double c1, double k1, double m2, double c2, double k2) {
    Eigen::Matrix<double, 5, 1> p;
    p << k1 * k2, c1 * k2 + k1 * c2, m1 * k2 + c1 * c2 + k1 * m2, m1 * c2 + c1 * m2, m1 * m2;
    return p;
  };
  return product(M(0, 0), C(0, 0), K(0, 0), M(1, 1), C(1, 1), K(1, 1)) -
         product(M(0, 1), C(0, 1), K(0, 1), M(1, 0), C(1, 0), K(1, 0));
}

HurwitzBoundary HurwitzFlutterBoundary(const sim::Scenario& s, const FlutterOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("flutter options: " + why);
  auto delta3 = [&](double u) {
    const Eigen::Matrix<double, 5, 1> a = CharacteristicPolynomial(s, u, o.added_mass);
    return a(3) * a(2) * a(1) - a(4) * a(1) * a(1) - a(3) * a(3) * a(0);
  };
  HurwitzBoundary hb;
  const double du = (o.speed_max_mps - o.speed_min_mps) / (o.sweep_points - 1);
  double prev = delta3(o.speed_min_mps);
  for (int i = 1; i < o.sweep_points; ++i) {
    const double u = o.speed_min_mps + du * i;
    const double d = delta3(u);
    if (prev > 0.0 && d <= 0.0) {
      int evaluations = 0;
      hb.found = true;
      hb.flutter_speed_mps = Bisect(delta3, u - du, u, o.relative_tolerance, &evaluations);
      const Eigen::Matrix<double, 5, 1> a =
          CharacteristicPolynomial(s, hb.flutter_speed_mps, o.added_mass);
      hb.flutter_frequency_hz = std::sqrt(a(1) / a(3)) / (2.0 * M_PI);
      break;
    }
    prev = d;
  }
  return hb;
}

}  // namespace vsds::analysis
