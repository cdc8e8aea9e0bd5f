#include "campaign/sweep.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <tuple>

#include "analysis/flutter.h"
#include "bundle/run.h"
#include "campaign/parallel.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "common/hash.h"
#include "common/text.h"
#include "common/version.h"
#include "config/controller_config.h"
#include "runtime/loop.h"
#include "sim/rig.h"
#include "sim/scenario.h"

namespace vsds::campaign {

namespace fs = std::filesystem;

namespace {

bool ParseNumber(const std::string& cell, double* v) {
  size_t used = 0;
  try {
    *v = std::stod(cell, &used);
  } catch (const std::exception&) {
    return false;
  }
  while (used < cell.size() && std::isspace(static_cast<unsigned char>(cell[used]))) ++used;
  return used == cell.size() && std::isfinite(*v);
}

}  // namespace

std::vector<double> ParseAirspeeds(const std::string& text, const std::string& what) {
  auto fail = [&](const std::string& m) -> std::vector<double> {
    throw InputError(what + ": '" + text + "': " + m);
  };
  std::vector<double> speeds;
  if (text.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    double a = 0, step = 0, b = 0;
    if (parts.size() != 3 || !ParseNumber(parts[0], &a) || !ParseNumber(parts[1], &step) ||
        !ParseNumber(parts[2], &b)) {
      return fail("expected START:STEP:STOP in m/s, e.g. 12:0.5:16");
    }
    if (!(step > 0)) return fail("the step must be > 0");
    if (b < a) return fail("STOP must not be below START");
    const double count = std::floor((b - a) / step + 1e-3) + 1;
    if (count > kMaxAirspeeds)
      return fail("more than " + std::to_string(kMaxAirspeeds) + " airspeeds");
    for (int i = 0; i < static_cast<int>(count); ++i) speeds.push_back(a + i * step);
  } else {
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ',');) {
      double v = 0;
      if (!ParseNumber(p, &v)) return fail("expected a comma-separated list of airspeeds in m/s");
      speeds.push_back(v);
    }
    if (speeds.size() > static_cast<size_t>(kMaxAirspeeds)) {
      return fail("more than " + std::to_string(kMaxAirspeeds) + " airspeeds");
    }
  }
  if (speeds.empty()) return fail("no airspeed given");
  std::sort(speeds.begin(), speeds.end());
  for (size_t i = 0; i < speeds.size(); ++i) {
    if (!(speeds[i] > 0)) return fail("airspeeds must be > 0 m/s");
    if (i > 0 && speeds[i] == speeds[i - 1])
      return fail("airspeed " + FormatFixed(speeds[i], 4) + " twice");
  }
  return speeds;
}

bool SweepOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (config_path.empty()) return fail("--config is required");
  if (scenario_path.empty()) return fail("--scenario is required");
  if (out_dir.empty()) return fail("--out is required");
  if (airspeeds.empty()) return fail("--airspeeds: no airspeed given");
  if (!std::is_sorted(airspeeds.begin(), airspeeds.end()) || !(airspeeds.front() > 0))
    return fail("--airspeeds must be positive and ascending");
  if (!(duration_s > 0) || duration_s > 3600) return fail("--duration must be in (0, 3600] s");
  if (jobs < 0 || jobs > 256) return fail("--jobs must be in [0, 256] (0 = one per core)");
  if (!(bisection_relative_tolerance > 0) || bisection_relative_tolerance > 0.1)
    return fail("bisection tolerance must be in (0, 0.1]");
  if (max_bisection_runs < 0 || max_bisection_runs > 60)
    return fail("bisection runs must be in [0, 60]");
  if (extrapolation_points < 2) return fail("the damping extrapolation needs at least 2 points");
  if (!(tap_duration_s >= 4.0) || tap_duration_s > 3600)
    return fail("--tap-duration must be in [4, 3600] s");
  if (!(tap_counts >= 0) || tap_counts > 1e6) return fail("--tap-counts must be in [0, 1e6]");
  if (taps < 1 || taps > kMaxTaps)
    return fail("--taps must be in [1, " + std::to_string(kMaxTaps) + "]");
  if (onset_seeds < 1 || onset_seeds > kMaxTaps)
    return fail("--onset-seeds must be in [1, " + std::to_string(kMaxTaps) + "]");
  return modal.IsValid(error);
}

LinearModes LinearModesAt(const sim::Scenario& scenario, double airspeed_mps) {
  const Eigen::Matrix4d A = sim::LinearizeAboutEquilibrium(scenario, airspeed_mps).A;
  const Eigen::Vector4cd lam = Eigen::EigenSolver<Eigen::Matrix4d>(A).eigenvalues();
  LinearModes m;
  for (int i = 0; i < 4; ++i) {
    if (lam[i].imag() >= 0) m.modes.push_back(ModeFromEigenvalue(lam[i].real(), lam[i].imag()));
  }
  SortModes(&m.modes);
  for (size_t i = 0; i < m.modes.size(); ++i) {
    if (m.modes[i].oscillatory &&
        (m.flutter_mode < 0 || m.modes[i].damping_ratio < m.modes[m.flutter_mode].damping_ratio)) {
      m.flutter_mode = static_cast<int>(i);
    }
  }
  return m;
}

uint64_t TapSeed(uint64_t seed, int tap) {
  if (tap == 0) return seed;
  // SplitMix64 of the seed offset by the tap: a bijection of its input, so distinct taps of one
  // seed get distinct seeds.
  return SplitMix64Finalize(seed + 0x9E3779B97F4A7C15ULL * static_cast<uint64_t>(tap));
}

EnsembleRatio RatioOfEnsembles(const EnsembleFigures& a, const EnsembleFigures& b) {
  auto ratio = [](double x, double ux, double y, double uy, double* r, double* ur) {
    *r = x / y;
    *ur = std::abs(*r) * std::hypot(ux / x, uy / y);
  };
  EnsembleRatio r;
  ratio(a.frequency_hz, a.frequency_standard_error_hz, b.frequency_hz,
        b.frequency_standard_error_hz, &r.frequency, &r.frequency_standard_error);
  ratio(a.damping_ratio, a.damping_standard_error, b.damping_ratio, b.damping_standard_error,
        &r.damping, &r.damping_standard_error);
  return r;
}

bool SustainedOscillation(const LcoMetricsView& m, double max_decay) {
  const analysis::LcoOptions lo;
  return m.alpha_amplitude_rad >= lo.min_alpha_amplitude_rad && m.cycles >= lo.min_cycles &&
         m.amplitude_ratio >= 1.0 - max_decay;
}

