#include "observer_tuning/tuner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlopt.hpp>
#include <sstream>

#include "common/enum_names.h"
#include "common/error.h"
#include "common/text.h"

namespace vsds::observer_tuning {

const char* ToString(GlobalAlgorithm a) {
  switch (a) {
    case GlobalAlgorithm::kCrs2:
      return "crs2";
    case GlobalAlgorithm::kDirect:
      return "direct";
  }
  return "unknown";
}

bool StringToGlobalAlgorithm(const std::string& name, GlobalAlgorithm* a) {
  return StringToEnum(name, kGlobalAlgorithms, ToString, a);
}

using observer::MesoParams;

namespace {
// Frequencies where the phase-lag bound is checked (the flutter band, ends and middle).
constexpr double kLagFrequenciesHz[3] = {2.0, 2.5, 3.0};
// Weight of the exact penalty in the global stage (objective in %, violations normalized to their
// bounds): a 1 % violation costs as much as 1 % of extra RMS error.
constexpr double kPenaltyWeight = 100.0;
// Value for an unstable candidate (p1 p2 ≤ p3): above any stable one's penalized objective,
// increasing with the Routh–Hurwitz violation so that DIRECT/CRS2 see a slope back.
constexpr double kUnstableValue = 1e6;
// COBYLA: initial simplex of 0.2 decade, stop at 1e-4 decade (0.02 % in p).
constexpr double kLocalInitialStepDecades = 0.2;
constexpr double kLocalToleranceDecades = 1e-4;

const char* ResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval reached";
    case nlopt::FTOL_REACHED:
      return "ftol reached";
    case nlopt::XTOL_REACHED:
      return "xtol reached";
    case nlopt::MAXEVAL_REACHED:
      return "evaluation budget used";
    case nlopt::MAXTIME_REACHED:
      return "time budget used";
    case nlopt::ROUNDOFF_LIMITED:
      return "roundoff limited";
    case nlopt::FORCED_STOP:
      return "forced stop";
    default:
      return "failure";
  }
}

// The search coordinates (tuner.h): x = [log10 p1, log10(p2/p1), log10(p3/p1)].
MesoParams FromLog(const double* x) {
  return MesoParams{std::pow(10.0, x[0]), std::pow(10.0, x[0] + x[1]), std::pow(10.0, x[0] + x[2])};
}
std::vector<double> ToLog(const MesoParams& p) {
  return {std::log10(p.p1), std::log10(p.p2 / p.p1), std::log10(p.p3 / p.p1)};
}

struct Violations {
  double stab, lag, gain, noise, ref, damp;  // ≤ 0 when satisfied, normalized by the bound
};

Violations ViolationsOf(const MesoCandidateScore& s, const MesoTuneOptions& o) {
  return {(o.min_decay_rate_rad_s - s.decay_rate_rad_s) / o.min_decay_rate_rad_s,
          (s.phase_lag_deg - o.max_phase_lag_deg) / o.max_phase_lag_deg,
          (s.gain_error_percent - o.max_gain_error_percent) / o.max_gain_error_percent,
          (s.standstill_noise_counts_per_s - o.max_standstill_noise_counts_per_s) /
              o.max_standstill_noise_counts_per_s,
          std::isfinite(s.reference_ratio_max) ? s.reference_ratio_max - 1.0 : 0.0,
          o.min_damping_ratio > 0 ? (o.min_damping_ratio - s.damping_ratio) / o.min_damping_ratio
                                  : -1.0};
}

// Everything the NLopt callbacks need; caches the last point so that COBYLA's objective and
// constraint calls at the same x simulate once.
struct Problem {
  const MesoTuneOptions* options;
  const EvaluationSet* set;
  const std::vector<double>* reference_errors;
  std::vector<double> last_x;
  MesoCandidateScore last;
  int evaluations = 0;
  bool have_best = false;
  MesoParams best_params;
  MesoCandidateScore best;

  const MesoCandidateScore& At(const double* x) {
    if (!last_x.empty() && std::equal(last_x.begin(), last_x.end(), x)) return last;
    last_x.assign(x, x + 3);
    const MesoParams p = FromLog(x);
    last = ScoreMesoCandidate(p, *options, *set, reference_errors);
    ++evaluations;
    if (last.feasible && (!have_best || last.objective_percent < best.objective_percent)) {
      have_best = true;
      best = last;
      best_params = p;
    }
    return last;
  }
};

