#include "sim/chirp.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/linear_systems.h"
#include "common/log_metadata.h"
#include "common/text.h"

namespace vsds::sim {

const char* DofName(Dof d) { return d == Dof::kPlunge ? "plunge" : "pitch"; }

Dof ParseDof(const std::string& name, const std::string& what) {
  if (name == "plunge") return Dof::kPlunge;
  if (name == "pitch") return Dof::kPitch;
  throw InputError(what + ": expected 'plunge' or 'pitch', got '" + name + "'");
}

bool ChirpOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (!std::isfinite(amplitude_v) || amplitude_v < 0.0) {
    return fail("amplitude must be a finite voltage > 0 (or 0 for the rig's default)");
  }
  if (!(f0_hz > 0.0) || !(f1_hz > f0_hz)) return fail("expected 0 < f0 < f1");
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) return fail("rate must be > 0");
  if (f1_hz >= 0.5 * rate_hz) return fail("f1 must be below the Nyquist frequency rate/2");
  if (!(duration_s > 0.0) || duration_s > 3600.0) return fail("duration must be in (0, 3600] s");
  // Bounded against the machine: a chirp is held in memory (six columns of doubles) before it is
  // written. 1 MHz is far above any rig loop; 4e7 samples (3600 s at 10 kHz fits) are ~2 GB.
  if (rate_hz > 1e6) return fail("rate must be at most 1e6 Hz");
  if (duration_s * rate_hz > 4e7) {
    return fail("duration x rate is " + FormatDouble(duration_s * rate_hz) +
                " samples; at most 4e7 (shorten the chirp or lower the rate)");
  }
  if (duration_s * f0_hz < 1.0) return fail("duration must cover at least one cycle of f0");
  return true;
}

std::string ChirpSummary::BriefReport() const {
  if (!ran) return "chirp: not run";
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "chirp: %zu samples, u rms %.4g V, y rms %.4g, saturated %.2f %%, true drive "
                "model fit %s %%",
                samples, u_rms_v, y_rms, 100.0 * saturated_fraction,
                FormatNumber("%.2f", true_model_fit_percent).c_str());
  return buf;
}

double FitPercent(const std::vector<double>& y, const std::vector<double>& y_hat) {
  VSDS_CHECK(y.size() == y_hat.size() && !y.empty(), "FitPercent: sizes");
  const auto n = static_cast<Eigen::Index>(y.size());
  return vsds::FitPercent(Eigen::Map<const Eigen::VectorXd>(y.data(), n),
                          Eigen::Map<const Eigen::VectorXd>(y_hat.data(), n));
}

std::vector<double> SimulateModelOnInput(const StateSpaceModel& model, const std::vector<double>& u,
                                         double rate_hz, int delay) {
  // The model's own input_delay_s (exact delayed ZOH, as augmented input states) on top of the
  // whole-period delay.
  const StateSpaceModel d = DelayAugmentedDiscrete(model, 1.0 / rate_hz);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(d.num_states());
  std::vector<double> y(u.size());
  for (size_t k = 0; k < u.size(); ++k) {
    const double uk = k >= static_cast<size_t>(delay) ? u[k - delay] : 0.0;
    y[k] = (d.C * x)(0) + d.D(0, 0) * uk;
    x = d.A * x + d.B.col(0) * uk;
  }
  return y;
}

Scenario RestrainedScenario() {
  Scenario s;
  s.name = "restrained";
  s.airspeed_mps = 0.0;
  // system.md section 2 (source wind-tunnel rig); unused while restrained except for validity.
  s.airfoil = AirfoilParameters{-0.569, 0.075, 0.26, 0.033, 1.225, 0.851, 2.431e-3, 6.573, 0.0};
  s.plunge = VirtualLaw::FromCoefficients({0.0}, 0.0, "restrained plunge");
  s.pitch = VirtualLaw::FromCoefficients({0.0}, 0.0, "restrained pitch");
  return s;
}