namespace {

struct Context {
  const SweepOptions& o;
  Json scenario_json;
  sim::Scenario scenario;
  std::mutex progress_mutex;
  const std::function<void(const std::string&)>& progress;
  size_t runs_done = 0, runs_planned = 0;
  double tap_scale = 1.0;  // SweepOptions::tap_counts: the factor on the scenario's initial state
  void Report(const std::string& line) {
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++runs_done;
    if (progress)
      progress("[" + std::to_string(runs_done) + "/" + std::to_string(runs_planned) + "] " + line);
  }
};

std::string RigTag(const std::string& rig) {
  std::string tag;
  for (char c : rig) tag += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return tag;
}

double RmsAboutMean(const std::vector<double>& x, size_t begin) {
  if (begin >= x.size()) return 0.0;
  double mean = 0;
  for (size_t i = begin; i < x.size(); ++i) mean += x[i];
  mean /= double(x.size() - begin);
  double ss = 0;
  for (size_t i = begin; i < x.size(); ++i) ss += (x[i] - mean) * (x[i] - mean);
  return std::sqrt(ss / double(x.size() - begin));
}

// SweepOptions::tap_counts on `scenario` (vsds.scenario/1): its initial state scaled so that its
// largest displacement is that many counts of the rig's encoders. Returns the factor (1 when
// tap_counts is 0 or the scenario starts at rest).
double SizeTapToEncoders(const SweepOptions& o, Json* scenario) {
  if (o.tap_counts == 0 || !scenario->contains("initial")) return 1.0;
  const sim::RigParameters rig = o.rig_params_path.empty()
                                     ? sim::DefaultRigParameters()
                                     : sim::LoadRigParameters(o.rig_params_path);
  Json& x0 = (*scenario)["initial"];
  const double counts = std::max(std::abs(x0.value("h_m", 0.0)) / rig.plunge.q_per_count(),
                                 std::abs(x0.value("alpha_rad", 0.0)) / rig.pitch.q_per_count());
  if (!(counts > 0)) return 1.0;
  const double scale = o.tap_counts / counts;
  for (const char* key : {"h_m", "alpha_rad", "h_dot_m_s", "alpha_dot_rad_s"}) {
    if (x0.contains(key)) x0[key] = scale * x0[key].get<double>();
  }
  return scale;
}

// One scenario file per run (rig and airspeed in the name): the runs are re-playable by hand
// with `vsds run`, and concurrent runs never share a file being written. Returns its path.
std::string WriteRunScenario(const Context& c, const std::string& rig, double airspeed) {
  Json sj = c.scenario_json;
  sj["airspeed_mps"] = airspeed;
  const std::string path =
      (fs::path(c.o.out_dir) / "scenarios" /
       (c.scenario.name + "_" + RigTag(rig) + "_" + FormatFixed(airspeed, 5) + ".json"))
          .string();
  WriteJsonFileAtomically(path, sj);
  return path;
}

// The oscillation of a finished run over its last quarter, the onset criterion on it and the
// linear model's modes at its airspeed (the fit comes after: FitBelowFlutter).
void MeasureOscillation(const Context& c, const bundle::RunSummary& s,
                        const runtime::RunTrace& trace, SweepPoint* p) {
  PointFigures& f = p->figures;
  f.lco = s.flutter.lco;
  p->amplitude_ratio = s.flutter.amplitude_ratio;
  f.sustained = SustainedOscillation(
      {s.flutter.alpha_amplitude_rad, s.flutter.amplitude_ratio, s.flutter.cycles}, c.o.max_decay);
  f.h_amplitude_m = s.flutter.h_amplitude_m;
  f.alpha_amplitude_rad = s.flutter.alpha_amplitude_rad;
  f.lco_frequency_hz = s.flutter.frequency_hz;
  for (int i = 0; i < 2; ++i) p->tracking_nrmse_percent[i] = s.dofs[i].tracking_nrmse_percent;
  // The same last quarter as the LCO metrics (analysis::LcoOptions::window_fraction).
  const size_t quarter = trace.size() - trace.size() / 4;
  p->residual_h_rms_m = RmsAboutMean(trace.q[0], quarter);
  f.residual_alpha_rms_rad = RmsAboutMean(trace.q[1], quarter);
  p->linear = LinearModesAt(c.scenario, p->airspeed_mps);
  if (p->linear.flutter_mode >= 0) {
    const ModeEstimate& l = p->linear.modes[p->linear.flutter_mode];
    f.linear_flutter_mode = LinearModeFigures{l.frequency_hz, l.damping_ratio};
  }
}

// A grid point whose tap decayed without a fault: the ensemble's airspeeds.
bool BelowFlutter(const SweepPoint& p) { return !p.figures.sustained && p.final_state != "FAULT"; }

// The ideal springs ignore the seed (bundle::IdealRigBackend replays the noise-free simulation):
// their taps would all repeat the grid run.
bool SeedDependent(const std::string& rig) { return rig != "ideal"; }

TapFit TapOf(const SweepPoint& p, uint64_t seed) {
  TapFit t;
  t.seed = seed;
  t.final_state = p.final_state;
  t.sustained = p.figures.sustained;
  t.flutter_mode = p.figures.flutter_mode;
  t.fit_percent_h = p.fit.fit_percent_h;
  t.fit_percent_alpha = p.fit.fit_percent_alpha;
  if (!t.flutter_mode) t.failure = p.fit.ok ? "no oscillatory mode in the fit" : p.fit.failure;
  return t;
}

// The free-decay fit of the first `n` samples of a run's trace, from the release (the first
// sample with the virtual law fully on: the ramp from the restrain hold is over).
ModalFit FitTrace(const Context& c, const runtime::RunTrace& trace, size_t n, double rate_hz) {
  n = std::min(n, trace.size());
  double release_s = n ? trace.t_s[n - 1] : 0.0;
  for (size_t i = 0; i < n; ++i) {
    if (trace.law_scale[i] >= 1.0 - 1e-12) {
      release_s = trace.t_s[i];
      break;
    }
  }
  auto head = [n](const std::vector<double>& x) {
    return std::vector<double>(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n));
  };
  return FitFreeDecay(head(trace.t_s), head(trace.q[0]), head(trace.q[1]), rate_hz, release_s,
                      c.o.modal);
}

// The fit's oscillatory mode nearest the linear flutter mode (-1: none) and its figures.
int FlutterModeOf(const ModalFit& fit, const PointFigures& f,
                  std::optional<FlutterModeFigures>* figures) {
  if (!fit.ok || !f.linear_flutter_mode) return -1;
  const int k = NearestOscillatoryMode(fit.modes, f.linear_flutter_mode->frequency_hz);
  if (k >= 0) {
    const ModeEstimate& m = fit.modes[k];
    *figures =
        FlutterModeFigures{m.frequency_hz, m.frequency_std_hz, m.damping_ratio, m.damping_std};
  }
  return k;
}