double PenalizedObjective(unsigned, const double* x, double*, void* data) {
  Problem& pr = *static_cast<Problem*>(data);
  const MesoCandidateScore& s = pr.At(x);
  if (!s.stable) {
    const MesoParams p = FromLog(x);
    return kUnstableValue * (1.0 + std::log10(p.p3 / (p.p1 * p.p2)));
  }
  const Violations v = ViolationsOf(s, *pr.options);
  return s.objective_percent +
         kPenaltyWeight * (std::max(0.0, v.stab) + std::max(0.0, v.lag) + std::max(0.0, v.gain) +
                           std::max(0.0, v.noise) + std::max(0.0, v.ref) + std::max(0.0, v.damp));
}

double LocalObjective(unsigned, const double* x, double*, void* data) {
  Problem& pr = *static_cast<Problem*>(data);
  const MesoCandidateScore& s = pr.At(x);
  if (!s.stable) return kUnstableValue;
  return s.objective_percent;
}

// Constraint callbacks: index into the Violations (unstable points violate the stability one).
template <int kWhich>
double Constraint(unsigned, const double* x, double*, void* data) {
  Problem& pr = *static_cast<Problem*>(data);
  const MesoCandidateScore& s = pr.At(x);
  if (!s.stable) {
    const MesoParams p = FromLog(x);
    return kWhich == 0 ? 1.0 + std::log10(p.p3 / (p.p1 * p.p2)) : 0.0;
  }
  const Violations v = ViolationsOf(s, *pr.options);
  const double all[6] = {v.stab, v.lag, v.noise, v.ref, v.gain, v.damp};
  return all[kWhich];
}

}  // namespace

bool MesoTuneOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!evaluation.IsValid(error)) return false;
  if (!(max_phase_lag_deg > 0 && max_phase_lag_deg < 90)) {
    return fail("max_phase_lag_deg must be in (0, 90)");
  }
  if (!(max_gain_error_percent > 0 && max_gain_error_percent < 100)) {
    return fail("max_gain_error_percent must be in (0, 100)");
  }
  if (!(max_standstill_noise_counts_per_s > 0) ||
      !std::isfinite(max_standstill_noise_counts_per_s)) {
    return fail("max_standstill_noise_counts_per_s must be a finite number > 0");
  }
  if (!(min_decay_rate_rad_s > 0) || !std::isfinite(min_decay_rate_rad_s)) {
    return fail("min_decay_rate_rad_s must be a finite number > 0");
  }
  if (!(min_damping_ratio >= 0 && min_damping_ratio < 1)) {
    return fail("min_damping_ratio must be in [0, 1)");
  }
  for (int i = 0; i < 3; ++i) {
    if (!(search_lower[i] < search_upper[i]) || !std::isfinite(search_lower[i]) ||
        !std::isfinite(search_upper[i])) {
      return fail("the search box must have search_lower < search_upper in every coordinate");
    }
  }
  if (global_evaluations < 10) return fail("global_evaluations must be >= 10");
  if (local_evaluations < 0) return fail("local_evaluations must be >= 0");
  return true;
}

MesoCandidateScore ScoreMesoCandidate(const MesoParams& p, const MesoTuneOptions& o,
                                      const EvaluationSet& set,
                                      const std::vector<double>* reference_errors) {
  MesoCandidateScore s;
  const double rate = o.evaluation.rate_hz;
  if (!p.IsValid(nullptr)) return s;  // unstable (or non-positive) gains: not simulated
  s.stable = true;
  const Eigen::Vector3cd poles = observer::LinearizedPoles(p);
  s.decay_rate_rad_s = -poles.real().maxCoeff();
  s.damping_ratio = (-poles.real().array() / poles.cwiseAbs().array()).minCoeff();
  s.discrete_spectral_radius = std::exp(-s.decay_rate_rad_s / rate);
  s.phase_lag_deg = -INFINITY;
  s.gain_error_percent = -INFINITY;
  for (double f : kLagFrequenciesHz) {
    const std::complex<double> g =
        CorrectedMesoVelocityResponse(p, rate, f, set.options().velocity_gain_correction_hz);
    s.phase_lag_deg = std::max(s.phase_lag_deg, -std::arg(g) * 180.0 / kPi);
    s.gain_error_percent = std::max(s.gain_error_percent, 100.0 * std::abs(std::abs(g) - 1.0));
  }
  observer::DiscreteMeso meso(p, rate);
  const std::vector<double> errors = set.TuningErrors(meso);
  double sum = 0;
  for (double e : errors) sum += e;
  s.objective_percent = errors.empty() ? NAN : sum / errors.size();
  if (reference_errors && reference_errors->size() == errors.size()) {
    s.reference_ratio_max = 0;
    for (size_t i = 0; i < errors.size(); ++i) {
      s.reference_ratio_max = std::max(s.reference_ratio_max, errors[i] / (*reference_errors)[i]);
    }
  }
  s.standstill_noise_counts_per_s = set.StandstillNoiseCountsPerS(meso).maxCoeff();
  if (!std::isfinite(s.objective_percent)) {
    s.stable = false;
    return s;
  }
  const Violations v = ViolationsOf(s, o);
  s.feasible =
      v.stab <= 0 && v.lag <= 0 && v.gain <= 0 && v.noise <= 0 && v.ref <= 0 && v.damp <= 0;
  return s;
}

