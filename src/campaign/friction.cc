#include "campaign/friction.h"

#include <algorithm>
#include <cmath>

#include "campaign/fidelity.h"
#include "common/error.h"
#include "common/linear_systems.h"
#include "common/state_space_json.h"
#include "ingest/log.h"

namespace vsds::campaign {

bool FrictionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    *error = m;
    return false;
  };
  if (log_paths.empty()) return fail("at least one run log (--log) is required");
  if (plunge_model_path.empty() && pitch_model_path.empty())
    return fail("at least one drive model (--plunge-model, --pitch-model) is required");
  if (!(differentiator_half_window_s > 0) || differentiator_half_window_s > 1)
    return fail("--differentiator-half-window must be in (0, 1] s");
  if (!(settle_s >= 0)) return fail("settle time must be >= 0 s");
  if (stribeck_grid_points < 2 || smoothing_grid_points < 1 || stribeck_grid_points > 200 ||
      smoothing_grid_points > 50)
    return fail("grid sizes must be 2..200 (Stribeck) and 1..50 (smoothing)");
  return true;
}

namespace {

struct DofData {
  std::vector<double> r, v, a;
  std::vector<double> observer_error;  // MESO − offline velocity, in the running state only
};

// The per-DOF samples of one log: residual against the drive model, velocity, acceleration.
void AppendLog(const std::string& path, const FrictionOptions& o, const char* const cols[5],
               const StateSpaceModel& model, double* rate_hz, DofData* out) {
  const std::vector<std::string> names = {"state", cols[0], cols[1], cols[2], cols[3]};
  const ingest::LogTable t = ingest::LoadLogColumns(path, names);
  const double ts = t.sample_time_s;
  if (*rate_hz == 0) *rate_hz = 1.0 / ts;
  if (std::abs(ts * *rate_hz - 1.0) > 1e-6) {
    throw InputError(path + ": sample time " + std::to_string(ts) +
                     " s differs from the first log's (one loop rate per estimate)");
  }
  const std::vector<double>& u = t.at(cols[0]);
  const std::vector<double>& f = t.at(cols[1]);
  const std::vector<double>& q = t.at(cols[2]);
  const std::vector<double>& state = t.at("state");
  const int m = std::max(1, static_cast<int>(std::lround(o.differentiator_half_window_s / ts)));
  const std::vector<double> v = SmoothDerivative(q, m, ts);
  const std::vector<double> a = SmoothDerivative(v, m, ts);
  const StateSpaceModel d = DelayAugmentedDiscrete(model, ts);
  Eigen::MatrixXd um(static_cast<Eigen::Index>(u.size()), 1);
  for (size_t k = 0; k < u.size(); ++k) um(static_cast<Eigen::Index>(k), 0) = u[k];
  const Eigen::MatrixXd fd =
      SimulateDiscrete(d.A, d.B, d.C, d.D, Eigen::VectorXd::Zero(d.A.rows()), um);
  const std::vector<double>& vo = t.at(cols[3]);
  const size_t begin = static_cast<size_t>(std::ceil(o.settle_s / ts)) + 2 * size_t(m);
  const size_t end = u.size() > 2 * size_t(m) ? u.size() - 2 * size_t(m) : 0;
  for (size_t k = begin; k < end; ++k) {
    const int s = static_cast<int>(state[k]);
    // Running, stopping, restrained, releasing: the loop drives the rig (2, 3, 5, 6).
    if (s != 2 && s != 3 && s != 5 && s != 6) continue;
    out->r.push_back(f[k] - fd(static_cast<Eigen::Index>(k), 0));
    out->v.push_back(v[k]);
    out->a.push_back(a[k]);
    // The feedforward acts with the virtual law on (running): the observer's error there is what
    // its smooth sign must be wide against (the restrain phases vibrate at their own, stiffer law).
    if (s == 2) out->observer_error.push_back(vo[k] - v[k]);
  }
}

struct Fit {
  double sse = INFINITY;
  Eigen::VectorXd theta, std;
  double v_s = 0, v_eps = 0;
};

// Least squares of r on [a, v, σ, e^{−(v/v_S)²} σ, 1] for one (v_S, v_eps), by normal equations
// on unit-scaled columns (5 unknowns; the product's sample counts make QR's memory a burden).
Fit Solve(const DofData& d, double v_s, double v_eps, bool with_stribeck) {
  const int p = with_stribeck ? 5 : 4;
  Eigen::MatrixXd xtx = Eigen::MatrixXd::Zero(p, p);
  Eigen::VectorXd xty = Eigen::VectorXd::Zero(p);
  double yty = 0;
  Eigen::VectorXd x(p);
  for (size_t k = 0; k < d.r.size(); ++k) {
    const double v = d.v[k];
    const double s = (v / v_eps) / std::sqrt(1.0 + (v / v_eps) * (v / v_eps));
    x[0] = d.a[k];
    x[1] = v;
    x[2] = s;
    if (with_stribeck) {
      const double r2 = (v / v_s) * (v / v_s);
      x[3] = r2 < 50 ? std::exp(-r2) * s : 0.0;
    }
    x[p - 1] = 1.0;
    xtx.selfadjointView<Eigen::Lower>().rankUpdate(x);
    xty += d.r[k] * x;
    yty += d.r[k] * d.r[k];
  }
  xtx = xtx.selfadjointView<Eigen::Lower>();
  const Eigen::VectorXd scale = xtx.diagonal().cwiseSqrt().cwiseMax(1e-300);
  const Eigen::MatrixXd ns =
      scale.cwiseInverse().asDiagonal() * xtx * scale.cwiseInverse().asDiagonal();
  Eigen::LDLT<Eigen::MatrixXd> ldlt(ns);
  Fit f;
  if (ldlt.info() != Eigen::Success || ldlt.rcond() < 1e-12) return f;
  const Eigen::VectorXd ts = ldlt.solve(xty.cwiseQuotient(scale));
  f.theta = ts.cwiseQuotient(scale);
  f.sse = std::max(0.0, yty - 2 * f.theta.dot(xty) + f.theta.dot(xtx * f.theta));
  const double sigma2 = f.sse / double(d.r.size() - size_t(p));
  const Eigen::MatrixXd cov = ldlt.solve(Eigen::MatrixXd::Identity(p, p));
  f.std = (sigma2 * cov.diagonal()).cwiseSqrt().cwiseQuotient(scale);
  f.v_s = v_s;
  f.v_eps = v_eps;
  return f;
}

double Rms(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return x.empty() ? 0.0 : std::sqrt(s / double(x.size()));
}

synthesis::DofFrictionEstimate EstimateDof(const std::string& dof, const DofData& d,
                                           const FrictionOptions& o) {
  if (d.r.size() < 1000) {
    throw InputError(std::string("vsds friction: ") + dof + ": " + std::to_string(d.r.size()) +
                     " samples with the loop driving the rig (at least 1000 needed)");
  }
  const double v_rms = Rms(d.v);
  if (!(v_rms > 0)) {
    throw ComputationError("vsds friction: " + dof + ": the rig did not move in the logs");
  }
  auto grid = [](double lo, double hi, int n, int i) {
    return n == 1 ? std::sqrt(lo * hi) : lo * std::pow(hi / lo, double(i) / double(n - 1));
  };
  Fit best;
  for (int j = 0; j < o.smoothing_grid_points; ++j) {
    const double v_eps = grid(1e-4 * v_rms, 1e-2 * v_rms, o.smoothing_grid_points, j);
    for (int i = 0; i < o.stribeck_grid_points; ++i) {
      const double v_s = grid(1e-3 * v_rms, 0.5 * v_rms, o.stribeck_grid_points, i);
      Fit f = Solve(d, v_s, v_eps, true);
      if (f.sse < best.sse) best = std::move(f);
    }
  }
  if (!std::isfinite(best.sse)) {
    throw ComputationError("vsds friction: " + dof +
                           ": the regressors are rank deficient (did the rig move?)");
  }
  synthesis::DofFrictionEstimate e;
  e.dof = dof;
  e.samples = d.r.size();
  e.velocity_rms = v_rms;
  e.friction.stribeck_velocity = best.v_s;
  e.friction.smoothing_velocity = best.v_eps;
  Fit used = best;
  e.stribeck_resolved = best.theta[3] > 0;
  if (!e.stribeck_resolved) used = Solve(d, best.v_s, best.v_eps, false);
  e.inertia = used.theta[0];
  e.inertia_std = used.std[0];
  e.friction.viscous = used.theta[1];
  e.viscous_std = used.std[1];
  e.friction.coulomb = used.theta[2];
  e.coulomb_std = used.std[2];
  e.friction.breakaway = e.stribeck_resolved ? used.theta[2] + used.theta[3] : used.theta[2];
  e.breakaway_std = e.stribeck_resolved ? used.std[3] : used.std[2];  // of F_S − F_C's fit
  e.bias = used.theta[used.theta.size() - 1];
  e.residual_rms = std::sqrt(used.sse / double(d.r.size()));
  if (!(e.friction.coulomb >= 0)) {
    throw ComputationError("vsds friction: " + dof + ": the fitted Coulomb level " +
                           std::to_string(e.friction.coulomb) +
                           " is negative (wrong drive model for these logs?)");
  }
  if (d.observer_error.empty()) {
    throw InputError("vsds friction: " + dof +
                     ": no sample in the running state (the virtual law on): the observer's "
                     "velocity error, which sets the feedforward's smoothing, is unknown");
  }
  e.observer_velocity_error_rms = Rms(d.observer_error);
  e.feedforward_smoothing_velocity =
      std::max(synthesis::kSmoothingPerNoise * e.observer_velocity_error_rms, best.v_eps);
  return e;
}

}  // namespace