// Below flutter (no sustained oscillation, no fault): the free-decay modal fit from the release,
// and its mode nearest the linear flutter mode as the point's flutter mode.
void FitBelowFlutter(const Context& c, const bundle::RunReport& report,
                     const runtime::RunTrace& trace, SweepPoint* p) {
  PointFigures& f = p->figures;
  if (f.sustained) {
    p->fit.failure = "above flutter (sustained oscillation)";
    return;
  }
  if (report.fault != "none") {
    p->fit.failure = "the run ended in FAULT (" + report.fault + ")";
    return;
  }
  p->fit = FitTrace(c, trace, trace.size(), report.summary.rate_hz);
  p->fit_flutter_mode = FlutterModeOf(p->fit, f, &f.flutter_mode);
  // The grid run is its ensemble's tap 0, fitted over the taps' shorter record when they have one
  // (SweepOptions::tap_duration_s), so that every tap is measured the same way.
  if (p->bisection || p->tap > 0 || c.o.taps < 2) return;
  const size_t n = static_cast<size_t>(std::lround(c.o.TapDuration() * report.summary.rate_hz)) + 1;
  if (n >= trace.size()) {
    p->taps.push_back(TapOf(*p, c.o.seed));
    return;
  }
  SweepPoint short_record = *p;
  short_record.figures.flutter_mode.reset();
  short_record.fit = FitTrace(c, trace, n, report.summary.rate_hz);
  FlutterModeOf(short_record.fit, f, &short_record.figures.flutter_mode);
  p->taps.push_back(TapOf(short_record, c.o.seed));
}

// The progress line of one point (without its timings).
std::string PointLine(const SweepPoint& p) {
  const PointFigures& f = p.figures;
  std::string line =
      p.rig + " " + FormatFixed(p.airspeed_mps, 4) + " m/s" + (p.bisection ? " (bisection)" : "") +
      (p.tap > 0 ? " (tap " + std::to_string(p.tap + 1) + ")" : "") +
      (p.chain > 0 ? " (onset seed " + std::to_string(p.chain + 1) + ")" : "") + ": ";
  if (f.sustained) {
    return line + (f.lco ? "LCO" : "growing") + ", alpha " +
           FormatFixed(f.alpha_amplitude_rad * 180 / M_PI, 3) + " deg, " +
           FormatFixed(f.lco_frequency_hz, 3) + " Hz";
  }
  if (f.flutter_mode) {
    const FlutterModeFigures& m = *f.flutter_mode;
    const LinearModeFigures& l = *f.linear_flutter_mode;
    return line + "decays, flutter mode " + FormatFixed(m.frequency_hz, 3) + " Hz zeta " +
           FormatFixed(m.damping_ratio, 4) + " +- " + FormatFixed(m.damping_std, 4) + " (linear " +
           FormatFixed(l.frequency_hz, 3) + " Hz zeta " + FormatFixed(l.damping_ratio, 4) + ")";
  }
  if (p.fit.ok) return line + "decays, no oscillatory mode in the fit";
  return line + "decays, no modal fit (" + p.fit.failure + ")";
}

// One run: a grid or bisection run (tap 0, the sweep's seed), a tap of the ensemble (tap > 0: its
// seed and SweepOptions::tap_duration_s), or a run of onset chain `chain` (its seed, the full
// duration).
SweepPoint RunOne(Context& c, const std::string& rig, double airspeed, bool bisection, int tap = 0,
                  int chain = 0) {
  const SweepOptions& o = c.o;
  const auto t0 = std::chrono::steady_clock::now();
  bundle::RunOptions ro;
  ro.config_path = o.config_path;
  ro.scenario_path = WriteRunScenario(c, rig, airspeed);
  ro.rig = rig;
  ro.rig_params_path = o.rig_params_path;
  ro.controller = o.controller;
  ro.duration_s = tap > 0 ? o.TapDuration() : o.duration_s;
  ro.seed = TapSeed(o.seed, tap > 0 ? tap : chain);
  runtime::RunTrace trace;
  ro.trace_out = &trace;
  const bundle::RunReport report = bundle::ExecuteRun(ro);
  const auto t_run = std::chrono::steady_clock::now();

  SweepPoint p;
  p.rig = rig;
  p.airspeed_mps = airspeed;
  p.bisection = bisection;
  p.tap = tap;
  p.chain = chain;
  p.final_state = report.final_state;
  MeasureOscillation(c, report.summary, trace, &p);
  FitBelowFlutter(c, report, trace, &p);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double run_secs = std::chrono::duration<double>(t_run - t0).count();
  c.Report(PointLine(p) + " [run " + FormatFixed(run_secs, 1) + " s, analysis " +
           FormatFixed(secs - run_secs, 1) + " s]");
  return p;
}

// Mean, sample standard deviation and standard error of the mean of `x` (not empty). A
// deterministic sample (runs that ignore the seed) has no spread: 0; fewer than two values: NaN.
void MeanScatterError(const std::vector<double>& x, bool deterministic, double* mean,
                      double* scatter, double* se) {
  double s = 0, ss = 0;
  for (double v : x) s += v;
  *mean = s / double(x.size());
  for (double v : x) ss += (v - *mean) * (v - *mean);
  if (deterministic) {
    *scatter = *se = 0.0;
  } else if (x.size() < 2) {
    *scatter = *se = std::nan("");
  } else {
    *scatter = std::sqrt(ss / double(x.size() - 1));
    *se = *scatter / std::sqrt(double(x.size()));
  }
}

// Mean, sample standard deviation and standard error of the taps' flutter modes.
std::optional<EnsembleFigures> EnsembleOf(const std::vector<TapFit>& taps, bool deterministic,
                                          int taps_represented) {
  EnsembleFigures e;
  e.taps = taps_represented;
  e.deterministic = deterministic;
  std::vector<const FlutterModeFigures*> m;
  for (const TapFit& t : taps) {
    if (t.flutter_mode) m.push_back(&*t.flutter_mode);
  }
  if (m.empty()) return std::nullopt;
  e.fitted = deterministic ? taps_represented : static_cast<int>(m.size());
  auto stats = [&](double FlutterModeFigures::*field, double* mean, double* scatter, double* se) {
    std::vector<double> x;
    for (const FlutterModeFigures* f : m) x.push_back(f->*field);
    MeanScatterError(x, deterministic, mean, scatter, se);
  };
  stats(&FlutterModeFigures::frequency_hz, &e.frequency_hz, &e.frequency_scatter_hz,
        &e.frequency_standard_error_hz);
  stats(&FlutterModeFigures::damping_ratio, &e.damping_ratio, &e.damping_scatter,
        &e.damping_standard_error);
  return e;
}