ChirpLog RunChirp(const RigParameters& rig, const ChirpOptions& options, ChirpSummary* summary) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("chirp options: " + why);
  const DriveChainParameters& chain = options.dof == Dof::kPlunge ? rig.plunge : rig.pitch;
  const double amplitude =
      options.amplitude_v > 0.0 ? options.amplitude_v : chain.chirp_amplitude_v;
  RigOptions ro;
  ro.rate_hz = options.rate_hz;
  ro.seed = options.seed;
  ro.restrained = true;
  SimulatedRig sim(rig, RestrainedScenario(), ro);
  const size_t n = static_cast<size_t>(std::floor(options.duration_s * options.rate_hz)) + 1;
  ChirpLog log;
  log.t.resize(n);
  log.u.resize(n);
  log.y.resize(n);
  log.y_true.resize(n);
  const double T = options.duration_s;
  const double ratio = std::log(options.f1_hz / options.f0_hz);
  size_t saturated = 0;
  const bool plunge = options.dof == Dof::kPlunge;
  for (size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / options.rate_hz;
    const double phase =
        options.sweep == Sweep::kLog
            ? 2.0 * M_PI * options.f0_hz * T / ratio * (std::exp(t * ratio / T) - 1.0)
            : 2.0 * M_PI * (options.f0_hz * t + 0.5 * (options.f1_hz - options.f0_hz) * t * t / T);
    const double u = amplitude * std::sin(phase);
    // Sample k: the sensors at t_k (before u_k acts), then u_k is commanded.
    const SensorFrame& m = sim.measurement();
    log.t[k] = t;
    log.u[k] = u;
    log.y[k] = plunge ? m.force_n : m.torque_nm;
    log.y_true[k] = plunge ? sim.truth().force_n : sim.truth().torque_nm;
    if (std::abs(u) >= chain.voltage_limit_v) ++saturated;
    sim.Step(plunge ? u : 0.0, plunge ? 0.0 : u);
  }
  auto fmt = [](double v) {
    char b[64];
    std::snprintf(b, sizeof(b), "%.10g", v);
    return std::string(b);
  };
  log.metadata["experiment"] = "chirp (airfoil restrained)";
  log.metadata["rig"] = "sim";
  log.metadata["rig_parameters"] = rig.source_path.empty() ? rig.name : rig.source_path;
  log.metadata["dof"] = DofName(options.dof);
  log.metadata["rate_hz"] = fmt(options.rate_hz);
  log.metadata["amplitude_v"] = fmt(amplitude);
  log.metadata["f0_hz"] = fmt(options.f0_hz);
  log.metadata["f1_hz"] = fmt(options.f1_hz);
  log.metadata["sweep"] = options.sweep == Sweep::kLog ? "log" : "linear";
  log.metadata["duration_s"] = fmt(options.duration_s);
  log.metadata["seed"] = std::to_string(options.seed);
  log.metadata["io_delay_samples"] = std::to_string(rig.io_delay_samples);
  log.metadata["columns"] = std::string("t [s], u [V] commanded drive voltage, y [") +
                            (plunge ? "N" : "N*m") +
                            "] transducer reading, y_true noiseless internal force";
  if (summary != nullptr) {
    ChirpSummary s;
    s.ran = true;
    s.samples = n;
    double su = 0.0, sy = 0.0, my = 0.0;
    for (size_t k = 0; k < n; ++k) my += log.y[k];
    my /= static_cast<double>(n);
    for (size_t k = 0; k < n; ++k) {
      su += log.u[k] * log.u[k];
      sy += (log.y[k] - my) * (log.y[k] - my);
    }
    s.u_rms_v = std::sqrt(su / n);
    s.y_rms = std::sqrt(sy / n);
    s.saturated_fraction = static_cast<double>(saturated) / static_cast<double>(n);
    s.true_model_fit_percent = FitPercent(
        log.y, SimulateModelOnInput(chain.drive, log.u, options.rate_hz, rig.io_delay_samples));
    *summary = s;
    log.metadata["true_drive_model_fit_percent"] = fmt(s.true_model_fit_percent);
  }
  return log;
}

void WriteChirpLog(const std::string& path, const ChirpLog& log) {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os << "# vsds chirp log\n";
    for (const auto& [k, v] : log.metadata) os << FormatMetadataLine(k, v);
    os << "t,u,y,y_true\n";
    char line[160];
    for (size_t k = 0; k < log.t.size(); ++k) {
      std::snprintf(line, sizeof(line), "%.10g,%.10g,%.10g,%.10g\n", log.t[k], log.u[k], log.y[k],
                    log.y_true[k]);
      os << line;
    }
  });
}

}  // namespace vsds::sim