synthesis::FrictionEstimate EstimateFriction(const FrictionOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("vsds friction: " + why);
  synthesis::FrictionEstimate est;
  est.logs = o.log_paths;
  est.method =
      "least squares of F_meas - G_id[u] on m_r q'' + b q' + (F_C + (F_S - F_C) exp(-(q'/v_S)^2)) "
      "sigma(q'/v_eps) + bias over a (v_S, v_eps) grid; q', q'' by a zero-phase Savitzky-Golay "
      "differentiator over +-" +
      std::to_string(o.differentiator_half_window_s) + " s of the encoder";
  const char* const plunge_cols[5] = {"u_plunge_v", "force_n", "h_m", "h_dot_hat_m_s", ""};
  const char* const pitch_cols[5] = {"u_pitch_v", "torque_nm", "alpha_rad", "alpha_dot_hat_rad_s",
                                     ""};
  const std::pair<const char*, const std::string*> dofs[2] = {{"plunge", &o.plunge_model_path},
                                                              {"pitch", &o.pitch_model_path}};
  for (int i = 0; i < 2; ++i) {
    const std::string& mp = *dofs[i].second;
    if (mp.empty()) continue;
    const StateSpaceModel model = LoadModel(mp);
    if (model.num_inputs() != 1 || model.num_outputs() != 1) {
      throw InputError(mp + ": expected a single-input single-output drive model");
    }
    est.model_paths[dofs[i].first] = mp;
    est.model_hashes[dofs[i].first] = ModelHash(model);
    DofData data;
    double rate_hz = 0;
    for (const std::string& log : o.log_paths) {
      AppendLog(log, o, i == 0 ? plunge_cols : pitch_cols, model, &rate_hz, &data);
    }
    est.dofs.push_back(EstimateDof(dofs[i].first, data, o));
  }
  return est;
}

}  // namespace vsds::campaign