std::vector<const SweepPoint*> PointsOf(const std::vector<SweepPoint>& points,
                                        const std::string& rig) {
  std::vector<const SweepPoint*> r;
  for (const SweepPoint& p : points) {
    if (p.rig == rig) r.push_back(&p);
  }
  std::sort(r.begin(), r.end(), [](const SweepPoint* a, const SweepPoint* b) {
    return a->airspeed_mps < b->airspeed_mps;
  });
  return r;
}

// The grid's bracket: the last airspeed without an LCO below the first one with it.
OnsetEstimate Bracket(const std::vector<const SweepPoint*>& grid) {
  OnsetEstimate e;
  e.method = "bisection";
  size_t first = grid.size();
  for (size_t i = 0; i < grid.size(); ++i) {
    if (grid[i]->figures.sustained) {
      first = i;
      break;
    }
  }
  if (first == grid.size()) {
    e.note = "no sustained oscillation up to " + FormatFixed(grid.back()->airspeed_mps, 4) + " m/s";
  } else if (first == 0) {
    e.note = "sustained oscillation already at the lowest airspeed " +
             FormatFixed(grid.front()->airspeed_mps, 4) + " m/s";
  } else {
    e.found = true;
    e.bracket_low_mps = grid[first - 1]->airspeed_mps;
    e.bracket_high_mps = grid[first]->airspeed_mps;
    for (size_t i = first; i < grid.size(); ++i) {
      if (!grid[i]->figures.sustained) {
        e.note = "no sustained oscillation again at " + FormatFixed(grid[i]->airspeed_mps, 4) +
                 " m/s above the first LCO (the bracket is the lowest one)";
        break;
      }
    }
  }
  return e;
}

// Onset chain `chain` of `rig` from the grid's bracket (Bracket()): chain 0 bisects it with the
// sweep's seed; a chain > 0 first re-runs the bracket's two ends with its own seed (two of its
// `runs`), and bisects only while they still bracket. The chain's runs are appended to `runs`.
OnsetEstimate BisectChain(Context& c, const std::string& rig, const OnsetEstimate& grid_bracket,
                          int chain, std::vector<SweepPoint>* runs) {
  const SweepOptions& o = c.o;
  OnsetEstimate b = grid_bracket;
  if (!b.found) return b;
  double lo = b.bracket_low_mps, hi = b.bracket_high_mps;
  if (chain > 0) {
    runs->push_back(RunOne(c, rig, lo, true, 0, chain));
    const bool low_sustained = runs->back().figures.sustained;
    runs->push_back(RunOne(c, rig, hi, true, 0, chain));
    const bool high_sustained = runs->back().figures.sustained;
    b.runs += 2;
    if (low_sustained || !high_sustained) {
      b.found = false;
      b.note = "with seed " + std::to_string(TapSeed(o.seed, chain)) + " the grid's bracket " +
               FormatFixed(lo, 4) + " / " + FormatFixed(hi, 4) + " m/s does not bracket (" +
               (low_sustained ? "sustained" : "no sustained oscillation") + " at the low end, " +
               (high_sustained ? "sustained" : "none") + " at the high end)";
      return b;
    }
  }
  const int max_runs = o.max_bisection_runs + (chain > 0 ? 2 : 0);
  while (o.bisect && (hi - lo) / lo > o.bisection_relative_tolerance && b.runs < max_runs) {
    const double mid = 0.5 * (lo + hi);
    runs->push_back(RunOne(c, rig, mid, true, 0, chain));
    ++b.runs;
    (runs->back().figures.sustained ? hi : lo) = mid;
  }
  b.bracket_low_mps = lo;
  b.bracket_high_mps = hi;
  b.speed_mps = 0.5 * (lo + hi);
  if (!o.bisect) {
    b.note +=
        (b.note.empty() ? "" : "; ") + std::string("the grid bracket's midpoint (no bisection)");
  } else if ((hi - lo) / lo > o.bisection_relative_tolerance) {
    b.note +=
        (b.note.empty() ? "" : "; ") + std::string("stopped at the run limit before the tolerance");
  }
  return b;
}

// The chains' mean onset, scatter and standard error (OnsetEnsemble).
OnsetEnsemble EnsembleOfChains(std::vector<OnsetEnsemble::Chain> chains, bool deterministic) {
  OnsetEnsemble e;
  e.chains = std::move(chains);
  e.deterministic = deterministic;
  std::vector<double> speeds;
  for (const OnsetEnsemble::Chain& ch : e.chains) {
    if (ch.bisection.found) speeds.push_back(ch.bisection.speed_mps);
  }
  e.found = static_cast<int>(speeds.size());
  if (speeds.empty()) {
    e.mean_mps = e.scatter_mps = e.standard_error_mps = std::nan("");
  } else {
    MeanScatterError(speeds, deterministic, &e.mean_mps, &e.scatter_mps, &e.standard_error_mps);
  }
  return e;
}

OnsetEstimate Extrapolate(const std::vector<const SweepPoint*>& points, int count,
                          double below_mps) {
  OnsetEstimate e;
  e.method = "damping extrapolation";
  std::vector<const SweepPoint*> sub;
  for (const SweepPoint* p : points) {
    const bool fitted = p->figures.flutter_mode || p->figures.ensemble;
    if (!p->figures.sustained && fitted && p->airspeed_mps < below_mps) sub.push_back(p);
  }
  if (sub.size() < 2) {
    e.note = "fewer than 2 subcritical airspeeds with a modal fit";
    return e;
  }
  if (sub.size() > static_cast<size_t>(count)) sub.erase(sub.begin(), sub.end() - count);
  // Least-squares line ζ = a + b U through the points, root U = −a / b; ζ is the tap
  // ensemble's mean where the point has one (a single tap's ζ scatters by 1.6-6 %).
  double su = 0, sz = 0, suu = 0, suz = 0;
  const double n = double(sub.size());
  for (const SweepPoint* p : sub) {
    const PointFigures& f = p->figures;
    const double u = p->airspeed_mps,
                 z = f.ensemble ? f.ensemble->damping_ratio : f.flutter_mode->damping_ratio;
    su += u;
    sz += z;
    suu += u * u;
    suz += u * z;
    e.points_mps.push_back(u);
  }
  const double b = (n * suz - su * sz) / (n * suu - su * su), a = (sz - b * su) / n;
  if (!(b < 0)) {
    e.note = "the flutter mode's damping does not fall with airspeed over the points used";
    return e;
  }
  e.found = true;
  e.speed_mps = -a / b;
  e.note =
      "straight line through the " + std::to_string(sub.size()) + " highest subcritical airspeeds";
  return e;
}