namespace {
// The reference gains' error on every tuning motion, the bound of the no-worse-than-reference
// constraint (InputError when the reference gains are invalid).
std::vector<double> ReferenceErrors(const MesoTuneOptions& options, const EvaluationSet& set) {
  std::string ref_why;
  if (!options.reference.IsValid(&ref_why))
    throw InputError("meso tune: reference gains: " + ref_why);
  observer::DiscreteMeso ref(options.reference, options.evaluation.rate_hz);
  return set.TuningErrors(ref);
}

// Stage 1: global search of the log10 box on the penalized objective (DIRECT-L or CRS2-LM,
// seeded). Leaves its optimum in *x, *fx; an NLopt failure is
// reported in the summary, not thrown, because stage 2 and the best feasible point still count.
void RunGlobalStage(const MesoTuneOptions& options, const std::vector<double>& lo,
                    const std::vector<double>& hi, Problem* pr, std::vector<double>* x, double* fx,
                    MesoTuneSummary* sum) {
  nlopt::srand(options.seed);
  const bool direct = options.global_algorithm == GlobalAlgorithm::kDirect;
  nlopt::opt global(direct ? nlopt::GN_DIRECT_L : nlopt::GN_CRS2_LM, 3);
  sum->global_algorithm = direct ? "DIRECT-L" : "CRS2-LM";
  global.set_lower_bounds(lo);
  global.set_upper_bounds(hi);
  global.set_min_objective(PenalizedObjective, pr);
  global.set_maxeval(options.global_evaluations);
  // From the box's centre; with no_worse_than_reference from the reference gains, which lie on
  // that constraint's boundary (ratio 1), next to its small feasible set: CRS2 keeps the starting
  // point in its population (DIRECT ignores it).
  for (int i = 0; i < 3; ++i) (*x)[i] = 0.5 * (lo[i] + hi[i]);
  if (options.no_worse_than_reference) {
    const std::vector<double> r = ToLog(options.reference);
    for (int i = 0; i < 3; ++i) (*x)[i] = std::clamp(r[i], lo[i], hi[i]);
  }
  try {
    sum->global_result = ResultName(global.optimize(*x, *fx));
  } catch (const std::exception& e) {
    sum->global_result = std::string("NLopt error: ") + e.what();
  }
  sum->global_evaluations = pr->evaluations;
  sum->global_best_objective_percent = *fx;
}

// Stage 2: local polish with COBYLA and the real inequality constraints, starting from the best
// feasible point when the global stage found one (its penalized optimum can sit just outside the
// feasible set), else from the global optimum in *x.
void RunLocalStage(const MesoTuneOptions& options, const std::vector<double>& lo,
                   const std::vector<double>& hi, Problem* pr, std::vector<double>* x, double* fx,
                   MesoTuneSummary* sum) {
  if (pr->have_best) {
    *x = ToLog(pr->best_params);
  }
  nlopt::opt local(nlopt::LN_COBYLA, 3);
  sum->local_algorithm = "COBYLA";
  local.set_lower_bounds(lo);
  local.set_upper_bounds(hi);
  local.set_min_objective(LocalObjective, pr);
  local.add_inequality_constraint(Constraint<0>, pr, 0.0);
  local.add_inequality_constraint(Constraint<1>, pr, 0.0);
  local.add_inequality_constraint(Constraint<2>, pr, 0.0);
  if (options.no_worse_than_reference) local.add_inequality_constraint(Constraint<3>, pr, 0.0);
  local.add_inequality_constraint(Constraint<4>, pr, 0.0);
  if (options.min_damping_ratio > 0) local.add_inequality_constraint(Constraint<5>, pr, 0.0);
  local.set_maxeval(options.local_evaluations);
  local.set_initial_step(kLocalInitialStepDecades);
  local.set_xtol_abs(kLocalToleranceDecades);
  const int before = pr->evaluations;
  try {
    sum->local_result = ResultName(local.optimize(*x, *fx));
  } catch (const std::exception& e) {
    sum->local_result = std::string("NLopt error: ") + e.what();
  }
  sum->local_evaluations = pr->evaluations - before;
}

// The ComputationError when no evaluated point met every constraint: names the bounds so that
// the user knows which to relax.
[[noreturn]] void ThrowNoFeasibleGains(const MesoTuneOptions& options, int evaluations) {
  std::ostringstream o;
  o << "meso tune: no gains in the search box meet the constraints (phase lag <= "
    << options.max_phase_lag_deg << " deg and gain error <= " << options.max_gain_error_percent
    << " % at 2-3 Hz, standstill noise <= " << options.max_standstill_noise_counts_per_s
    << " counts/s, decay >= " << options.min_decay_rate_rad_s << " rad/s"
    << (options.min_damping_ratio > 0
            ? ", damping ratio >= " + FormatSignificant(options.min_damping_ratio, 6)
            : "")
    << (options.no_worse_than_reference ? ", no tuning motion worse than the reference gains" : "")
    << ") after " << evaluations << " evaluations; relax a bound";
  throw ComputationError(o.str());
}
}  // namespace

