#include "observer_tuning/motions.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "common/error.h"
#include "observer_tuning/encoder.h"

namespace vsds::observer_tuning {
namespace {

constexpr double kDurationS = 5.0;  // long enough for 2 periods of the slowest tone after warm-up
// Warm-up: the source's hand-tuned gains have a pole near −4 rad/s; 1 s is 4 of its time
// constants, so the initial transient (started at zero velocity) is out of the scores.
constexpr double kWarmupS = 1.0;

TestMotion Allocate(const std::string& name, const std::string& description, bool tuning,
                    double rate_hz, double duration_s, double warmup_s) {
  TestMotion m;
  m.name = name;
  m.description = description;
  m.tuning = tuning;
  m.rate_hz = rate_hz;
  m.warmup_s = warmup_s;
  const int n = static_cast<int>(std::lround(duration_s * rate_hz)) + 1;
  m.q.setZero(2, n);
  m.v.setZero(2, n);
  return m;
}

// Sum of sines with equal velocity amplitude per tone (so every band counts) and Schroeder-like
// phases (low crest factor), plus a phase offset per DOF.
TestMotion Multisine(const std::string& name, bool tuning, const std::vector<double>& f_hz,
                     double phase_offset, double rate_hz) {
  TestMotion m = Allocate(name,
                          "sum of sines " + std::to_string(f_hz.front()).substr(0, 3) + "-" +
                              std::to_string(f_hz.back()).substr(0, 3) + " Hz",
                          tuning, rate_hz, kDurationS, kWarmupS);
  const double v_amp[2] = {0.03, 0.15};  // per tone: m/s, rad/s
  const int k_tones = static_cast<int>(f_hz.size());
  for (int j = 0; j < m.samples(); ++j) {
    const double t = j / rate_hz;
    for (int d = 0; d < 2; ++d) {
      double q = 0, v = 0;
      for (int k = 0; k < k_tones; ++k) {
        const double w = 2 * kPi * f_hz[k];
        const double phi = -kPi * k * (k + 1) / k_tones + phase_offset * (d + 1) * (k + 1);
        q += v_amp[d] / w * std::sin(w * t + phi);
        v += v_amp[d] * std::cos(w * t + phi);
      }
      m.q(d, j) = q;
      m.v(d, j) = v;
    }
  }
  return m;
}

// Flutter-like limit cycle: amplitude grows logistically from 5 % to its final value (onset), the
// pitch leads the plunge; `harmonic3` adds the odd harmonic a hardening spring produces.
TestMotion LimitCycle(const std::string& name, bool tuning, double f_hz, double h_amp_m,
                      double alpha_amp_rad, double growth_time_s, double harmonic3,
                      double rate_hz) {
  std::ostringstream d;
  d << "growing limit cycle " << f_hz << " Hz";
  TestMotion m = Allocate(name, d.str(), tuning, rate_hz, kDurationS, kWarmupS);
  const double amp[2] = {h_amp_m, alpha_amp_rad};
  const double lead[2] = {0.0, 50.0 * kPi / 180.0};
  const double w = 2 * kPi * f_hz;
  const double t_mid = 2.5;  // s, middle of the onset
  for (int j = 0; j < m.samples(); ++j) {
    const double t = j / rate_hz;
    // A(t) = A / (1 + exp(−(t − t_mid)/τ)), A' = A/τ · s (1 − s) with s the logistic.
    const double s = 1.0 / (1.0 + std::exp(-(t - t_mid) / growth_time_s));
    const double ds = s * (1.0 - s) / growth_time_s;
    for (int k = 0; k < 2; ++k) {
      const double th = w * t + lead[k];
      const double shape = std::sin(th) + harmonic3 * std::sin(3 * th);
      const double dshape = w * std::cos(th) + 3 * w * harmonic3 * std::cos(3 * th);
      m.q(k, j) = amp[k] * s * shape;
      m.v(k, j) = amp[k] * (ds * shape + s * dshape);
    }
  }
  return m;
}

// Logarithmic sweep f0 → f1 with constant velocity amplitude.
TestMotion Chirp(double f0, double f1, double rate_hz) {
  TestMotion m = Allocate("chirp", "log chirp 0.5-8 Hz", false, rate_hz, kDurationS, kWarmupS);
  const double v_amp[2] = {0.08, 0.4};
  const double c = std::log(f1 / f0) / kDurationS;  // ω(t) = ω0 e^{ct}
  const double w0 = 2 * kPi * f0;
  for (int j = 0; j < m.samples(); ++j) {
    const double t = j / rate_hz;
    const double w = w0 * std::exp(c * t);
    const double th = w0 * (std::exp(c * t) - 1.0) / c;
    for (int k = 0; k < 2; ++k) {
      const double phase = th + k * 0.7;
      // q = V/ω sin θ  ⇒  q̇ = V cos θ − V c/ω sin θ  (since dω/dt = c ω)
      m.q(k, j) = v_amp[k] / w * std::sin(phase);
      m.v(k, j) = v_amp[k] * std::cos(phase) - v_amp[k] * c / w * std::sin(phase);
    }
  }
  return m;
}

TestMotion SlowSine(const std::string& name, bool tuning, double f_hz, const Eigen::Vector2d& amp,
                    double rate_hz) {
  TestMotion m = SineMotion(f_hz, amp, kDurationS, kWarmupS, rate_hz);
  std::ostringstream d;
  d << "slow sine " << f_hz << " Hz, " << 1e3 * amp[0] << " mm / " << amp[1] << " rad";
  m.name = name;
  m.description = d.str();
  m.tuning = tuning;
  return m;
}

}  // namespace

std::vector<TestMotion> BuiltinMotions(double rate_hz) {
  std::vector<TestMotion> m;
  m.push_back(Multisine("multisine-a", true, {0.5, 1.1, 2.3, 3.7, 5.3, 7.9}, 0.0, rate_hz));
  m.push_back(LimitCycle("lco-a", true, 2.4, 0.012, 0.09, 0.35, 0.0, rate_hz));
  m.push_back(Multisine("multisine-b", false, {0.7, 1.6, 2.9, 4.4, 6.1, 8.0}, 1.3, rate_hz));
  m.push_back(LimitCycle("lco-b", false, 2.8, 0.02, 0.14, 0.5, 0.05, rate_hz));
  m.push_back(Chirp(0.5, 8.0, rate_hz));
  m.push_back(SlowSine("slow-a", true, 0.35, Eigen::Vector2d(0.003, 0.03), rate_hz));
  m.push_back(SlowSine("slow-b", false, 0.6, Eigen::Vector2d(0.0015, 0.015), rate_hz));
  return m;
}

std::vector<std::string> BuiltinMotionNames() {
  return {"multisine-a", "lco-a", "slow-a", "multisine-b", "lco-b", "chirp", "slow-b"};
}

TestMotion SineMotion(double f_hz, const Eigen::Vector2d& amplitude, double duration_s,
                      double warmup_s, double rate_hz) {
  std::ostringstream d;
  d << "sine " << f_hz << " Hz";
  TestMotion m = Allocate("sine", d.str(), false, rate_hz, duration_s, warmup_s);
  const double w = 2 * kPi * f_hz;
  for (int j = 0; j < m.samples(); ++j) {
    const double t = j / rate_hz;
    for (int k = 0; k < 2; ++k) {
      m.q(k, j) = amplitude[k] * std::sin(w * t);
      m.v(k, j) = amplitude[k] * w * std::cos(w * t);
    }
  }
  return m;
}

TestMotion LoadMotionLog(const std::string& path, double rate_hz) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the motion log");
  const char* kRequired[5] = {"t", "h_m", "alpha_rad", "h_dot_m_s", "alpha_dot_rad_s"};
  std::string line;
  int line_no = 0;
  std::map<std::string, int> column;
  int n_columns = 0;
  std::vector<std::array<double, 5>> rows;
  auto fail = [&](const std::string& what) {
    throw InputError(path + ": line " + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      const auto b = cell.find_first_not_of(" \t");
      const auto e = cell.find_last_not_of(" \t");
      cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    if (column.empty()) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) column[cells[i]] = i;
      n_columns = static_cast<int>(cells.size());
      for (const char* name : kRequired) {
        if (!column.count(name))
          fail(std::string("header lacks the required column '") + name + "'");
      }
      continue;
    }
    if (static_cast<int>(cells.size()) != n_columns) {
      fail("expected " + std::to_string(n_columns) + " cells, got " + std::to_string(cells.size()));
    }
    std::array<double, 5> r;
    for (int k = 0; k < 5; ++k) {
      const std::string& c = cells[column[kRequired[k]]];
      char* end = nullptr;
      r[k] = std::strtod(c.c_str(), &end);
      if (c.empty() || *end != '\0' || !std::isfinite(r[k])) {
        fail(std::string("column '") + kRequired[k] + "': expected a finite number, got '" + c +
             "'");
      }
    }
    if (!rows.empty()) {
      const double dt = r[0] - rows.back()[0];
      constexpr double kRelativeTolerance = 1e-6;  // timestamps printed with ≥ 9 digits
      if (std::abs(dt * rate_hz - 1.0) > kRelativeTolerance) {
        fail("sampling is not uniform at the loop rate " + std::to_string(rate_hz) +
             " Hz (time step " + std::to_string(dt) + " s)");
      }
    }
    rows.push_back(r);
  }
  if (column.empty()) throw InputError(path + ": no header row");
  if (rows.size() < 10) throw InputError(path + ": fewer than 10 samples");
  TestMotion m;
  m.name = "log";
  m.description = "log " + path;
  m.rate_hz = rate_hz;
  m.warmup_s = 0.0;
  m.q.resize(2, rows.size());
  m.v.resize(2, rows.size());
  for (size_t j = 0; j < rows.size(); ++j) {
    m.q(0, j) = rows[j][1];
    m.q(1, j) = rows[j][2];
    m.v(0, j) = rows[j][3];
    m.v(1, j) = rows[j][4];
  }
  // Score after the slowest built-in warm-up or a fifth of the log, whichever is shorter.
  m.warmup_s = std::min(kWarmupS, 0.2 * rows.size() / rate_hz);
  return m;
}

}  // namespace vsds::observer_tuning