Json ModesJson(const std::vector<ModeEstimate>& modes, bool with_std) {
  Json a = Json::array();
  for (const ModeEstimate& m : modes) {
    Json j = {{"oscillatory", m.oscillatory},
              {"eigenvalue", {m.real_per_s, m.imag_rad_s}},
              {"frequency_hz", m.frequency_hz},
              {"damping_ratio", m.damping_ratio}};
    if (with_std) {
      j["frequency_std_hz"] = m.frequency_std_hz;
      j["damping_std"] = m.damping_std;
    }
    a.push_back(j);
  }
  return a;
}

Json OnsetJson(const OnsetEstimate& e) {
  Json j = {{"method", e.method}, {"found", e.found}, {"note", e.note}};
  j["speed_mps"] = e.found ? Json(e.speed_mps) : Json(nullptr);
  if (e.method == "bisection") {
    j["bracket_low_mps"] = e.found ? Json(e.bracket_low_mps) : Json(nullptr);
    j["bracket_high_mps"] = e.found ? Json(e.bracket_high_mps) : Json(nullptr);
    j["runs"] = e.runs;
  } else {
    j["points_mps"] = e.points_mps;
  }
  return j;
}

Json OnsetEnsembleJson(const OnsetEnsemble& e) {
  Json chains = Json::array();
  for (const OnsetEnsemble::Chain& ch : e.chains) {
    Json j = OnsetJson(ch.bisection);
    j["seed"] = ch.seed;
    chains.push_back(j);
  }
  return {{"chains", chains},
          {"deterministic", e.deterministic},
          {"found", e.found},
          {"mean_mps", FiniteOrNull(e.mean_mps)},
          {"scatter_mps", FiniteOrNull(e.scatter_mps)},
          {"standard_error_mps", FiniteOrNull(e.standard_error_mps)}};
}

Json FlutterModeJson(const FlutterModeFigures& m) {
  return {{"frequency_hz", m.frequency_hz},
          {"frequency_std_hz", m.frequency_std_hz},
          {"damping_ratio", m.damping_ratio},
          {"damping_std", m.damping_std}};
}

Json TapsJson(const std::vector<TapFit>& taps) {
  Json a = Json::array();
  for (const TapFit& t : taps) {
    Json j = {{"seed", t.seed},
              {"final_state", t.final_state},
              {"sustained", t.sustained},
              {"flutter_mode", t.flutter_mode ? FlutterModeJson(*t.flutter_mode) : Json(nullptr)},
              {"fit_percent", {t.fit_percent_h, t.fit_percent_alpha}}};
    if (!t.failure.empty()) j["failure"] = t.failure;
    a.push_back(j);
  }
  return a;
}

// The ensemble of `p` (a point of the rig under test) over the ideal springs' at its airspeed.
std::optional<EnsembleRatio> RatioToIdeal(const SweepResult& r, const SweepPoint& p) {
  if (p.rig == "ideal" || p.bisection || !p.figures.ensemble) return std::nullopt;
  for (const SweepPoint& q : r.points) {
    if (q.rig == "ideal" && !q.bisection && q.airspeed_mps == p.airspeed_mps &&
        q.figures.ensemble) {
      return RatioOfEnsembles(*p.figures.ensemble, *q.figures.ensemble);
    }
  }
  return std::nullopt;
}

}  // namespace

LinearModes LinearModesAt(const std::string& scenario_path, double airspeed_mps) {
  return LinearModesAt(sim::LoadScenario(scenario_path), airspeed_mps);
}

std::string SweepResult::BriefReport() const {
  std::ostringstream s;
  size_t tap_runs = 0;
  for (const SweepPoint& p : points) {
    if (!p.taps.empty()) tap_runs += p.taps.size() - 1;
  }
  s << "sweep " << scenario_name << ": " << points.size() << " runs";
  if (tap_runs > 0) s << " and " << tap_runs << " more taps below flutter";
  s << " in " << FormatFixed(seconds, 1) << " s";
  if (linear_flutter_found) {
    s << "\n  linear flutter (ideal springs, vsds flutter): "
      << FormatFixed(linear_flutter_speed_mps, 4) << " m/s, "
      << FormatFixed(linear_flutter_frequency_hz, 3) << " Hz";
  }
  for (const RigSweep& r : rigs) {
    s << "\n  " << r.rig << ": onset ";
    for (const OnsetEstimate* e : {&r.bisection, &r.extrapolation}) {
      s << (e == &r.bisection ? "" : "; ") << e->method << " ";
      if (e->found) {
        s << FormatFixed(e->speed_mps, 4) << " m/s";
        if (linear_flutter_found) {
          s << " (" << FormatFixed(100 * (e->speed_mps / linear_flutter_speed_mps - 1), 2)
            << " % vs linear)";
        }
      } else {
        s << "not found (" << e->note << ")";
      }
    }
    if (r.onset_ensemble.chains.size() > 1) {
      const OnsetEnsemble& e = r.onset_ensemble;
      s << "; bisection over " << e.chains.size() << " seeds: ";
      if (e.found == 0) {
        s << "none found";
      } else {
        s << "mean " << FormatFixed(e.mean_mps, 4) << " +- " << FormatFixed(e.standard_error_mps, 4)
          << " m/s (scatter " << FormatFixed(e.scatter_mps, 4) << ", " << e.found << " found)";
      }
    }
  }
  return s.str();
}

// Every run of a sweep keeps its full trace in memory (the LCO metrics and the modal fit read it),
// so its duration at the config's rate must fit runtime::kMaxFullTraceSamples. Checked before
// anything is written; without it a sweep failed in its first run with `vsds run`'s message.
void RequireTraceFits(const SweepOptions& o) {
  const double rate_hz = config::LoadControllerConfig(o.config_path).rate_hz;
  if (!runtime::FullTraceFits(std::max(o.duration_s, o.TapDuration()), rate_hz)) {
    throw InputError("vsds sweep: --duration " + FormatFixed(o.duration_s, 1) + " s at " +
                     FormatFixed(rate_hz, 0) + " Hz (" + o.config_path +
                     "): a sweep run keeps its full trace in memory, at most " +
                     std::to_string(runtime::kMaxFullTraceSamples) + " samples (600 s at 10 kHz)");
  }
}