// Validation, reference errors, global stage, local stage; the result is the best feasible point
// seen by any stage (Problem::At keeps it), not necessarily the last optimizer's answer.
MesoTuneSummary TuneMeso(const MesoTuneOptions& options, const EvaluationSet& set) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("meso tune: " + why);
  // The metrics (MetricsJson) name the velocity from the options, the scores from the set.
  if (options.evaluation.velocity_gain_correction_hz != set.options().velocity_gain_correction_hz) {
    throw InputError(
        "meso tune: evaluation.velocity_gain_correction_hz differs from the evaluation set's");
  }
  const auto t0 = std::chrono::steady_clock::now();
  MesoTuneSummary sum;
  sum.run = true;
  sum.seed = options.seed;
  sum.velocity_gain_correction_hz = set.options().velocity_gain_correction_hz;
  std::vector<double> reference_errors;
  if (options.no_worse_than_reference) reference_errors = ReferenceErrors(options, set);
  Problem pr{&options, &set, options.no_worse_than_reference ? &reference_errors : nullptr,
             {},       {},   0,
             false,    {},   {}};
  const std::vector<double> lo(options.search_lower.data(), options.search_lower.data() + 3);
  const std::vector<double> hi(options.search_upper.data(), options.search_upper.data() + 3);
  std::vector<double> x(3);
  double fx = 0;
  RunGlobalStage(options, lo, hi, &pr, &x, &fx, &sum);
  if (options.local_evaluations > 0) RunLocalStage(options, lo, hi, &pr, &x, &fx, &sum);
  sum.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!pr.have_best) ThrowNoFeasibleGains(options, pr.evaluations);
  sum.params = pr.best_params;
  sum.score = pr.best;
  return sum;
}

std::string ScoredVelocity(double velocity_gain_correction_hz) {
  if (!(velocity_gain_correction_hz > 0)) return "raw MESO velocity";
  return "MESO velocity through the loop's " + FormatSignificant(velocity_gain_correction_hz, 6) +
         " Hz gain correction";
}

std::string MesoTuneSummary::BriefReport() const {
  if (!run) return "MESO tuning: not run";
  std::ostringstream o;
  o << "MESO tuning: p1=" << FormatSignificant(params.p1, 6)
    << " p2=" << FormatSignificant(params.p2, 6) << " p3=" << FormatSignificant(params.p3, 6)
    << "; objective " << FormatSignificant(score.objective_percent, 6)
    << " % (mean relative RMS velocity error on the tuning motions)"
    << (velocity_gain_correction_hz > 0 ? "; " + ScoredVelocity(velocity_gain_correction_hz) + ":"
                                        : ",")
    << " phase lag " << FormatSignificant(score.phase_lag_deg, 6) << " deg, gain error "
    << FormatSignificant(score.gain_error_percent, 6) << " %, standstill "
    << FormatSignificant(score.standstill_noise_counts_per_s, 6) << " counts/s; "
    << global_evaluations << "+" << local_evaluations << " evaluations in "
    << FormatSignificant(time_s, 6) << " s";
  return o.str();
}