SweepResult RunSweep(const SweepOptions& o,
                     const std::function<void(const std::string&)>& progress) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("vsds sweep: " + why);
  RequireTraceFits(o);
  const auto t0 = std::chrono::steady_clock::now();
  Context c{o, ReadJsonFile(o.scenario_path), sim::LoadScenario(o.scenario_path), {}, progress};
  c.tap_scale = SizeTapToEncoders(o, &c.scenario_json);
  fs::create_directories(fs::path(o.out_dir) / "scenarios");

  SweepResult result;
  result.scenario_name = c.scenario.name;
  const analysis::FlutterResult linear =
      analysis::FindFlutterBoundary(c.scenario, analysis::FlutterOptions());
  result.linear_flutter_found = linear.found;
  if (linear.found) {
    result.linear_flutter_speed_mps = linear.flutter_speed_mps;
    result.linear_flutter_frequency_hz = linear.flutter_frequency_hz;
  }

  std::vector<std::string> rigs{o.rig};
  if (o.with_ideal.value_or(o.rig == "sim") && o.rig != "ideal") rigs.push_back("ideal");
  const size_t n = o.airspeeds.size();
  c.runs_planned = rigs.size() * n;
  std::vector<SweepPoint> grid(rigs.size() * n);
  RunParallel(grid.size(), o.jobs,
              [&](size_t k) { grid[k] = RunOne(c, rigs[k / n], o.airspeeds[k % n], false); });

  // Then, over the same pool, one task per onset chain (a sequential bisection; onset_seeds per
  // seed-dependent rig) and one per ensemble tap (taps 2..N of each grid point below flutter on a
  // seeded rig): the chains first, so that they start at once and the taps fill the other workers.
  struct TapTask {
    size_t point;
    int tap;
  };
  std::vector<TapTask> tap_tasks;
  for (size_t k = 0; k < grid.size(); ++k) {
    if (!BelowFlutter(grid[k]) || !SeedDependent(grid[k].rig)) continue;
    for (int t = 1; t < o.taps; ++t) tap_tasks.push_back({k, t});
  }
  std::vector<SweepPoint> tap_runs(tap_tasks.size());
  // The onset chains: one per seed on a seed-dependent rig, one on the ideal springs.
  struct ChainTask {
    size_t rig;
    int chain;
  };
  std::vector<ChainTask> chain_tasks;
  for (size_t r = 0; r < rigs.size(); ++r) {
    const int chains = SeedDependent(rigs[r]) ? o.onset_seeds : 1;
    for (int j = 0; j < chains; ++j) chain_tasks.push_back({r, j});
  }
  std::vector<OnsetEstimate> brackets(rigs.size()), chain_results(chain_tasks.size());
  std::vector<std::vector<SweepPoint>> chain_runs(chain_tasks.size());
  for (size_t r = 0; r < rigs.size(); ++r) brackets[r] = Bracket(PointsOf(grid, rigs[r]));
  {
    std::lock_guard<std::mutex> lock(c.progress_mutex);
    for (const ChainTask& t : chain_tasks) {
      if (brackets[t.rig].found)
        c.runs_planned += (o.bisect ? o.max_bisection_runs : 0) + (t.chain > 0 ? 2 : 0);
    }
    c.runs_planned += tap_tasks.size();
  }
  RunParallel(chain_tasks.size() + tap_tasks.size(), o.jobs, [&](size_t task) {
    if (task >= chain_tasks.size()) {
      const TapTask& t = tap_tasks[task - chain_tasks.size()];
      tap_runs[task - chain_tasks.size()] =
          RunOne(c, grid[t.point].rig, grid[t.point].airspeed_mps, false, t.tap);
      return;
    }
    const ChainTask& t = chain_tasks[task];
    chain_results[task] = BisectChain(c, rigs[t.rig], brackets[t.rig], t.chain, &chain_runs[task]);
  });
  std::vector<RigSweep> rig_sweeps(rigs.size());
  std::vector<std::vector<SweepPoint>> extra(rigs.size());  // chain 0's runs: the sweep's points
  std::vector<std::vector<OnsetEnsemble::Chain>> chains(rigs.size());
  for (size_t i = 0; i < chain_tasks.size(); ++i) {
    const ChainTask& t = chain_tasks[i];
    if (t.chain == 0) {
      rig_sweeps[t.rig].bisection = chain_results[i];
      extra[t.rig] = std::move(chain_runs[i]);
    }
    chains[t.rig].push_back({TapSeed(o.seed, t.chain), chain_results[i]});
  }
  for (size_t r = 0; r < rigs.size(); ++r) {
    rig_sweeps[r].rig = rigs[r];
    rig_sweeps[r].onset_ensemble = EnsembleOfChains(chains[r], !SeedDependent(rigs[r]));
  }
  for (size_t k = 0; k < grid.size(); ++k) {
    SweepPoint& p = grid[k];
    if (!BelowFlutter(p) || p.taps.empty()) continue;  // p.taps: tap 0 (FitBelowFlutter)
    for (size_t i = 0; i < tap_tasks.size(); ++i) {
      if (tap_tasks[i].point == k)
        p.taps.push_back(TapOf(tap_runs[i], TapSeed(o.seed, tap_tasks[i].tap)));
    }
    const bool deterministic = !SeedDependent(p.rig);
    p.figures.ensemble =
        EnsembleOf(p.taps, deterministic, deterministic ? o.taps : int(p.taps.size()));
  }
  for (size_t r = 0; r < rigs.size(); ++r) {
    for (size_t i = 0; i < n; ++i) result.points.push_back(grid[r * n + i]);
    for (SweepPoint& p : extra[r]) result.points.push_back(p);
  }
  std::stable_sort(result.points.begin(), result.points.end(),
                   [&](const SweepPoint& a, const SweepPoint& b) {
                     const size_t ra = std::find(rigs.begin(), rigs.end(), a.rig) - rigs.begin();
                     const size_t rb = std::find(rigs.begin(), rigs.end(), b.rig) - rigs.begin();
                     return ra != rb ? ra < rb : a.airspeed_mps < b.airspeed_mps;
                   });
  for (RigSweep& rs : rig_sweeps) {
    const double below = rs.bisection.found ? rs.bisection.bracket_high_mps : 1e300;
    rs.extrapolation = Extrapolate(PointsOf(result.points, rs.rig), o.extrapolation_points, below);
  }
  result.rigs = rig_sweeps;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteJsonFileAtomically((fs::path(o.out_dir) / "sweep.json").string(), SweepToJson(o, result));
  WriteFileAtomically((fs::path(o.out_dir) / "sweep.csv").string(), SweepToCsv(result));
  return result;
}

Json SweepToJson(const SweepOptions& o, const SweepResult& r) {
  Json j;
  j["format"] = "vsds.sweep/1";
  j["vsds_version"] = kVersion;
  const Json cfg = ReadJsonFile(o.config_path);
  j["inputs"] = {{"config", o.config_path},
                 {"config_hash", cfg.value("content_hash", "")},
                 {"scenario", o.scenario_path},
                 {"scenario_name", r.scenario_name},
                 {"rig", o.rig},
                 {"controller", control::ToString(o.controller)},
                 {"duration_s", o.duration_s},
                 {"seed", o.seed},
                 {"taps", o.taps},
                 {"tap_duration_s", o.TapDuration()},
                 {"tap_counts", o.tap_counts},
                 {"airspeeds_mps", o.airspeeds}};
  j["method"] = {
      {"lco_criterion",
       "SustainedOscillation over the last quarter of each run: alpha amplitude >= " +
           FormatSignificant(analysis::LcoOptions().min_alpha_amplitude_rad, 3) +
           " rad, at least " + std::to_string(analysis::LcoOptions().min_cycles) +
           " cycles, second half's amplitude >= (1 - " + FormatSignificant(o.max_decay, 3) +
           ") x the first half's"},
      {"bisection_relative_tolerance", o.bisection_relative_tolerance},
      {"max_bisection_runs", o.max_bisection_runs},
      {"onset_seeds", o.onset_seeds},
      {"extrapolation_points", o.extrapolation_points},
      {"tap_ensemble",
       "below flutter, taps free decays per grid airspeed, tap k with seed TapSeed(seed, k) "
       "(tap 0: the grid run), each fitted over its first tap_duration_s; mean, sample standard "
       "deviation and standard error of the "
       "fitted flutter modes; the ideal springs ignore the seed: one run, standard error 0"},
      {"modal_fit",
       {{"fit_rate_hz", o.modal.fit_rate_hz},
        {"window_s", o.modal.window_s},
        {"model", "identify::IdentifyMimo, order 4, the free decay as an impulse response"}}}};
  j["linear"] = {{"found", r.linear_flutter_found},
                 {"flutter_speed_mps",
                  r.linear_flutter_found ? Json(r.linear_flutter_speed_mps) : Json(nullptr)},
                 {"flutter_frequency_hz",
                  r.linear_flutter_found ? Json(r.linear_flutter_frequency_hz) : Json(nullptr)}};
  Json rigs = Json::array();
  for (const RigSweep& s : r.rigs) {
    Json onset = {{"bisection", OnsetJson(s.bisection)},
                  {"extrapolation", OnsetJson(s.extrapolation)}};
    onset["ensemble"] = OnsetEnsembleJson(s.onset_ensemble);
    rigs.push_back({{"rig", s.rig}, {"onset", onset}});
  }
  j["rigs"] = rigs;
  Json pts = Json::array();
  for (const SweepPoint& p : r.points) {
    // The point's figures (PointFiguresToJson's keys) beside the sweep's own.
    Json pj = PointFiguresToJson(p.figures);
    pj.update(
        {{"rig", p.rig},
         {"airspeed_mps", p.airspeed_mps},
         {"bisection", p.bisection},
         {"final_state", p.final_state},
         {"amplitude_ratio", p.amplitude_ratio},
         {"residual_h_rms_m", p.residual_h_rms_m},
         {"tracking_nrmse_percent", {p.tracking_nrmse_percent[0], p.tracking_nrmse_percent[1]}}});
    if (p.fit.ok) {
      pj["modal_fit"] = {{"modes", ModesJson(p.fit.modes, true)},
                         {"flutter_mode", p.fit_flutter_mode},
                         {"window_floor_limited", p.fit.floor_limited},
                         {"covariance_ok", p.fit.covariance_ok},
                         {"fit_percent", {p.fit.fit_percent_h, p.fit.fit_percent_alpha}},
                         {"samples", p.fit.samples},
                         {"window_s", {p.fit.window_start_s, p.fit.window_end_s}}};
    } else {
      pj["modal_fit"] = {{"failure", p.fit.failure}};
    }
    pj["linear"] = {{"modes", ModesJson(p.linear.modes, false)},
                    {"flutter_mode", p.linear.flutter_mode}};
    if (!p.taps.empty()) pj["taps"] = TapsJson(p.taps);
    if (const std::optional<EnsembleRatio> q = RatioToIdeal(r, p)) {
      pj["ensemble_ratio_to_ideal"] = {{"frequency", q->frequency},
                                       {"frequency_standard_error", q->frequency_standard_error},
                                       {"damping_ratio", q->damping},
                                       {"damping_standard_error", q->damping_standard_error}};
    }
    pts.push_back(pj);
  }
  j["points"] = pts;
  return j;
}

bool FlutterModeFigures::operator==(const FlutterModeFigures& o) const {
  return std::tie(frequency_hz, frequency_std_hz, damping_ratio, damping_std) ==
         std::tie(o.frequency_hz, o.frequency_std_hz, o.damping_ratio, o.damping_std);
}

bool LinearModeFigures::operator==(const LinearModeFigures& o) const {
  return std::tie(frequency_hz, damping_ratio) == std::tie(o.frequency_hz, o.damping_ratio);
}

bool EnsembleFigures::operator==(const EnsembleFigures& o) const {
  // NaN (fewer than 2 fitted taps) equals NaN here: the figures are the same.
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  return std::tie(taps, fitted, deterministic) == std::tie(o.taps, o.fitted, o.deterministic) &&
         same(frequency_hz, o.frequency_hz) && same(frequency_scatter_hz, o.frequency_scatter_hz) &&
         same(frequency_standard_error_hz, o.frequency_standard_error_hz) &&
         same(damping_ratio, o.damping_ratio) && same(damping_scatter, o.damping_scatter) &&
         same(damping_standard_error, o.damping_standard_error);
}

bool PointFigures::operator==(const PointFigures& o) const {
  return std::tie(sustained, lco, h_amplitude_m, alpha_amplitude_rad, lco_frequency_hz,
                  residual_alpha_rms_rad, flutter_mode, linear_flutter_mode, ensemble) ==
         std::tie(o.sustained, o.lco, o.h_amplitude_m, o.alpha_amplitude_rad, o.lco_frequency_hz,
                  o.residual_alpha_rms_rad, o.flutter_mode, o.linear_flutter_mode, o.ensemble);
}