std::string MesoTuneSummary::FullReport() const {
  if (!run) return "MESO tuning: not run\n";
  std::ostringstream o;
  o << BriefReport() << "\n"
    << "  global stage: " << global_algorithm << " (seed " << seed << "), " << global_evaluations
    << " evaluations, " << global_result << ", best penalized objective "
    << FormatSignificant(global_best_objective_percent, 6) << "\n"
    << "  local stage:  " << local_algorithm << ", " << local_evaluations << " evaluations, "
    << local_result << "\n"
    << "  slowest pole decay " << FormatSignificant(score.decay_rate_rad_s, 6)
    << " rad/s, discrete spectral radius " << FormatSignificant(score.discrete_spectral_radius, 6)
    << ", smallest pole damping ratio " << FormatSignificant(score.damping_ratio, 4) << "\n";
  if (std::isfinite(score.reference_ratio_max)) {
    o << "  worst tuning-motion error relative to the reference gains: "
      << FormatSignificant(score.reference_ratio_max, 6) << "\n";
  }
  return o.str();
}

Json MesoTuneSummary::MetricsJson(const MesoTuneOptions& o) const {
  Json j;
  j["objective"] = "mean relative RMS velocity error (%) over the tuning motions and both DOFs";
  // Only when set, so that a raw tuning's file (and a config's content hash) is unchanged.
  const double cutoff = o.evaluation.velocity_gain_correction_hz;
  if (cutoff > 0) {
    j["velocity_gain_correction_hz"] = cutoff;
    j["scored_velocity"] = ScoredVelocity(cutoff);
  }
  j["tuning_objective_percent"] = score.objective_percent;
  j["phase_lag_deg_max_2_3_hz"] = score.phase_lag_deg;
  j["gain_error_percent_max_2_3_hz"] = score.gain_error_percent;
  j["standstill_noise_counts_per_s_max"] = score.standstill_noise_counts_per_s;
  j["slowest_pole_decay_rad_s"] = score.decay_rate_rad_s;
  j["discrete_spectral_radius"] = score.discrete_spectral_radius;
  if (std::isfinite(score.reference_ratio_max))
    j["reference_error_ratio_max"] = score.reference_ratio_max;
  j["constraints"] = {
      {"max_phase_lag_deg", o.max_phase_lag_deg},
      {"max_gain_error_percent", o.max_gain_error_percent},
      {"max_standstill_noise_counts_per_s", o.max_standstill_noise_counts_per_s},
      {"min_decay_rate_rad_s", o.min_decay_rate_rad_s},
      {"no_worse_than_reference", o.no_worse_than_reference},
      {"reference", {{"p1", o.reference.p1}, {"p2", o.reference.p2}, {"p3", o.reference.p3}}}};
  if (o.min_damping_ratio > 0) {  // only when set: a file tuned without it is unchanged
    j["constraints"]["min_damping_ratio"] = o.min_damping_ratio;
    j["min_pole_damping_ratio"] = score.damping_ratio;
  }
  j["encoder"] = {{"counts_per_rev", o.evaluation.encoder.counts_per_rev},
                  {"plunge_m_per_motor_rev", o.evaluation.encoder.plunge_m_per_motor_rev},
                  {"pitch_rad_per_motor_rev", o.evaluation.encoder.pitch_rad_per_motor_rev},
                  {"position_noise_counts", o.evaluation.encoder.position_noise_counts}};
  j["optimizer"] = {{"global", global_algorithm},
                    {"global_evaluations", global_evaluations},
                    {"global_result", global_result},
                    {"local", local_algorithm},
                    {"local_evaluations", local_evaluations},
                    {"local_result", local_result},
                    {"seed", seed}};  // no wall time: the file and its hash are reproducible
  return j;
}

observer::MesoFile TunedMesoFile(const MesoTuneSummary& summary, const MesoTuneOptions& options,
                                 const Comparison& comparison) {
  observer::MesoFile file;
  file.params = summary.params;
  file.rate_hz = options.evaluation.rate_hz;
  file.metrics = summary.MetricsJson(options);
  file.metrics["comparison"] = comparison.ToJson();
  return file;
}

}  // namespace vsds::observer_tuning