Json PointFiguresToJson(const PointFigures& p) {
  Json j = {{"sustained", p.sustained},
            {"lco", p.lco},
            {"h_amplitude_m", p.h_amplitude_m},
            {"alpha_amplitude_rad", p.alpha_amplitude_rad},
            {"lco_frequency_hz", p.lco_frequency_hz},
            {"residual_alpha_rms_rad", p.residual_alpha_rms_rad},
            {"flutter_mode", nullptr}};
  if (p.flutter_mode) j["flutter_mode"] = FlutterModeJson(*p.flutter_mode);
  if (const auto& l = p.linear_flutter_mode) {
    j["linear_flutter_mode"] = {{"frequency_hz", l->frequency_hz},
                                {"damping_ratio", l->damping_ratio}};
  }
  if (const auto& e = p.ensemble) {
    j["ensemble"] = {{"taps", e->taps},
                     {"fitted", e->fitted},
                     {"deterministic", e->deterministic},
                     {"frequency_hz", e->frequency_hz},
                     {"frequency_scatter_hz", FiniteOrNull(e->frequency_scatter_hz)},
                     {"frequency_standard_error_hz", FiniteOrNull(e->frequency_standard_error_hz)},
                     {"damping_ratio", e->damping_ratio},
                     {"damping_scatter", FiniteOrNull(e->damping_scatter)},
                     {"damping_standard_error", FiniteOrNull(e->damping_standard_error)}};
  }
  return j;
}

PointFigures PointFiguresFromJson(const JsonReader& r) {
  PointFigures p;
  p.sustained = r.GetBool("sustained");
  p.lco = r.GetBool("lco");
  p.h_amplitude_m = r.GetDoubleOrNan("h_amplitude_m");
  p.alpha_amplitude_rad = r.GetDoubleOrNan("alpha_amplitude_rad");
  p.lco_frequency_hz = r.GetDoubleOrNan("lco_frequency_hz");
  p.residual_alpha_rms_rad = r.GetDoubleOrNan("residual_alpha_rms_rad");
  if (!r.Has("flutter_mode")) r.Fail("flutter_mode", "missing (an object or null)");
  if (!r.Raw().at("flutter_mode").is_null()) {
    const JsonReader m = r.Child("flutter_mode");
    p.flutter_mode =
        FlutterModeFigures{m.GetDoubleOrNan("frequency_hz"), m.GetDoubleOrNan("frequency_std_hz"),
                           m.GetDoubleOrNan("damping_ratio"), m.GetDoubleOrNan("damping_std")};
  }
  if (r.Has("linear_flutter_mode")) {
    const JsonReader l = r.Child("linear_flutter_mode");
    p.linear_flutter_mode =
        LinearModeFigures{l.GetDoubleOrNan("frequency_hz"), l.GetDoubleOrNan("damping_ratio")};
  }
  if (r.Has("ensemble")) {
    const JsonReader e = r.Child("ensemble");
    EnsembleFigures f;
    f.taps = e.GetInt("taps");
    f.fitted = e.GetInt("fitted");
    f.deterministic = e.GetBool("deterministic");
    f.frequency_hz = e.GetDoubleOrNan("frequency_hz");
    f.frequency_scatter_hz = e.GetDoubleOrNan("frequency_scatter_hz");
    f.frequency_standard_error_hz = e.GetDoubleOrNan("frequency_standard_error_hz");
    f.damping_ratio = e.GetDoubleOrNan("damping_ratio");
    f.damping_scatter = e.GetDoubleOrNan("damping_scatter");
    f.damping_standard_error = e.GetDoubleOrNan("damping_standard_error");
    p.ensemble = f;
  }
  return p;
}

std::string SweepToCsv(const SweepResult& r) {
  std::ostringstream s;
  s.precision(10);
  s << "rig,airspeed_mps,bisection,final_state,lco,sustained,h_amplitude_m,alpha_amplitude_rad,"
       "lco_frequency_hz,amplitude_ratio,residual_h_rms_m,residual_alpha_rms_rad,fit_ok,"
       "flutter_frequency_hz,flutter_frequency_std_hz,flutter_damping_ratio,flutter_damping_std,"
       "fit_oscillatory_modes,linear_flutter_frequency_hz,linear_flutter_damping_ratio,"
       "ensemble_taps,ensemble_fitted,ensemble_frequency_hz,ensemble_frequency_se_hz,"
       "ensemble_damping_ratio,ensemble_damping_se,ratio_frequency,ratio_frequency_se,"
       "ratio_damping,ratio_damping_se\n";
  for (const SweepPoint& p : r.points) {
    const PointFigures& f = p.figures;
    s << p.rig << "," << p.airspeed_mps << "," << (p.bisection ? 1 : 0) << "," << p.final_state
      << "," << (f.lco ? 1 : 0) << "," << (f.sustained ? 1 : 0) << "," << f.h_amplitude_m << ","
      << f.alpha_amplitude_rad << "," << f.lco_frequency_hz << "," << p.amplitude_ratio << ","
      << p.residual_h_rms_m << "," << f.residual_alpha_rms_rad << "," << (p.fit.ok ? 1 : 0);
    if (f.flutter_mode) {
      const FlutterModeFigures& m = *f.flutter_mode;
      s << "," << m.frequency_hz << "," << m.frequency_std_hz << "," << m.damping_ratio << ","
        << m.damping_std;
    } else {
      s << ",,,,";
    }
    int oscillatory = 0;
    for (const ModeEstimate& m : p.fit.modes) oscillatory += m.oscillatory ? 1 : 0;
    s << "," << oscillatory;
    if (f.linear_flutter_mode) {
      const LinearModeFigures& l = *f.linear_flutter_mode;
      s << "," << l.frequency_hz << "," << l.damping_ratio;
    } else {
      s << ",,";
    }
    auto cell = [&](double v) {
      s << ",";
      if (std::isfinite(v)) s << v;
    };
    if (const auto& e = f.ensemble) {
      s << "," << e->taps << "," << e->fitted;
      for (double v : {e->frequency_hz, e->frequency_standard_error_hz, e->damping_ratio,
                       e->damping_standard_error}) {
        cell(v);
      }
    } else {
      s << ",,,,,,";
    }
    if (const std::optional<EnsembleRatio> q = RatioToIdeal(r, p)) {
      for (double v :
           {q->frequency, q->frequency_standard_error, q->damping, q->damping_standard_error}) {
        cell(v);
      }
    } else {
      s << ",,,,";
    }
    s << "\n";
  }
  return s.str();
}

}  // namespace vsds::campaign
